"""quad_env: a MuJoCo quadrotor with the exact input-output linearisation of Buhl et al. (2011).

``import quad_env`` registers the Gymnasium ids ``quad_env/Hover-v0``, ``quad_env/Track-v0`` (the v0
reward), ``quad_env/Hover-v1``, ``quad_env/Track-v1`` (the v1 reward) and ``quad_env/Track-v2`` (the
v1 reward, started on the reference); see ``QuadEnv``'s Version History.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from quad_env.params import QuadParams

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "QuadParams"]
__version__ = "0.1.0"

#: Agent steps per episode (10 s at the default ctrl_dt = 0.02 s).
MAX_EPISODE_STEPS = 500
#: id -> default keyword arguments (v0 -> v1: the reward; v1 -> v2: the start on the reference).
_IDS = {
    "quad_env/Hover-v0": {"task": "hover", "reward_weights": "v0"},
    "quad_env/Track-v0": {"task": "track", "reward_weights": "v0"},
    "quad_env/Hover-v1": {"task": "hover", "reward_weights": "v1"},
    "quad_env/Track-v1": {"task": "track", "reward_weights": "v1"},
    "quad_env/Track-v2": {"task": "track", "reward_weights": "v1", "start": "reference"},
}
ENV_IDS = tuple(_IDS)


def _register() -> None:
    for env_id, kwargs in _IDS.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="quad_env.env:QuadEnv",
            vector_entry_point="quad_env.vector:QuadVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=kwargs,
        )


_register()
