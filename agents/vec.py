"""An SB3 ``VecEnv`` over :class:`quad_env.vector.QuadVectorEnv` (``TrainConfig.vec_env="quad"``).

Each sub-env gets its own :class:`~agents.wrappers.AgentIO` (residual / direct map, error integral),
episodes are reported in ``info["episode"]`` like SB3's ``Monitor``, and a finished episode's last
observation is ``info["terminal_observation"]`` (with ``TimeLimit.truncated``), as SB3 expects.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from agents.wrappers import AgentIO
from quad_env.vector import INFO_KEYS, QuadVectorEnv


class QuadSB3VecEnv(VecEnv):
    """SB3 view of a batched quad_env vector env, through per-env :class:`AgentIO`."""

    def __init__(self, venv: QuadVectorEnv, make_io: Callable[[], AgentIO], residual_penalty: float = 0.0) -> None:
        self.venv = venv
        self.ios = [make_io() for _ in range(venv.num_envs)]
        dim = self.ios[0].obs_dim(venv.single_observation_space.shape[0])
        obs_space = spaces.Box(-np.inf, np.inf, (dim,), dtype=np.float32)
        act_space = spaces.Box(-1.0, 1.0, venv.single_action_space.shape, dtype=np.float32)
        super().__init__(venv.num_envs, obs_space, act_space)
        self.residual_penalty = residual_penalty if self.ios[0].mode == "residual" else 0.0
        self._actions: np.ndarray | None = None
        self._ret = np.zeros(self.num_envs)
        self._len = np.zeros(self.num_envs, dtype=np.int64)
        self._t0 = time.time()

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds) if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._ret[:] = 0.0
        self._len[:] = 0
        return np.stack([io.reset(o) for io, o in zip(self.ios, obs, strict=True)])

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self):
        acts = np.stack([io.action(a) for io, a in zip(self.ios, self._actions, strict=True)])
        obs, rewards, terminated, truncated, info = self.venv.step(acts)
        if self.residual_penalty:
            a = np.clip(self._actions, -1.0, 1.0).astype(np.float64)
            rewards = rewards - self.residual_penalty * np.sum(a * a, axis=1)
        dones = terminated | truncated
        self._ret += rewards
        self._len += 1
        out = np.empty((self.num_envs, *self.observation_space.shape), dtype=np.float32)
        infos: list[dict[str, Any]] = []
        for i, io in enumerate(self.ios):
            item: dict[str, Any] = {key: info[key][i] for key in INFO_KEYS}
            if dones[i]:
                item["terminal_observation"] = io.observe(info["final_obs"][i])
                item["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                item["episode"] = {"r": float(self._ret[i]), "l": int(self._len[i]), "t": time.time() - self._t0}
                self._ret[i], self._len[i] = 0.0, 0
                out[i] = io.reset(obs[i])
            else:
                out[i] = io.observe(obs[i])
            infos.append(item)
        return out, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list:
        return [getattr(self.venv.envs[i], attr_name) for i in self._idx(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for i in self._idx(indices):
            setattr(self.venv.envs[i], attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
        return [getattr(self.venv.envs[i], method_name)(*args, **kwargs) for i in self._idx(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._idx(indices)]

    def _idx(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)
