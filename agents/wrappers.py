"""The agent's view of the env: observation augmentation and the direct / residual action maps.

The same :class:`AgentIO` object is used by the training wrapper (:class:`AgentEnv`) and by the
evaluation adapter (:class:`agents.policy.AgentPolicy`), so a saved agent acts exactly as it was
trained.

* ``mode="direct"``: the policy's a in [-1, 1]^3 is rescaled to the env's virtual-input Box,
  v = a * v_max.
* ``mode="residual"``: v = v_analytic(obs) + scale * a, with v_analytic the paper's linear error
  controller (:class:`baselines.LinearErrorController`, agent rate) on the raw observation. The
  env clips v to its Box; with a = 0 the agent *is* the analytic controller, bit for bit.
* ``integral=True`` appends the time integral of the position error (clipped to +-``i_max``
  m s), the obvious remedy for constant disturbances (wind, payload) that a memoryless policy
  cannot otherwise infer.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines import LinearErrorController

MODES = ("direct", "residual")


class AgentIO:
    """Observation augmentation and action map of one agent (stateful: call :meth:`reset`)."""

    def __init__(
        self,
        mode: str,
        action_high: np.ndarray,
        ctrl_dt: float,
        residual_scale: Sequence[float] = (576.0, 576.0, 8.0),
        integral: bool = True,
        i_max: float = 2.0,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.mode = mode
        self.action_high = np.asarray(action_high, dtype=np.float32)
        self.scale = np.asarray(residual_scale, dtype=np.float32)
        if self.scale.shape != self.action_high.shape:
            raise ValueError(f"residual_scale must have {len(self.action_high)} entries")
        self.ctrl_dt, self.integral, self.i_max = float(ctrl_dt), bool(integral), float(i_max)
        self.base = LinearErrorController(hold_dt=ctrl_dt) if mode == "residual" else None
        self._i = np.zeros(3)
        self._raw = None

    def obs_dim(self, env_dim: int) -> int:
        return env_dim + (3 if self.integral else 0)

    def reset(self, raw_obs: np.ndarray) -> np.ndarray:
        self._i[:] = 0.0
        if self.base is not None:
            self.base.reset()
        return self.observe(raw_obs, accumulate=False)

    def observe(self, raw_obs: np.ndarray, accumulate: bool = True) -> np.ndarray:
        """Agent observation from the env's; integrates e_p over the last agent step."""
        self._raw = raw_obs
        if not self.integral:
            return raw_obs
        if accumulate:
            self._i = np.clip(self._i + raw_obs[0:3] * self.ctrl_dt, -self.i_max, self.i_max)
        return np.concatenate([raw_obs, self._i]).astype(np.float32)

    def action(self, a: np.ndarray) -> np.ndarray:
        """The env action (virtual input) for the policy's a in [-1, 1]^3."""
        a = np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)
        if self.mode == "direct":
            return a * self.action_high
        base, _ = self.base.predict(self._raw)
        return base + self.scale * a


class AgentEnv(gym.Wrapper):
    """Training wrapper: observation and action spaces as the policy sees them.

    ``residual_penalty`` adds the reward term ``residual`` = -w ||a||^2 (in ``info`` as
    ``reward_residual``) for residual agents: the residual stays at zero unless it pays for itself,
    which keeps the analytic controller's nominal precision.
    """

    def __init__(self, env: gym.Env, io: AgentIO, residual_penalty: float = 0.0) -> None:
        super().__init__(env)
        self.io = io
        self.residual_penalty = float(residual_penalty) if io.mode == "residual" else 0.0
        dim = io.obs_dim(env.observation_space.shape[0])
        self.observation_space = spaces.Box(-np.inf, np.inf, (dim,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, env.action_space.shape, dtype=np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self.io.reset(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.io.action(action))
        if self.residual_penalty:
            a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
            info["reward_residual"] = -self.residual_penalty * float(a @ a)
            reward = reward + info["reward_residual"]
        return self.io.observe(obs), reward, terminated, truncated, info
