"""quad_env: a MuJoCo quadrotor with the exact input-output linearisation of Buhl et al. (2011).

``import quad_env`` registers the Gymnasium ids ``quad_env/Hover-v0`` and ``quad_env/Track-v0``.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from quad_env.params import QuadParams

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "QuadParams"]
__version__ = "0.1.0"

#: Agent steps per episode (10 s at the default ctrl_dt = 0.02 s).
MAX_EPISODE_STEPS = 500
ENV_IDS = ("quad_env/Hover-v0", "quad_env/Track-v0")


def _register() -> None:
    for env_id, task in zip(ENV_IDS, ("hover", "track"), strict=True):
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="quad_env.env:QuadEnv",
            vector_entry_point="quad_env.vector:QuadVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"task": task},
        )


_register()
