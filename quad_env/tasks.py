"""Tasks: start state, observation, reward terms and termination (no physics, no actions).

Both built-in tasks follow a :class:`~quad_env.references.Reference`; they differ in the reference
(a set point for Hover) and in how far the start is perturbed.

Observation (float32, world frame, SI units). ``e_*`` are errors *actual minus reference*:

=====  ===========================================  ========
index  quantity                                     unit
=====  ===========================================  ========
0-2    e_p = p - p_ref  (x, y, z)                   m
3-5    e_v = p' - p_ref'                            m/s
6-8    e_a = p'' - p_ref''                          m/s^2
9-11   e_j = p''' - p_ref'''                        m/s^3
12     yaw error wrap(psi - psi_ref)                rad
13     yaw rate psi'                                rad/s
14-16  reference acceleration p_ref''               m/s^2
17-19  reference jerk p_ref'''                      m/s^3
20-22  reference snap p_ref''''                     m/s^4
=====  ===========================================  ========

``observation="full"`` appends (for model-based controllers such as SE(3), or agents that want
the raw attitude):

=====  ===========================================  ========
23-26  attitude quaternion (w, x, y, z), MuJoCo     -
27-29  body rates (FLU)                             rad/s
30-32  reference velocity p_ref'                    m/s
=====  ===========================================  ========

p'' and p''' are the flat-output derivatives the nominal model gives for the measured state and
the commanded thrust S (and S'): the linearising coordinates of [Buhl2011] (x, x', x'', x''' for
x and y; z, z' for z, plus z'' and z''' which carry the state of the v_z blend).

Reward, per agent step, the sum of the named terms (each also in ``info`` as ``reward_<name>``):

* ``alive``    = +w_alive                         while not terminated
* ``position`` = -w_position * ||e_p||            [m]
* ``velocity`` = -w_velocity * ||e_v||            [m/s]
* ``effort``   = -w_effort * ||action / half-width of the Box||^2
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from gymnasium import spaces

from quad_env import _kernel as K
from quad_env.physics import Physics
from quad_env.references import Reference, SetPoint, make_reference

OBS_DIM = 23  # "flat"
#: Extra entries of ``observation="full"``: attitude, body rates and the reference velocity.
FULL_OBS_NAMES = ("q_w", "q_x", "q_y", "q_z", "w_x", "w_y", "w_z", "ref_vx", "ref_vy", "ref_vz")
OBSERVATIONS = {"flat": OBS_DIM, "full": OBS_DIM + len(FULL_OBS_NAMES)}
OBS_NAMES = (
    "e_x", "e_y", "e_z", "e_vx", "e_vy", "e_vz", "e_ax", "e_ay", "e_az", "e_jx", "e_jy", "e_jz",
    "e_yaw", "yaw_rate", "ref_ax", "ref_ay", "ref_az", "ref_jx", "ref_jy", "ref_jz", "ref_sx", "ref_sy",
    "ref_sz",
)  # fmt: skip


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see module docstring)."""

    alive: float = 0.5
    position: float = 2.0
    velocity: float = 0.2
    effort: float = 0.01


@dataclass(frozen=True)
class StartNoise:
    """Half-widths of the uniform start perturbations, multiplied by ``reset_noise_scale``."""

    position: float = 0.3  # m, per axis
    velocity: float = 0.3  # m/s, per axis
    tilt: float = 0.15  # rad, roll and pitch
    yaw: float = math.pi / 6  # rad
    rates: float = 0.3  # rad/s, per axis


@dataclass(frozen=True)
class Envelope:
    """Termination limits: physical failure and the law's validity envelope."""

    max_tilt: float = math.radians(70.0)  # rad; also bounds the law's envelope (gamma < -cos)
    min_thrust_fraction: float = 0.05  # S > fraction * m g for the law to be applied
    arena: tuple[float, float, float] = (4.0, 4.0, 5.0)  # |x|, |y| and z upper limits [m]
    floor: float = 0.05  # crash below this height [m]
    max_tracking_error: float = 3.0  # ||e_p|| beyond this ends the episode as "diverged" [m]

    def __post_init__(self) -> None:
        if not (0.0 < self.max_tilt < math.pi / 2):
            raise ValueError(f"max_tilt must be in (0, pi/2) rad, got {self.max_tilt!r}")
        if not (0.0 < self.min_thrust_fraction < 1.0):
            raise ValueError(f"min_thrust_fraction must be in (0, 1), got {self.min_thrust_fraction!r}")
        if len(self.arena) != 3 or min(self.arena) <= 0.0:
            raise ValueError(f"arena must be three positive numbers, got {self.arena!r}")
        if not self.max_tracking_error > 0.0:
            raise ValueError("max_tracking_error must be > 0")


@dataclass
class TrackingTask:
    """Follow ``reference``; start at rest at its start point, perturbed by ``StartNoise``."""

    reference: Reference
    reset_noise_scale: float = 0.0
    weights: RewardWeights = field(default_factory=RewardWeights)
    start_noise: StartNoise = field(default_factory=StartNoise)
    envelope: Envelope = field(default_factory=Envelope)
    name: str = "track"
    observation: str = "flat"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.reset_noise_scale) and self.reset_noise_scale >= 0.0):
            raise ValueError(f"reset_noise_scale must be finite and >= 0, got {self.reset_noise_scale!r}")
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {sorted(OBSERVATIONS)}, got {self.observation!r}")
        dim = OBSERVATIONS[self.observation]
        self.observation_space = spaces.Box(-np.inf, np.inf, (dim,), dtype=np.float32)
        self._obs = np.zeros(dim)
        self._limits = self.limits

    # -- reset ----------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, physics: Physics) -> None:
        """Draw the reference's random parameters and the perturbed start state."""
        self.reference.reset(rng)
        ref = self.reference.derivatives(0.0)
        k, n = self.reset_noise_scale, self.start_noise
        u = rng.uniform(-1.0, 1.0, 11) * k
        pos = ref[0] + n.position * u[0:3]
        vel = n.velocity * u[3:6]
        roll, pitch, yaw = n.tilt * u[6], n.tilt * u[7], self.reference.yaw(0.0) + n.yaw * u[8]
        rates = n.rates * rng.uniform(-1.0, 1.0, 3) * k if k > 0 else np.zeros(3)
        physics.set_state(pos, vel, _quat_from_rpy(roll, pitch, yaw), rates)

    # -- observation ----------------------------------------------------------------------------
    def observe(self, t: float, physics: Physics, diag: np.ndarray) -> np.ndarray:
        """Observation at time t from the state and the flat outputs in ``diag`` (``_kernel.D_*``)."""
        self.last_reference = self.reference.derivatives(t)
        observe_row(physics.qpos, physics.qvel, diag, self.last_reference, self.reference.yaw(t), self._obs)
        return self._obs.astype(np.float32)

    # -- reward and termination -----------------------------------------------------------------
    @property
    def limits(self) -> np.ndarray:
        """The envelope packed for :func:`assess_row`."""
        e = self.envelope
        return np.array([e.floor, e.max_tilt, *e.arena, e.max_tracking_error], dtype=np.float64)

    def assess(self, physics: Physics, obs: np.ndarray) -> tuple[float, float, float, str | None]:
        """(||e_p||, ||e_v||, tilt, failure reason or None) at the current state."""
        pe, ve, tilt, code = assess_row(physics.qpos, physics.qvel, obs.astype(np.float64), self._limits)
        return pe, ve, tilt, (FAILURES[code] or None)

    def reward_terms(self, position_error: float, velocity_error: float, effort: float) -> dict[str, float]:
        """Named reward terms for one agent step (sum = reward)."""
        w = self.weights
        return {
            "alive": w.alive,
            "position": -w.position * position_error,
            "velocity": -w.velocity * velocity_error,
            "effort": -w.effort * effort,
        }


# -- compiled row kernels (shared by QuadEnv and the batched QuadVectorEnv: identical numbers) ---
FAILURES = ("", "nonfinite_state", "crash", "tilt", "arena", "diverged")


@K._jit
def observe_row(qpos, qvel, diag, ref, yaw_ref, out):
    """Fill ``out`` (len 23 "flat" or 33 "full") from the state, flat outputs and reference."""
    for i in range(3):
        out[i] = qpos[i] - ref[0, i]
        out[3 + i] = qvel[i] - ref[1, i]
        out[14 + i] = ref[2, i]
        out[17 + i] = ref[3, i]
        out[20 + i] = ref[4, i]
    out[6] = diag[K.D_AX] - ref[2, 0]
    out[7] = diag[K.D_AY] - ref[2, 1]
    out[8] = diag[K.D_AZ] - ref[2, 2]
    out[9] = diag[K.D_JX] - ref[3, 0]
    out[10] = diag[K.D_JY] - ref[3, 1]
    out[11] = diag[K.D_JZ] - ref[3, 2]
    out[12] = (diag[K.D_YAW] - yaw_ref + math.pi) % (2.0 * math.pi) - math.pi
    out[13] = diag[K.D_YAWRATE]
    if len(out) > OBS_DIM:  # "full": attitude, body rates, reference velocity
        for i in range(4):
            out[23 + i] = qpos[3 + i]
        for i in range(3):
            out[27 + i] = qvel[3 + i]
            out[30 + i] = ref[1, i]
    for i in range(len(out)):  # singular attitude (q_p = 0): flat outputs undefined
        v = out[i]
        if not math.isfinite(v):
            out[i] = 0.0 if math.isnan(v) else (1e6 if v > 0 else -1e6)


@K._jit
def assess_row(qpos, qvel, obs, limits):
    """(||e_p||, ||e_v||, tilt, failure code into FAILURES) for one vehicle.

    ``limits`` = (floor, max_tilt, arena_x, arena_y, arena_z, max_tracking_error).
    """
    pe = math.sqrt(obs[0] * obs[0] + obs[1] * obs[1] + obs[2] * obs[2])
    ve = math.sqrt(obs[3] * obs[3] + obs[4] * obs[4] + obs[5] * obs[5])
    x, y = qpos[4], qpos[5]
    c = 1.0 - 2.0 * (x * x + y * y)
    tilt = math.acos(min(1.0, max(-1.0, c)))
    finite = True
    for i in range(7):
        finite = finite and math.isfinite(qpos[i])
    for i in range(6):
        finite = finite and math.isfinite(qvel[i])
    code = 0
    if not finite:
        code = 1
    elif qpos[2] < limits[0]:
        code = 2
    elif tilt > limits[1]:
        code = 3
    elif abs(qpos[0]) > limits[2] or abs(qpos[1]) > limits[3] or qpos[2] > limits[4]:
        code = 4
    elif pe > limits[5]:
        code = 5
    return pe, ve, tilt, code


TASK_DEFAULTS = {
    # name: (default reference, default reset_noise_scale)
    "hover": ("setpoint", 1.0),
    "track": ("figure8", 0.1),
}


def make_task(
    task: str,
    reference: str | Reference | None,
    reset_noise_scale: float | None,
    weights: RewardWeights | None,
    envelope: Envelope,
    observation: str = "flat",
) -> TrackingTask:
    """Build the named task (``TASK_DEFAULTS``), filling unset arguments with its defaults."""
    try:
        ref_default, noise_default = TASK_DEFAULTS[task]
    except KeyError:
        raise ValueError(f"unknown task {task!r}; choose one of {sorted(TASK_DEFAULTS)}") from None
    ref = make_reference(ref_default if reference is None else reference)
    if task == "hover" and not isinstance(ref, SetPoint):
        raise ValueError("task 'hover' holds a set point; pass a SetPoint reference or use task 'track'")
    return TrackingTask(
        reference=ref,
        reset_noise_scale=noise_default if reset_noise_scale is None else float(reset_noise_scale),
        weights=weights or RewardWeights(),
        envelope=envelope,
        name=task,
        observation=observation,
    )


def _quat_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll), world frame."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
