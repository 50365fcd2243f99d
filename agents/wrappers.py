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
* ``observer_taus`` (non-empty) appends the disturbance observer's estimates of the unmodelled
  acceleration (:class:`baselines.observer.DisturbanceObserver`, one (x, y, z) triple per time
  constant, m/s^2; with ``estimate_differences`` each faster one minus the slowest, 3 (k - 1)
  columns, zero in any steady state). They are zero on the nominal model whatever the tracking
  error, so a residual that reads only them (``agents.residual_policy``, ``actor="disturbance"``)
  is its base there.
* ``history`` = h > 0 appends the last h steps' unfiltered disturbance measurements d_raw (3
  each, m/s^2, newest first) and the virtual inputs applied in those steps (3 each, divided by
  the env's v_max): what lets a policy tell rotor lag and action delay (the measurement follows
  the command with a lag, or one step late) from a disturbance (it does not follow). Needs the
  observer; with ``estimate_differences`` the measurements enter minus the slowest estimate.

* ``base`` names the hand design a residual agent rides on: ``"linear_error"`` (the paper's law,
  above) or a design of :data:`baselines.CONTROLLERS` that is a
  :class:`baselines.base.ResidualBase` (the observer designs, e.g.
  ``"linear_error_observer_tuned"``, and the Kalman designs, e.g. ``"kalman_adaptive"``). The
  design keeps its own estimator (it observes what this I/O observes and is told the final v),
  its guards act on the final v, and its env arguments (action Box, observation, twist gains:
  :func:`base_env_kwargs`) build the agent's envs; with a = 0 the agent *is* that design, bit for
  bit (tested). The agent records the design's tuned setting (:func:`base_setting`) and refuses to
  load onto another one.

* ``guard=True`` (a config's ``env.guard``) applies both guards of :mod:`baselines.guard` (on a
  design as base its own guards act instead, and a configuration requires ``env.guard: true``): the
  analytic controller of a residual agent runs with the setpoint limits (``SETPOINT_LIMITS``),
  and the final v_z is lifted to the tilt guard's floor (``GUARD_TILT``) before the env and the
  observer see it. Both are inactive on the nominal figure-8, so the untrained residual agent is
  still the analytic controller bit for bit.

* ``privileged=True`` appends the episode's plant parameters
  (:data:`quad_env.plant.PRIVILEGED`) for the critic of an asymmetric actor-critic: the
  training envs fill them (:meth:`AgentIO.set_privileged`); no actor reads them, and where nobody
  fills them (evaluation) they are zero.
* ``privileged_actor=True`` (a privileged teacher): the block is what its actor reads too -- the
  plant parameters minus the nominal plant's (:data:`quad_env.plant.PRIVILEGED_NOMINAL`, so zero
  there) and the true disturbance of the last step: the disturbance observer's measurement d_raw
  (m/s^2) on the observations without their noise (:meth:`quad_env.env.QuadEnv.true_observation`),
  which :meth:`reset` and :meth:`observe` then take as ``true_obs``, minus the estimate a base
  design cancels itself (its ``d_hat``, where it has one: the error of its estimate). Every env that flies such an
  agent fills them (training, :class:`agents.policy.AgentPolicy` bound to its env).

Observation layout: env observation, then the integral (3, if on), then the estimates (3 k, or
3 (k - 1) as differences),
then the history (6 h: h measurements, then h applied inputs), then the privileged block.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.bases import LAW, base_design, base_setting
from agents.registry import MODES
from baselines import LinearErrorController
from baselines.guard import DESIGN_MAX_THRUST, GUARD_TILT, SETPOINT_LIMITS, guard_tilt
from baselines.observer import DisturbanceObserver
from quad_env.params import vehicle_params
from quad_env.plant import PRIVILEGED, PRIVILEGED_NOMINAL
from quad_env.tasks import OBS


def meta_vehicle(meta: dict) -> str:
    """The vehicle an agent's I/O record (``agent.yaml``, a zip's metadata) was trained on: its own
    key, else its env arguments', else the Hummingbird (runs before the vehicles existed)."""
    return str(meta.get("vehicle", (meta.get("env_kwargs") or {}).get("vehicle", "hummingbird")))


class AgentIO:
    """Observation augmentation and action map of an agent over a batch of envs (stateful: call
    :meth:`reset`). Every method takes and returns arrays with one row per env; a single env is a
    batch of one."""

    def __init__(
        self,
        mode: str,
        action_high: np.ndarray,
        ctrl_dt: float,
        residual_scale: Sequence[float] | None = None,
        integral: bool = True,
        i_max: float = 2.0,
        observer_taus: Sequence[float] = (),
        vz_bandwidth: float = 20.0,
        history: int = 0,
        privileged: bool = False,
        guard: bool = False,
        privileged_actor: bool = False,
        base: str = LAW,
        estimate_differences: bool = False,
        base_kwargs: dict | None = None,
        vehicle: str = "hummingbird",
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.mode = mode
        self.action_high = np.asarray(action_high, dtype=np.float32)
        if (residual_scale is None) != (mode == "direct"):
            raise ValueError("a residual agent needs residual_scale; a direct agent has none")
        self.scale = None if residual_scale is None else np.asarray(residual_scale, dtype=np.float32)
        if self.scale is not None and self.scale.shape != self.action_high.shape:
            raise ValueError(f"residual_scale must have {len(self.action_high)} entries")
        self.ctrl_dt, self.integral, self.i_max = float(ctrl_dt), bool(integral), float(i_max)
        self.guard = bool(guard)
        self.vz_bandwidth = float(vz_bandwidth)
        limits = SETPOINT_LIMITS if self.guard else None
        self.base = str(base)  # the name (TrainConfig.base); the objects it stands for: design / law
        self.vehicle = str(vehicle)  # the env's (a name of quad_env.params.VEHICLES)
        self.params = vehicle_params(self.vehicle)
        self.design = base_design(self.base, ctrl_dt, vz_bandwidth, self.vehicle) if mode == "residual" else None
        self.law = (LinearErrorController(hold_dt=ctrl_dt, vz_bandwidth=vz_bandwidth, limits=limits)
                    if mode == "residual" and self.design is None else None)  # fmt: skip
        self.observer_taus = tuple(float(t) for t in observer_taus)
        if base_kwargs is not None and mode == "residual" and dict(base_kwargs) != base_setting(self.base):
            raise ValueError(
                f"this agent was trained on {self.base!r} at {dict(base_kwargs)}; the shipped setting is "
                f"now {base_setting(self.base)} (baselines/tuned/): retrain it, or restore that file"
            )
        if self.design is not None and not np.array_equal(self.design.input_box(), self.action_high[:3]):
            raise ValueError(f"base {base!r} flies with the action Box {tuple(self.design.input_box())}; "
                             "build the env with base_env_kwargs(base)")  # fmt: skip
        self.observer = (
            DisturbanceObserver(ctrl_dt, vz_bandwidth, self.observer_taus, v_max=self.action_high[:3])
            if self.observer_taus
            else None
        )
        self.estimate_differences = bool(estimate_differences)
        if self.estimate_differences and len(self.observer_taus) < 2:
            raise ValueError("estimate_differences needs at least two observer_taus")
        # the difference columns, indexed once: each faster estimate's (x, y, z), the slowest's
        # repeated beside them, and the slowest's repeated per history step
        k, n = (int(np.argmax(self.observer_taus)), len(self.observer_taus)) if self.observer_taus else (0, 0)
        slow = np.arange(3 * k, 3 * k + 3)
        self._fast_cols = np.array([c for c in range(3 * n) if c // 3 != k], dtype=np.intp)
        self._slow_cols = np.tile(slow, max(n - 1, 0))
        if int(history) != history or history < 0:
            raise ValueError(f"history must be an integer >= 0, got {history!r}")
        if history and self.observer is None:
            raise ValueError("history needs the disturbance observer (observer_taus)")
        self.history = int(history)
        self._slow_hist_cols = np.tile(slow, self.history)
        self.privileged_actor = bool(privileged_actor)
        if self.privileged_actor and (self.observer is None or self.history):
            raise ValueError("a privileged actor reads the estimates then the privileged block: it needs the "
                             "observer (observer_taus) and no history")  # fmt: skip
        self.privileged = bool(privileged) or self.privileged_actor
        self.n_privileged = (len(PRIVILEGED) + 3 * self.privileged_actor) if self.privileged else 0
        self._priv = np.zeros((1, len(PRIVILEGED) if self.privileged else 0))
        self.true_observer = None  # a privileged actor's observer on the observations without noise
        if self.privileged_actor:
            self.true_observer = DisturbanceObserver(
                ctrl_dt, vz_bandwidth, self.observer_taus[:1], v_max=self.action_high[:3]
            )
        self._i = np.zeros((1, 3))
        self._raw: np.ndarray | None = None
        self._hist_d = np.zeros((1, 3 * self.history))
        self._hist_v = np.zeros((1, 3 * self.history))

    @classmethod
    def from_meta(cls, meta: dict) -> AgentIO:
        """Rebuild from :meth:`meta` (a run's ``agent.yaml``; older runs lack the observer keys)."""
        scale = meta["residual_scale"] if meta["mode"] == "residual" else None  # older direct runs saved one
        vehicle = meta_vehicle(meta)
        return cls(meta["mode"], np.asarray(meta["action_high"]), meta["ctrl_dt"], scale,
                   meta["integral"], observer_taus=meta.get("observer_taus", ()),
                   vz_bandwidth=meta.get("vz_bandwidth", 20.0), history=meta.get("history", 0),
                   privileged=meta.get("privileged", False), guard=meta.get("guard", False),
                   base=meta.get("base", LAW), estimate_differences=meta.get("estimate_differences", False),
                   base_kwargs=meta.get("base_kwargs"), privileged_actor=meta.get("privileged_actor", False),
                   vehicle=vehicle)  # fmt: skip

    def meta(self) -> dict:
        """What :meth:`from_meta` needs (plain YAML types)."""
        return {
            "mode": self.mode,
            "action_high": self.action_high.astype(float).tolist(),
            "ctrl_dt": self.ctrl_dt,
            "residual_scale": None if self.scale is None else self.scale.astype(float).tolist(),
            "integral": self.integral,
            "observer_taus": list(self.observer_taus),
            "vz_bandwidth": self.vz_bandwidth,
            "history": self.history,
            "privileged": self.privileged,
            "privileged_actor": self.privileged_actor,
            "guard": self.guard,
            "base": self.base,
            "estimate_differences": self.estimate_differences,
            "base_kwargs": base_setting(self.base) if self.mode == "residual" else {},
            **({} if self.vehicle == "hummingbird" else {"vehicle": self.vehicle}),
        }

    @property
    def n_estimates(self) -> int:
        """Columns of the estimates in the agent observation (3 per time constant; 3 fewer as differences)."""
        if self.observer is None:
            return 0
        return self.observer.dim - (3 if self.estimate_differences else 0)

    def obs_dim(self, env_dim: int) -> int:
        return (env_dim + (3 if self.integral else 0) + self.n_estimates + 6 * self.history
                + self.n_privileged)  # fmt: skip

    def set_privileged(self, out: np.ndarray, values: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Set the privileged block of every row (``rows`` None) or of ``rows`` to ``values``, in
        the state (the next observations carry it) and in ``out``, the observations just returned
        for those rows by :meth:`reset`; returns ``out``."""
        if self.privileged:
            values = np.asarray(values, dtype=float).reshape(-1, len(PRIVILEGED))
            if self.privileged_actor:
                values = values - np.asarray(PRIVILEGED_NOMINAL)
            if rows is None:
                self._priv[:] = values
            else:
                self._priv[rows] = values
            out[:, -self.n_privileged : out.shape[1] - self.n_privileged + len(PRIVILEGED)] = values
        return out

    def observer_slice(self, env_dim: int) -> tuple[int, int]:
        """Columns (start, stop) of the disturbance columns in the agent observation: the estimates,
        then the history's measurements d_raw -- everything that is zero on the nominal model."""
        start = env_dim + (3 if self.integral else 0)
        return start, start + (self.n_estimates + 3 * self.history if self.observer else 0)

    def reset(self, raw_obs: np.ndarray, rows: np.ndarray | None = None,
              true_obs: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """Start episodes: every row of the batch ``raw_obs`` (n, env_dim), or only the batch rows
        ``rows`` (``raw_obs`` then holds those rows' new observations; ``true_obs`` the same rows
        without noise, for a privileged actor). Returns their agent observations."""
        raw_obs = np.atleast_2d(raw_obs)
        self._truth(raw_obs, true_obs, rows, start=True)
        if rows is None:
            self._priv = np.zeros((len(raw_obs), self._priv.shape[1]))
            self._i = np.zeros((len(raw_obs), 3))
            self._hist_d = np.zeros((len(raw_obs), 3 * self.history))
            self._hist_v = np.zeros((len(raw_obs), 3 * self.history))
            if self.observer is not None:
                self.observer.reset()
                self.observer.update(raw_obs)
            if self.design is not None:
                self.design.reset()
                self.design.observe(raw_obs)
            self._raw = raw_obs
            return self._augment(raw_obs, self._i, self.observer.d_hat if self.observer else None,
                                 self._hist_d, self._hist_v, self._priv)  # fmt: skip
        self._i[rows] = 0.0
        self._priv[rows] = 0.0
        self._hist_d[rows] = 0.0
        self._hist_v[rows] = 0.0
        if self.observer is not None:
            self.observer.restart(rows, raw_obs)
        if self.design is not None:
            self.design.restart(rows, raw_obs)
        self._raw[rows] = raw_obs
        return self._augment(raw_obs, self._i[rows], self.observer.d_hat[rows] if self.observer else None,
                             self._hist_d[rows], self._hist_v[rows], self._priv[rows], rows)  # fmt: skip

    def _truth(self, raw_obs: np.ndarray, true_obs: np.ndarray | None, rows: np.ndarray | None, start: bool) -> None:
        """Fold the observations without noise into the true disturbance (a privileged actor's)."""
        if self.true_observer is None:
            return
        if true_obs is None:
            raise ValueError("a privileged actor reads the truth: give true_obs (the env's observation without noise)")
        true_obs = np.atleast_2d(np.asarray(true_obs, dtype=np.float64))
        if start and rows is None:
            self.true_observer.reset()
            self.true_observer.update(true_obs)
        elif start:
            self.true_observer.restart(rows, true_obs)
        else:
            self.true_observer.update(true_obs)

    def observe(self, raw_obs: np.ndarray, true_obs: np.ndarray | None = None) -> np.ndarray:
        """Agent observations (n, obs_dim) from the env's (n, env_dim) after an agent step;
        integrates e_p over the step and folds the step into the disturbance estimate
        (``true_obs``: the same without noise, for a privileged actor)."""
        raw_obs = np.atleast_2d(raw_obs)
        self._truth(raw_obs, true_obs, None, start=False)
        self._raw = raw_obs
        if self.integral:
            self._i = np.clip(self._i + raw_obs[:, OBS.e_p] * self.ctrl_dt, -self.i_max, self.i_max)
        d_hat = self.observer.update(raw_obs) if self.observer is not None else None
        if self.design is not None:
            self.design.observe(raw_obs)
        if self.history:
            self._hist_d = np.concatenate([self.observer.d_raw, self._hist_d[:, :-3]], axis=1)
        return self._augment(raw_obs, self._i, d_hat, self._hist_d, self._hist_v, self._priv)

    def _augment(self, raw: np.ndarray, integral: np.ndarray, d_hat: np.ndarray | None, hist_d: np.ndarray,
                 hist_v: np.ndarray, priv: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        true_d = None
        if self.true_observer is not None:
            true_d = self.true_observer.d_raw if rows is None else self.true_observer.d_raw[rows]
            base = getattr(self.design, "d_hat", None)  # what the base design cancels already
            if base is not None:
                true_d = true_d - (base if rows is None else base[rows])
        parts = [raw]
        if self.integral:
            parts.append(integral)
        if d_hat is not None:
            parts.append(self._estimates(d_hat))
        if self.history:
            if self.estimate_differences:  # the measurements, too, against the slowest estimate
                hist_d = hist_d - d_hat[:, self._slow_hist_cols]
            parts += [hist_d, hist_v]
        if self.privileged:
            parts.append(priv)
        if self.privileged_actor:  # the true disturbance of the last step (minus the base's estimate)
            parts.append(true_d)
        return (np.concatenate(parts, axis=1) if len(parts) > 1 else raw).astype(np.float32)

    def _estimates(self, d_hat: np.ndarray) -> np.ndarray:
        """The estimate columns: the levels, or each faster estimate minus the slowest (the
        history's measurements then also enter minus the slowest estimate: :meth:`_augment`)."""
        if not self.estimate_differences:
            return d_hat
        return d_hat[:, self._fast_cols] - d_hat[:, self._slow_cols]

    def action(self, a: np.ndarray) -> np.ndarray:
        """Env actions (n, 3), virtual inputs, for the policy's a in [-1, 1]^3 (n, 3)."""
        a = np.clip(np.atleast_2d(np.asarray(a, dtype=np.float32)), -1.0, 1.0)
        if self.mode == "direct":
            v = a * self.action_high
        elif self.design is not None:  # the design's command, its guards on the final v
            raw = np.asarray(self._raw, dtype=np.float64)
            v = self.design.finish(self.design.command(raw) + self.scale * a, raw)
        else:
            base, _ = self.law.predict(self._raw)
            v = base + self.scale * a
        if self.guard and self.design is None:
            guard_tilt(v, self._raw, GUARD_TILT, params=self.params, max_thrust=DESIGN_MAX_THRUST)
        if self.observer is not None:
            self.observer.applied(v)
        if self.true_observer is not None:
            self.true_observer.applied(v)
        if self.history:
            applied = np.clip(v[:, :3], -self.action_high[:3], self.action_high[:3]) / self.action_high[:3]
            self._hist_v = np.concatenate([applied, self._hist_v[:, :-3]], axis=1)
        #: The v of the last call (what a cloning expert's estimator is told: agents.imitation).
        self.last_v = v
        return v


class TrainingTerms:
    """The agent-side reward terms added during training only (the env's reward stays the id's):

    * ``residual`` = -w_r ||a||^2 for residual agents: the residual stays at zero unless it pays for
      itself, which keeps the analytic controller's nominal precision;
    * ``tilt`` = -w_t max(0, tilt - margin)^2 [tilt in rad]: a tilt-margin penalty that grows
      before the 70 deg (1.22 rad) termination, so the crash in a start transient has a gradient
      leading to it rather than only the termination penalty at its end.

    Both are reported in ``info`` (``reward_residual``, ``reward_tilt``) by the single-env wrapper.
    """

    def __init__(self, residual_penalty: float, tilt_penalty: float, tilt_margin: float) -> None:
        for name, value in (("residual_penalty", residual_penalty), ("tilt_penalty", tilt_penalty),
                            ("tilt_margin", tilt_margin)):  # fmt: skip
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        self.residual_penalty, self.tilt_penalty = float(residual_penalty), float(tilt_penalty)
        self.tilt_margin = float(tilt_margin)

    def for_mode(self, mode: str) -> TrainingTerms:
        """These terms for an agent of ``mode`` (the residual penalty acts on residual agents only)."""
        return self if mode == "residual" else TrainingTerms(0.0, self.tilt_penalty, self.tilt_margin)

    def __bool__(self) -> bool:
        return bool(self.residual_penalty or self.tilt_penalty)

    def terms(self, a: np.ndarray, tilt: np.ndarray) -> dict[str, np.ndarray]:
        """The terms per row for the policy's actions ``a`` (n, 3) and the tilts ``tilt`` (n,) [rad]."""
        out = {}
        if self.residual_penalty:
            a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
            out["residual"] = -self.residual_penalty * np.sum(a * a, axis=-1)
        if self.tilt_penalty:
            over = np.maximum(np.asarray(tilt, dtype=np.float64) - self.tilt_margin, 0.0)
            out["tilt"] = -self.tilt_penalty * over * over
        return out


class AgentEnv(gym.Wrapper):
    """Training wrapper: observation and action spaces as the policy sees them, and the
    training-only reward terms of :class:`TrainingTerms` (residual penalty for residual agents,
    tilt-margin penalty), each in ``info`` as ``reward_<name>``."""

    def __init__(self, env: gym.Env, io: AgentIO, terms: TrainingTerms | None = None) -> None:
        super().__init__(env)
        self.io = io
        self.terms = (terms or TrainingTerms(0.0, 0.0, 0.0)).for_mode(io.mode)
        dim = io.obs_dim(env.observation_space.shape[0])
        self.observation_space = spaces.Box(-np.inf, np.inf, (dim,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, env.action_space.shape, dtype=np.float32)

    def _truth(self) -> np.ndarray | None:
        return self.env.unwrapped.true_observation()[None] if self.io.privileged_actor else None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        out = self.io.reset(obs[None], true_obs=self._truth())
        if self.io.privileged:
            out = self.io.set_privileged(out, self.env.unwrapped.fx.privileged())
        return out[0], info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.io.action(action)[0])
        if self.terms:
            for name, value in self.terms.terms(np.asarray(action)[None], np.array([info["tilt"]])).items():
                info[f"reward_{name}"] = float(value[0])
                reward = reward + info[f"reward_{name}"]
        return self.io.observe(obs[None], self._truth())[0], reward, terminated, truncated, info
