"""An SB3 ``VecEnv`` over :class:`quad_env.vector.QuadVectorEnv` (``TrainConfig.vec_env="quad"``).

One batched :class:`~agents.wrappers.AgentIO` maps all envs' actions and observations in a few
numpy operations per step (no Python per env). Episodes are reported in ``info["episode"]`` like
SB3's ``Monitor``, a finished episode's last observation is ``info["terminal_observation"]``
(with ``TimeLimit.truncated``) and its termination reason ``info["termination_reason"]``, as SB3
and the training callbacks expect. The per-env info dicts carry only those keys; the whole step's
info arrays (the keys of :data:`quad_env.info.INFO_KEYS`) are :attr:`QuadSB3VecEnv.batch_info`,
which :mod:`agents.train`'s logger reads as arrays.

:attr:`QuadSB3VecEnv.followers` are further agent I/Os stepped in lockstep with the agent's: the
same raw observations, the same actions, the same resets (a teacher's view of the envs a student
flies, :mod:`agents.imitation`); :attr:`QuadSB3VecEnv.follower_obs` holds their last
observations. A privileged actor's I/O (the agent's or a follower's) is given the observations
without noise.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from agents.wrappers import AgentIO, TrainingTerms
from quad_env.vector import QuadVectorEnv


class QuadSB3VecEnv(VecEnv):
    """SB3 view of a batched quad_env vector env, through one batched :class:`AgentIO`."""

    def __init__(self, venv: QuadVectorEnv, io: AgentIO, terms: TrainingTerms | None = None) -> None:
        self.venv = venv
        self.io = io
        dim = io.obs_dim(venv.single_observation_space.shape[0])
        obs_space = spaces.Box(-np.inf, np.inf, (dim,), dtype=np.float32)
        act_space = spaces.Box(-1.0, 1.0, venv.single_action_space.shape, dtype=np.float32)
        super().__init__(venv.num_envs, obs_space, act_space)
        self.terms = (terms or TrainingTerms(0.0, 0.0, 0.0)).for_mode(io.mode)
        self._actions: np.ndarray | None = None
        self._ret = np.zeros(self.num_envs)
        self._len = np.zeros(self.num_envs, dtype=np.int64)
        self._t0 = time.time()
        #: The last step's info arrays (one row per env, before autoreset).
        self.batch_info: dict[str, np.ndarray] = {}
        #: Agent I/Os stepped beside the agent's (same observations, actions and resets).
        self.followers: list[AgentIO] = []
        #: Their last agent observations, one array per follower.
        self.follower_obs: list[np.ndarray] = []

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds) if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._ret[:] = 0.0
        self._len[:] = 0
        self.follower_obs = [self._start(f, obs) for f in self.followers]
        return self._start(self.io, obs)

    def _start(self, io: AgentIO, obs: np.ndarray) -> np.ndarray:
        out = io.reset(obs, true_obs=self.venv.true_obs if io.privileged_actor else None)
        return io.set_privileged(out, self.venv.privileged()) if io.privileged else out

    def _advance(self, io: AgentIO, obs: np.ndarray, info: dict, done: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``io``'s observations after the env step and the finished episodes' last ones: a
        finished episode's last step folds into its state, then its new episode starts."""
        truth = self.venv.true_obs if io.privileged_actor else None
        if not len(done):
            return io.observe(obs, truth), obs[:0]
        last = obs.copy()
        last[done] = np.stack(info["final_obs"][done])
        if truth is not None:
            truth = truth.copy()
            truth[done] = self.venv.final_true_obs[done]
        out = io.observe(last, truth)
        fresh = io.reset(obs[done], rows=done, true_obs=None if truth is None else self.venv.true_obs[done])
        if io.privileged:  # the new episodes' plants (the finished ones' stay in their last obs)
            fresh = io.set_privileged(fresh, self.venv.privileged(done), rows=done)
        terminal = out[done].copy()
        out[done] = fresh
        return out, terminal

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self):
        for f in self.followers:
            f.action(self._actions)
        obs, rewards, terminated, truncated, info = self.venv.step(self.io.action(self._actions))
        if self.terms:
            for value in self.terms.terms(self._actions, info["tilt"]).values():
                rewards = rewards + value
        self.batch_info = info
        dones = terminated | truncated
        self._ret += rewards
        self._len += 1
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        done = np.flatnonzero(dones)
        self.follower_obs = [self._advance(f, obs, info, done)[0] for f in self.followers]
        out, terminal = self._advance(self.io, obs, info, done)
        if len(done):
            now = time.time() - self._t0
            for k, i in enumerate(done):
                infos[i] = {
                    "terminal_observation": terminal[k],
                    "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                    "episode": {"r": float(self._ret[i]), "l": int(self._len[i]), "t": now},
                    "termination_reason": info["termination_reason"][i],
                }
            self._ret[done], self._len[done] = 0.0, 0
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
