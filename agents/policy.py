"""A trained agent behind the shared controller interface (``predict`` / ``reset`` / ``env_kwargs``).

:func:`load_policy` restores a run's model, its observation-normalisation statistics and its
:class:`~agents.wrappers.AgentIO` (mode, residual scale, integral), so that
``quad_env.evaluation`` runs it on the raw env exactly like the baselines.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.runs import (
    config_from_run,
    make_vec_env,
    matching_vecnormalize,
    raw_columns,
    raw_pool,
    raw_scale,
    run_dir_of,
)
from agents.wrappers import AgentIO


class AgentPolicy:
    """SB3 model + normalisation + agent I/O as one controller."""

    #: ``predict`` takes a batch (the agent I/O is batched), as the baselines' does.
    batched = True

    def __init__(self, model: Any, io: AgentIO, obs_rms: Any | None, clip_obs: float, env_kwargs: dict,
                 name: str = "agent", epsilon: float = 1e-8,
                 raw_columns: tuple[int, int] | None = None, raw_scale: float | None = None,
                 raw_pool: tuple[tuple[int, int], ...] = ()) -> None:  # fmt: skip
        self.model, self.io, self.obs_rms, self.raw_columns = model, io, obs_rms, raw_columns
        self.raw_scale, self.raw_pool = raw_scale, tuple(raw_pool)
        self.clip_obs, self.epsilon, self.name = clip_obs, epsilon, name
        self._env_kwargs = dict(env_kwargs)
        self._fresh = True

    def env_kwargs(self) -> dict:
        return dict(self._env_kwargs)

    def reset(self) -> None:
        self._fresh = True

    def _normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        from agents.residual_policy import ESTIMATE_SCALE, normalize

        scale = ESTIMATE_SCALE if self.raw_scale is None else self.raw_scale
        return normalize(obs, self.obs_rms.mean, self.obs_rms.var, self.clip_obs, self.epsilon, self.raw_columns,
                         scale, self.raw_pool)  # fmt: skip

    def predict(self, observation: np.ndarray, state: object = None, episode_start: object = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:  # fmt: skip
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        aug = self.io.reset(batch) if self._fresh else self.io.observe(batch)
        self._fresh = False
        a, _ = self.model.predict(self._normalize(aug), deterministic=deterministic)
        v = self.io.action(a).astype(np.float32)
        return (v[0] if single else v), None


def load_policy(path: str | Path, name: str | None = None) -> AgentPolicy:
    """Load ``final_model.zip`` (or a checkpoint) of a run directory made by :mod:`agents.train`."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    path = Path(path)
    run_dir = run_dir_of(path)
    meta = yaml.safe_load((run_dir / "agent.yaml").read_text())
    model = PPO.load(path, device="cpu")
    stats = matching_vecnormalize(path, run_dir)
    obs_rms, clip_obs = None, 10.0
    if stats is not None:
        with open(stats, "rb") as f:
            vn = pickle.load(f)
        obs_rms, clip_obs = vn.obs_rms, vn.clip_obs
    return AgentPolicy(model, AgentIO.from_meta(meta), obs_rms, clip_obs, meta.get("env_kwargs", {}),
                       name or run_dir.name, raw_columns=raw_columns(meta), raw_scale=raw_scale(meta),
                       raw_pool=raw_pool(meta))  # fmt: skip


def make_eval_vec_env(path: str | Path, scenario: str = "nominal", n_envs: int = 1) -> Any:
    """A VecEnv on which SB3's ``evaluate_policy(PPO.load(path), venv)`` runs a saved agent.

    The run's AgentEnv wrapper and its frozen observation normalisation (no reward
    normalisation), on ``scenario``.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    run_dir = run_dir_of(path)
    config = config_from_run(run_dir, scenario=scenario, n_envs=n_envs, residual_penalty=0.0, vec_env="dummy")
    venv = make_vec_env(config)
    stats = matching_vecnormalize(path, run_dir)
    if stats is None:
        return venv
    venv = VecNormalize.load(str(stats), venv)
    venv.training, venv.norm_reward = False, False
    return venv
