"""Action layers: each owns its ``action_space`` and turns an action into rotor thrusts.

* :class:`Linearized` (default) -- the action is the virtual input v = (v_x, v_y, v_z) =
  (x'''', y'''', z'') in the world frame [m/s^4, m/s^4, m/s^2]; the exact linearising law of
  [Buhl2011] turns it into rotor thrusts, by default at every RK4 stage (``law="exact"``).
* :class:`Wrench` -- total thrust S [N] and body torques (M_x, M_y, M_z) [N m] in body FLU.
* :class:`Rotors` -- the four rotor thrusts [N].

Every layer clips out-of-bound actions to its Box (the number of clipped components is reported
in ``info["action_clipped"]``) and refuses NaN or inf with a ``ValueError``.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from quad_env import kernel as K
from quad_env.params import QuadParams
from quad_env.physics import ControlCallback, FlatStart, Physics
from quad_env.references import Reference

#: Default half-widths of the linearised layer's Box (v_x, v_y, v_z) [m/s^4, m/s^4, m/s^2].
DEFAULT_V_MAX = (100.0, 100.0, 8.0)


@K.jit
def effort_row(action, mid, half):
    """Squared norm of an action relative to its Box: sum(((a - mid) / half)^2) (0 at the centre)."""
    e = 0.0
    for k in range(len(action)):
        x = (action[k] - mid[k]) / half[k]
        e += x * x
    return e


@dataclass
class LayerContext:
    """What a layer needs from the env, handed over once at construction."""

    physics: Physics
    params: QuadParams  # the model the controller side assumes (nominal)
    prm: np.ndarray  # packed law parameters (``kernel.P_*``)
    ctrl_dt: float
    sim_dt: float
    reference: Reference


class ActionLayer(abc.ABC):
    """Turns actions into rotor thrusts. One object per env (it holds per-step buffers)."""

    name: str = ""
    action_space: spaces.Box

    def __init__(self) -> None:
        self.ctx: LayerContext | None = None
        self.counters = np.zeros(K.N_COUNT)

    def bind(self, ctx: LayerContext) -> None:
        """Attach to an env; builds the action space and buffers. A layer serves one env only."""
        if self.ctx is not None:
            raise ValueError(f"this {type(self).__name__} is bound to an env already; give each env its own layer")
        self.ctx = ctx
        self.action_space = self._make_space(ctx)
        #: The Box as float64 arrays: bounds, centre and half-width (what clipping and effort use).
        self.box_low = self.action_space.low.astype(np.float64)
        self.box_high = self.action_space.high.astype(np.float64)
        self.box_mid = 0.5 * (self.box_high + self.box_low)
        self.box_half = 0.5 * (self.box_high - self.box_low)

    @abc.abstractmethod
    def _make_space(self, ctx: LayerContext) -> spaces.Box:
        """The layer's action space for this env."""

    def check(self, action: np.ndarray) -> tuple[np.ndarray, int]:
        """Validate and clip an action. Returns (clipped float64 action, number clipped)."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"{self.name} action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"{self.name} action contains NaN or inf: {a}")
        clipped = np.empty_like(a)
        return clipped, K.clip_row(a, self.box_low, self.box_high, clipped)

    def effort(self, action: np.ndarray) -> float:
        """Squared norm of the action relative to the Box half-width (0 at the Box centre)."""
        return effort_row(action, self.box_mid, self.box_half)

    def reset(self, start: FlatStart | None = None) -> None:  # noqa: B027 - optional hook
        """Called at env reset, after the state is set; ``start``: an episode that starts on the
        reference (the thrust and the v_z filter state it needs), None for a start at rest."""

    def neutral_action(self) -> np.ndarray:
        """The action that holds hover on the nominal model (v = 0 for the linearising layers)."""
        return np.zeros(self.action_space.shape)

    @abc.abstractmethod
    def begin(self, action: np.ndarray, t: float) -> None:
        """Start an agent step at time t with a checked action."""

    #: Installed as ``mjcb_control`` during the physics steps (None: ``ctrl`` held per step).
    callback: ControlCallback | None = None

    def before_substep(self, k: int, t: float) -> None:  # noqa: B027 - optional hook
        """Called before physics step k of the agent step (sampled laws use it)."""

    needs_substep_hook: bool = False

    @abc.abstractmethod
    def flat_outputs(self, diag: np.ndarray) -> None:
        """Fill ``diag`` with S, S', x'', x''' (world) at the current state."""

    @property
    def virtual_input(self) -> np.ndarray | None:
        """The virtual input v in force (world frame), or None for non-linearising layers."""
        return None


class Linearized(ActionLayer):
    """Virtual input v = (x'''', y'''', z'') -> rotor thrusts through the exact law.

    Args:
        law: ``"exact"`` evaluates the law at every RK4 stage through ``mjcb_control`` (the
            closed loop is then a smooth ODE and x'''' = v_x holds to integrator precision);
            ``"sampled"`` evaluates it every ``law_dt`` and holds the rotor thrusts in between,
            like a flight controller running at 1/law_dt.
        law_dt: Period of the sampled law [s]; a multiple of ``sim_dt`` dividing ``ctrl_dt``.
            Defaults to ``sim_dt``.
        vz_transition: How a new v_z reaches the plant. ``"filter"`` (default) passes v_z
            through the critically damped linear filter v_f'' = w^2 (v_z - v_f) - 2 w v_f'
            (w = ``vz_bandwidth``), solved in closed form at every stage, and hands the law the
            filter's exact v_f' and v_f'': S stays C^1, so x'''' = v_x holds exactly while v_z
            changes, and z'' = v_f, z''' = v_f' (both in the observation: the filter state is
            observed). ``"hold"`` applies v_z at once: S jumps with v_z, so x'' and y'' jump while
            the thrust axis is tilted -- the coupling the paper's law removes only when v_z',
            v_z'' are known. ``scripts/measure_exactness.py`` measures both.
        vz_bandwidth: w of the v_z filter [rad/s].
        v_max: Half-widths of the action Box (v_x, v_y, v_z) [m/s^4, m/s^4, m/s^2].
        command_yaw: Adds a 4th action component: twist acceleration feedforward [rad/s^2],
            added to the yaw PD law.
        native: Install the law as a compiled C callback (:mod:`quad_env.native`) where this
            MuJoCo allows it (a ``RuntimeWarning`` says when it does not); False forces the Python
            callback (bit-identical, slower). After binding, the attribute ``native`` is true
            only when the native callback is the one installed.
    """

    name = "linearized"

    def __init__(
        self,
        law: str = "exact",
        law_dt: float | None = None,
        vz_transition: str = "filter",
        vz_bandwidth: float = 20.0,
        v_max: Sequence[float] = DEFAULT_V_MAX,
        command_yaw: bool = False,
        yaw_acc_max: float = 20.0,
        native: bool = True,
    ) -> None:
        super().__init__()
        if law not in ("exact", "sampled"):
            raise ValueError(f"law must be 'exact' or 'sampled', got {law!r}")
        if vz_transition not in ("filter", "hold"):
            raise ValueError(f"vz_transition must be 'filter' or 'hold', got {vz_transition!r}")
        if not (math.isfinite(vz_bandwidth) and vz_bandwidth > 0):
            raise ValueError(f"vz_bandwidth must be finite and > 0, got {vz_bandwidth!r}")
        self.vz_bandwidth = float(vz_bandwidth) if vz_transition == "filter" else 0.0
        v_max = tuple(float(x) for x in v_max)
        if len(v_max) != 3 or not all(math.isfinite(x) and x > 0 for x in v_max):
            raise ValueError(f"v_max must be three positive finite numbers, got {v_max!r}")
        self.law, self.law_dt, self.vz_transition = law, law_dt, vz_transition
        self.v_max, self.command_yaw, self.yaw_acc_max = v_max, bool(command_yaw), float(yaw_acc_max)
        self.native_requested = bool(native)
        self.native = False
        self.cmd = np.zeros(K.N_CMD)
        self.diag = np.zeros(K.N_DIAG)
        self._scratch = np.zeros(4)
        self._every = 1

    def _make_space(self, ctx: LayerContext) -> spaces.Box:
        high = np.array([*self.v_max, *((self.yaw_acc_max,) if self.command_yaw else ())], dtype=np.float32)
        return spaces.Box(-high, high, dtype=np.float32)

    def bind(self, ctx: LayerContext) -> None:
        super().bind(ctx)
        if self.law == "sampled":
            law_dt = ctx.sim_dt if self.law_dt is None else float(self.law_dt)
            every = round(law_dt / ctx.sim_dt)
            if every < 1 or abs(every * ctx.sim_dt - law_dt) > 1e-9 * law_dt:
                raise ValueError(f"law_dt={law_dt} must be a positive multiple of sim_dt={ctx.sim_dt}")
            n_law = ctx.ctrl_dt / law_dt
            if round(n_law) < 1 or abs(n_law - round(n_law)) > 1e-9:
                raise ValueError(f"law_dt={law_dt} must divide ctrl_dt={ctx.ctrl_dt}")
            self._every = every
            self.needs_substep_hook = True
            self.callback = None
        elif self.law_dt is not None:
            raise ValueError("law_dt applies to law='sampled' only")
        else:
            self.callback = self._make_callback()

    def use_rows(self, cmd: np.ndarray, diag: np.ndarray, counters: np.ndarray) -> None:
        """Work on the given arrays (rows of a batch) instead of this layer's own, and re-attach the
        callback to them. For the batched vector env; the arrays must outlive the env's use."""
        if self.ctx is None:
            raise RuntimeError("bind the layer to an env before use_rows")
        cmd[:], diag[:], counters[:] = self.cmd, self.diag, self.counters
        self.cmd, self.diag, self.counters = cmd, diag, counters
        if self.law == "exact":
            self.callback = self._make_callback()

    def _make_callback(self) -> ControlCallback:
        from quad_env import native

        ph = self.ctx.physics
        self.native = self.native_requested and native.available(ph.data)
        if self.native:
            native.attach(ph.data, self.cmd, self.ctx.prm, self.diag, self.counters)
            return native.callback()
        if self.native_requested:
            native.warn_unavailable()
        law_stage, qpos, qvel, cmd, prm = K.law_stage, ph.qpos, ph.qvel, self.cmd, self.ctx.prm
        ctrl, diag, counters = ph.ctrl, self.diag, self.counters

        def control(model: object, data: object) -> None:
            law_stage(data.time, qpos, qvel, cmd, prm, ctrl, diag, counters)

        return control

    def reset(self, start: FlatStart | None = None) -> None:
        # At rest: v = 0 and the v_z filter at rest (z^(2) = z^(3) = 0), consistent with hover. On the
        # reference: the filter at its z acceleration and jerk with that acceleration held.
        self.cmd[:] = 0.0
        self.cmd[K.C_WF] = self.vz_bandwidth
        if start is not None:
            self.cmd[K.C_VZ0], self.cmd[K.C_VZD0], self.cmd[K.C_VZ1] = start.z_acc, start.z_jerk, start.z_acc
        self.counters[:] = 0.0

    def begin(self, action: np.ndarray, t: float) -> None:
        K.start_command(t, self.cmd, action, len(action))

    def before_substep(self, k: int, t: float) -> None:
        if self.law == "sampled" and k % self._every == 0:
            ph = self.ctx.physics
            K.law_stage(t, ph.qpos, ph.qvel, self.cmd, self.ctx.prm, ph.ctrl, self.diag, self.counters)

    def flat_outputs(self, diag: np.ndarray) -> None:
        ph = self.ctx.physics
        K.law(ph.data.time, ph.qpos, ph.qvel, self.cmd, self.ctx.prm, self._scratch, diag)

    @property
    def virtual_input(self) -> np.ndarray:
        return self.cmd[K.VIRTUAL_INPUT]


class ErrorLawInLoop(ActionLayer):
    """The paper's linear error laws (30), (32), (33) evaluated at every RK4 stage.

    This is the analytic controller's best case: the reference is read at each stage's time and
    v_z', v_z'' come from the z error law itself, so on the nominal model the closed-loop errors
    obey the designed linear ODEs to integrator precision. The action is a residual dv added to
    (v_x, v_y, v_z) and held over the agent step; a zero action is the pure controller.
    ``baselines.LinearErrorController.in_loop_layer()`` builds it from pole choices.

    Args:
        gains: (a_0, a_1, b_0, b_1, b_2, b_3) of (30) and (32)/(33).
        residual_max: Half-widths of the residual Box [m/s^4, m/s^4, m/s^2].
    """

    name = "error_law_in_loop"

    def __init__(self, gains: Sequence[float], residual_max: Sequence[float] = DEFAULT_V_MAX) -> None:
        super().__init__()
        self.gains = np.asarray(gains, dtype=float)
        if self.gains.shape != (6,) or not np.isfinite(self.gains).all():
            raise ValueError(f"gains must be six finite numbers (a0, a1, b0, b1, b2, b3), got {gains!r}")
        self.residual_max = np.asarray(residual_max, dtype=float)
        self.dv = np.zeros(3)
        self.diag = np.zeros(K.N_DIAG)
        self._v = np.zeros(3)
        self._scratch = np.zeros(4)
        self._scratch_counters = np.zeros(K.N_COUNT)

    def _make_space(self, ctx: LayerContext) -> spaces.Box:
        high = self.residual_max.astype(np.float32)
        return spaces.Box(-high, high, dtype=np.float32)

    def bind(self, ctx: LayerContext) -> None:
        super().bind(ctx)
        ph, ref = ctx.physics, ctx.reference
        stage, qpos, qvel, gains, dv, prm = K.error_law_stage, ph.qpos, ph.qvel, self.gains, self.dv, ctx.prm
        ctrl, diag, counters, derivatives, yaw = ph.ctrl, self.diag, self.counters, ref.derivatives, ref.yaw

        def control(model: object, data: object) -> None:
            t = data.time
            stage(qpos, qvel, derivatives(t), gains, yaw(t), dv, prm, ctrl, diag, counters)

        self.callback = control

    def reset(self, start: FlatStart | None = None) -> None:
        self.dv[:] = 0.0
        self.counters[:] = 0.0

    def begin(self, action: np.ndarray, t: float) -> None:
        self.dv[:] = action

    def flat_outputs(self, diag: np.ndarray) -> None:
        ph, ref = self.ctx.physics, self.ctx.reference
        t = ph.data.time
        self._v[:] = K.error_law_stage(
            ph.qpos, ph.qvel, ref.derivatives(t), self.gains, ref.yaw(t), self.dv, self.ctx.prm,
            self._scratch, diag, self._scratch_counters,
        )  # fmt: skip

    @property
    def virtual_input(self) -> np.ndarray:
        return self._v.copy()


class _HeldThrusts(ActionLayer):
    """Layers whose rotor thrusts are held constant over the agent step."""

    def _write(self, thrusts: np.ndarray) -> None:
        p = self.ctx.params
        clipped = np.clip(thrusts, p.rotor_thrust_min, p.rotor_thrust_max)
        n_sat = int(np.count_nonzero(clipped != thrusts))
        self.ctx.physics.ctrl[:] = clipped
        self.counters[K.K_EVAL] += 1.0
        self.counters[K.K_SAT] += 1.0 if n_sat else 0.0

    def reset(self, start: FlatStart | None = None) -> None:
        self.ctx.physics.ctrl[:] = (self.ctx.params.hover_thrust if start is None else start.thrust) / 4.0
        self.counters[:] = 0.0

    def flat_outputs(self, diag: np.ndarray) -> None:
        ph = self.ctx.physics
        K.flat_outputs(ph.qpos, ph.qvel, float(np.sum(ph.ctrl)), 0.0, self.ctx.prm, diag)
        diag[K.D_VALID] = 1.0


def wrench_box(p: QuadParams) -> tuple[np.ndarray, np.ndarray]:
    """The wrench layer's action bounds (low, high) for (S, M_x, M_y, M_z)."""
    fmax = p.rotor_thrust_max
    high = np.array([4 * fmax, p.arm_length * fmax, p.arm_length * fmax, 2 * p.yaw_moment_ratio * fmax])
    return np.array([4 * p.rotor_thrust_min, -high[1], -high[2], -high[3]]), high


def wrench_mixer(p: QuadParams) -> np.ndarray:
    """Rotor thrusts (4,) = this (4, 4) matrix @ (S, M) in body FLU (the rotors' mixer in FRD)."""
    return p.mixer_inverse @ np.diag([1.0, 1.0, -1.0, -1.0])


def applied_thrust(p: QuadParams, wrench: np.ndarray) -> np.ndarray:
    """The total thrust S (n,) the wrench layer applies for actions ``wrench`` (n, 4): the Box clip,
    the mixer, the rotors' limits (what a controller on this layer gets, not what it asked)."""
    low, high = wrench_box(p)
    rotors = np.clip(wrench, low, high) @ wrench_mixer(p).T
    return np.clip(rotors, p.rotor_thrust_min, p.rotor_thrust_max).sum(axis=1)


class Wrench(_HeldThrusts):
    """Action (S [N], M_x, M_y, M_z [N m]): total thrust and body torques in body FLU."""

    name = "wrench"

    def _make_space(self, ctx: LayerContext) -> spaces.Box:
        low, high = wrench_box(ctx.params)
        self._mix = wrench_mixer(ctx.params)  # FLU torques -> FRD
        return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def begin(self, action: np.ndarray, t: float) -> None:
        self._write(self._mix @ action)

    def neutral_action(self) -> np.ndarray:
        return np.array([self.ctx.params.hover_thrust, 0.0, 0.0, 0.0])


class Rotors(_HeldThrusts):
    """Action (F_1, F_2, F_3, F_4) [N]: front, left, rear, right rotor thrusts."""

    name = "rotors"

    def _make_space(self, ctx: LayerContext) -> spaces.Box:
        p = ctx.params
        return spaces.Box(
            np.full(4, p.rotor_thrust_min, np.float32), np.full(4, p.rotor_thrust_max, np.float32), dtype=np.float32
        )

    def begin(self, action: np.ndarray, t: float) -> None:
        self._write(action)

    def neutral_action(self) -> np.ndarray:
        return np.full(4, self.ctx.params.hover_thrust / 4.0)


LAYERS: dict[str, type[ActionLayer]] = {"linearized": Linearized, "wrench": Wrench, "rotors": Rotors}
# ErrorLawInLoop needs gains: it is built by baselines.LinearErrorController.in_loop_layer().


def make_layer(layer: str | ActionLayer, options: dict | None = None) -> ActionLayer:
    """A layer by name (with constructor ``options``) or an :class:`ActionLayer` passed through."""
    if isinstance(layer, ActionLayer):
        if options:
            raise ValueError("layer_options apply only when action_layer is given by name")
        return layer
    try:
        cls = LAYERS[layer]
    except KeyError:
        raise ValueError(f"unknown action_layer {layer!r}; choose one of {sorted(LAYERS)}") from None
    return cls(**(options or {}))
