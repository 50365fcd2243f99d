"""Run directories and the env side of training, shared by :mod:`agents.train` and :mod:`agents.policy`.

A run lives in ``runs/{env}__{mode}__{seed}__{time}/`` (layout in :mod:`agents.train`). This module
holds what both training and loading need -- the agent I/O and training VecEnv a config defines,
the run directory of a saved model, its VecNormalize statistics and its resolved config -- so that
neither imports the other.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

import quad_env  # noqa: F401
from agents.config import ESTIMATE_ACTORS, ODD_ACTORS, TrainConfig
from agents.wrappers import AgentEnv, AgentIO, TrainingTerms


def make_io(config: TrainConfig) -> tuple[AgentIO, dict[str, Any]]:
    """The agent I/O for this config and the metadata that restores it (``agent.yaml``)."""
    probe = gym.make(config.env_id, **config.env_kwargs)
    high = probe.action_space.high.astype(float)
    ctrl_dt = probe.unwrapped.ctrl_dt
    vz_bandwidth = float(getattr(probe.unwrapped.layer, "vz_bandwidth", 20.0))
    env_dim = probe.observation_space.shape[0]
    probe.close()
    io = AgentIO(config.mode, high, ctrl_dt, config.residual_scale, config.integral,
                 observer_taus=config.observer_taus, vz_bandwidth=vz_bandwidth, history=config.history,
                 privileged=config.privileged_critic, guard=config.guard)  # fmt: skip
    meta = {**io.meta(), "env_id": config.env_id, "env_kwargs": config.env_kwargs,
            "actor_inputs": config.actor_inputs, "estimate_columns": list(io.observer_slice(env_dim)),
            "obs_dim": io.obs_dim(env_dim), "env_dim": env_dim}  # fmt: skip
    return io, meta


def training_terms(config: TrainConfig) -> TrainingTerms:
    """The training-only reward terms of this config."""
    return TrainingTerms(config.residual_penalty, config.tilt_penalty, config.tilt_margin)


def make_vec_env(config: TrainConfig, scenario: str | None = None):
    """The training VecEnv (no VecNormalize): AgentEnv-wrapped envs with Monitor in a Dummy- or
    SubprocVecEnv, or ``vec_env="quad"``: the batched QuadVectorEnv behind QuadSB3VecEnv."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if config.vec_env == "quad":
        from agents.vec import QuadSB3VecEnv
        from quad_env.vector import QuadVectorEnv

        spec = gym.spec(config.env_id)  # the id's own defaults, as gym.make would apply them
        kwargs = {**spec.kwargs, **config.env_kwargs, "scenario": scenario or config.scenario}
        venv = QuadVectorEnv(config.n_envs, threads=config.env_threads, max_episode_steps=spec.max_episode_steps,
                             **kwargs)  # fmt: skip
        vec = QuadSB3VecEnv(venv, make_io(config)[0], training_terms(config))
        vec.seed(config.seed)
        return vec

    def wrap(env: gym.Env) -> gym.Env:
        return AgentEnv(env, make_io(config)[0], training_terms(config))

    return sb3_make_vec_env(
        config.env_id,
        n_envs=config.n_envs,
        seed=config.seed,
        env_kwargs={**config.env_kwargs, "scenario": scenario or config.scenario},
        wrapper_class=wrap,
        vec_env_cls=DummyVecEnv if config.vec_env == "dummy" else SubprocVecEnv,
    )


def raw_scale(meta: dict) -> float:
    """Fixed scale of the raw columns (the estimates'), or 0: their running RMS (the odd actors')."""
    from agents.residual_policy import ESTIMATE_SCALE

    return 0.0 if meta.get("actor_inputs") in ODD_ACTORS else ESTIMATE_SCALE


#: The env observation's (x, y, z) blocks, in :data:`quad_env.tasks.OBS` names.
XYZ_BLOCKS = ("e_p", "e_v", "e_a", "e_j", "ref_acc", "ref_jerk", "ref_snap", "ref_vel")


def xyz_blocks(meta: dict) -> tuple[int, ...]:
    """First columns of the agent observation's (x, y, z) blocks: the env's (:data:`XYZ_BLOCKS`
    present in its layout) and every block the agent I/O appends (integral, estimates, history)."""
    from quad_env.tasks import OBS

    env_dim = int(meta["env_dim"])
    starts = [getattr(OBS, name).start for name in XYZ_BLOCKS if getattr(OBS, name).stop <= env_dim]
    return (*sorted(starts), *range(env_dim, int(meta["obs_dim"]) - n_privileged(meta), 3))


def n_privileged(meta: dict) -> int:
    """Trailing observation columns only the critic reads (the privileged block, if any)."""
    from quad_env.scenarios import PRIVILEGED

    return len(PRIVILEGED) if meta.get("privileged") else 0


#: The env observation's blocks the residual feedback actor reads (the tracking errors).
FEEDBACK_BLOCKS = ("e_p", "e_v", "e_a", "e_j")


def actor_blocks(meta: dict) -> tuple[int, ...]:
    """First columns of the (x, y, z) blocks a block-isotropic actor reads: every block for the
    direct actor (:func:`xyz_blocks`), the tracking errors (:data:`FEEDBACK_BLOCKS`) and the
    appended blocks (integral, estimates, history) for the residual feedback actor -- not the
    reference, so that its residual is zero at zero error and zero estimate."""
    from quad_env.tasks import OBS

    blocks = xyz_blocks(meta)
    if meta.get("actor_inputs") != "feedback_isotropic":
        return blocks
    ref = {getattr(OBS, name).start for name in XYZ_BLOCKS if name not in FEEDBACK_BLOCKS}
    return tuple(b for b in blocks if b not in ref)


def raw_pool(meta: dict) -> tuple[tuple[int, int], ...]:
    """Column pairs (x, y) that share one RMS in the normalisation (the block-isotropic actors')."""
    if meta.get("actor_inputs") not in ("odd_isotropic", "feedback_isotropic"):
        return ()
    return tuple((s, s + 1) for s in xyz_blocks(meta))


def raw_columns(meta: dict) -> tuple[int, int] | None:
    """The observation columns the normalisation only scales (the disturbance-residual actor's)."""
    if meta.get("actor_inputs") in ODD_ACTORS:
        return (0, int(meta["obs_dim"]) - n_privileged(meta))
    return tuple(meta["estimate_columns"]) if meta.get("actor_inputs") in ESTIMATE_ACTORS else None


def run_dir_for(config: TrainConfig) -> Path:
    slug = config.env_id.replace("/", "_")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path(config.runs_dir) / f"{slug}__{config.mode}__{config.seed}__{stamp}"


def run_dir_of(path: str | Path) -> Path:
    """The run directory of a saved model (``final_model.zip``, ``best_model.zip`` or a checkpoint)."""
    path = Path(path)
    return path.parent.parent if path.parent.name == "checkpoints" else path.parent


def matching_vecnormalize(path: Path, run_dir: Path) -> Path | None:
    """The VecNormalize statistics saved with the model at ``path`` (None if it has none)."""
    if path.parent.name == "checkpoints":  # rl_model_<n>_steps.zip -> rl_model_vecnormalize_<n>_steps.pkl
        steps = path.stem.split("_")[-2]
        cand = path.parent / f"rl_model_vecnormalize_{steps}_steps.pkl"
        return cand if cand.exists() else None
    cand = run_dir / "vecnormalize.pkl"
    return cand if cand.exists() else None


def config_from_run(run_dir: str | Path, **overrides: Any) -> TrainConfig:
    """The run's resolved :class:`TrainConfig` (``config.yaml``), with ``overrides`` applied."""
    saved = yaml.safe_load((Path(run_dir) / "config.yaml").read_text())
    fields = {k: v for k, v in saved.items() if k in TrainConfig.__dataclass_fields__}
    fields.setdefault("guard", False)  # a run saved before the guards existed had them off
    for key in ("residual_scale", "observer_taus", "eval_scenarios"):
        if fields.get(key) is not None:
            fields[key] = tuple(fields[key])
    if fields.get("actor_net") is not None:
        fields["actor_net"] = tuple(fields["actor_net"])
    fields.update(overrides)
    return TrainConfig(**fields)
