"""Reference trajectories with analytic derivatives up to the 4th (world frame, SI units).

A reference maps time t [s] to a (5, 3) array: rows are position, velocity, acceleration, jerk and
snap of (x, y, z). Yaw reference is 0 for all built-in references (the paper's yaw is a separate
loop). ``tests/test_references.py`` checks every derivative against finite differences.

Each reference defines its derivatives once, for a batch of times (:meth:`Reference.derivatives_batch`);
the single-time :meth:`Reference.derivatives` is that batch of one, so the single env and the
batched vector env read the same numbers.
"""

from __future__ import annotations

import abc
import copy
import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quad_env.kernel import jit
from quad_env.params import QuadParams

#: Height of the centre of every built-in reference [m].
DEFAULT_HEIGHT = 1.5


class Reference(abc.ABC):
    """Base: ``derivatives(t)`` returns the (5, 3) array of derivatives 0..4 at time t."""

    #: True when :meth:`reset` draws new parameters (envs cannot share one evaluation then).
    randomized: bool = False

    def derivatives(self, t: float) -> np.ndarray:
        """Rows: position, velocity, acceleration, jerk, snap; columns x, y, z (world)."""
        return self.derivatives_batch(np.array([t], dtype=np.float64))[0]

    @abc.abstractmethod
    def derivatives_batch(self, t: np.ndarray) -> np.ndarray:
        """(n, 5, 3) derivatives at the times ``t``."""

    def derivatives_into(self, t: np.ndarray, out: np.ndarray) -> None:
        """:meth:`derivatives_batch` at the times ``t`` (n,) written into ``out`` (n, 5, 3): the
        compiled step program's buffer, without an array made per call."""
        out[:] = self.derivatives_batch(t)

    def reset(self, rng: np.random.Generator) -> None:  # noqa: B027 - optional hook
        """Draw any random parameters (only seeded references use it)."""

    def yaw(self, t: float) -> float:
        """Yaw reference psi(t) [rad] (world frame, about +z)."""
        return 0.0


@jit
def _harmonics_into(t, table, offset, out):
    """out[i] = the (5, 3) derivatives 0..4 at t[i] of a sum of sinusoids plus a constant position.

    ``table`` rows (axis, amplitude, omega, phase, omega, -omega^2, -omega^3, omega^4): the powers
    are formed once in Python (:func:`_table`), the sums here term by term in table order, so one
    time and a batch of times give the same numbers bit for bit.
    """
    out[:] = 0.0
    for i in range(len(t)):
        for j in range(table.shape[0]):
            axis = int(table[j, 0])
            amp, omega, phase = table[j, 1], table[j, 2], table[j, 3]
            arg = omega * t[i] + phase
            s, c = math.sin(arg), math.cos(arg)
            out[i, 0, axis] += amp * s
            out[i, 1, axis] += amp * (table[j, 4] * c)
            out[i, 2, axis] += amp * (table[j, 5] * s)
            out[i, 3, axis] += amp * (table[j, 6] * c)
            out[i, 4, axis] += amp * (table[j, 7] * s)
        for k in range(3):
            out[i, 0, k] += offset[k]
    return out


def _table(terms: Iterable[tuple[int, float, float, float]], speed: float = 1.0) -> np.ndarray:
    """The coefficient table of :func:`_harmonics_into` for terms (axis, amplitude, omega, phase),
    every omega times ``speed``."""
    rows = [(axis, amp, w * speed, phase) for axis, amp, w, phase in terms]
    return np.array([(axis, amp, w, phase, w, -w * w, -(w**3), w**4) for axis, amp, w, phase in rows], dtype=float)


class _Harmonic(Reference):
    """A sum of sinusoids (axis, amplitude, omega, phase) plus a constant position: every built-in
    moving reference is one. Subclasses say which (:meth:`terms`, :meth:`offset`).

    Every one has the field ``speed``: it multiplies every omega, the same path flown slower (< 1)
    or faster; the env sets it to its vehicle's :func:`vehicle_speed` on a reference it builds by
    name (1 on the Hummingbird), and on a copy of a Reference object given with ``speed=None``
    (its omegas relative to the vehicle's own speed: the envelope's speed axis on every vehicle).
    """

    speed: float | None

    @abc.abstractmethod
    def terms(self) -> Sequence[tuple[int, float, float, float]]:
        """The sinusoids (axis, amplitude [m], omega [rad/s], phase [rad])."""

    def offset(self) -> Sequence[float]:
        return (0.0, 0.0, self.height)

    def derivatives(self, t: float) -> np.ndarray:
        return self._eval(np.array([t], dtype=np.float64))[0]

    def derivatives_batch(self, t: np.ndarray) -> np.ndarray:
        return self._eval(np.asarray(t, dtype=np.float64).reshape(-1))

    def derivatives_into(self, t: np.ndarray, out: np.ndarray) -> None:
        if self._tab is None:
            self._eval(t)  # builds the coefficient table
        _harmonics_into(t, self._tab, self._off, out)

    def __setattr__(self, name: str, value: Any) -> None:
        # Assigning any field (a, omega, ..., RandomSmooth's drawn terms) drops the cached
        # coefficient table, so env.step, which calls derivatives every agent step, neither builds
        # the table nor checks the parameters: a field edited between episodes still takes effect.
        object.__setattr__(self, name, value)
        if name not in ("_tab", "_off"):
            object.__setattr__(self, "_tab", None)

    def _eval(self, t: np.ndarray) -> np.ndarray:
        if self._tab is None:
            if self.speed is None:
                raise ValueError("speed=None (the vehicle's speed) is set by the env that flies the reference")
            if not (math.isfinite(self.speed) and self.speed > 0.0):
                raise ValueError(f"speed must be finite and > 0, got {self.speed!r}")
            self._tab, self._off = _table(self.terms(), self.speed), np.asarray(self.offset(), dtype=np.float64)
        return _harmonics_into(t, self._tab, self._off, np.empty((len(t), 5, 3)))


@dataclass
class SetPoint(Reference):
    """A constant position (used by Hover)."""

    position: tuple[float, float, float] = (0.0, 0.0, DEFAULT_HEIGHT)

    def derivatives_batch(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((len(t), 5, 3))
        out[:, 0] = self.position
        return out


@dataclass
class Figure8(_Harmonic):
    """Neural-Fly's figure-8 in the x-z plane: x = a sin(w t), z = h + b sin(2 w t)."""

    a: float = 1.25
    b: float = 0.75
    omega: float = 1.0
    height: float = DEFAULT_HEIGHT
    speed: float = 1.0

    def terms(self) -> tuple[tuple[int, float, float, float], ...]:
        return (0, self.a, self.omega, 0.0), (2, self.b, 2.0 * self.omega, 0.0)


@dataclass
class Lemniscate(_Harmonic):
    """Horizontal lemniscate of Gerono: x = a sin(w t), y = (a/2) sin(2 w t), z = h."""

    a: float = 1.25
    omega: float = 1.0
    height: float = DEFAULT_HEIGHT
    speed: float = 1.0

    def terms(self) -> tuple[tuple[int, float, float, float], ...]:
        return (0, self.a, self.omega, 0.0), (1, 0.5 * self.a, 2.0 * self.omega, 0.0)


@dataclass
class Circle(_Harmonic):
    """Horizontal circle of radius r, started at (r, 0, h): x = r cos(w t), y = r sin(w t)."""

    radius: float = 1.0
    omega: float = 1.0
    height: float = DEFAULT_HEIGHT
    speed: float = 1.0

    def terms(self) -> tuple[tuple[int, float, float, float], ...]:
        return (0, self.radius, self.omega, math.pi / 2), (1, self.radius, self.omega, 0.0)


@dataclass
class RandomSmooth(_Harmonic):
    """A smooth random trajectory: per axis a sum of ``n_terms`` seeded sinusoids.

    Frequencies are drawn in [0.2, ``max_omega``] rad/s and amplitudes scaled so that the peak
    horizontal excursion stays below ``extent`` [m] and the vertical below ``extent / 2``.
    The start point is shifted to (0, 0, height). Drawn anew at every :meth:`reset`.
    """

    extent: float = 1.0
    max_omega: float = 1.5
    n_terms: int = 3
    height: float = DEFAULT_HEIGHT
    speed: float = 1.0
    _terms: list[tuple[int, float, float, float]] = field(default_factory=list, repr=False)
    _offset: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)

    randomized = True

    def __post_init__(self) -> None:
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        terms = []
        for axis, scale in ((0, self.extent), (1, self.extent), (2, 0.5 * self.extent)):
            amps = rng.uniform(0.2, 1.0, self.n_terms)
            amps *= scale / amps.sum()
            for amp in amps:
                omega = rng.uniform(0.2, self.max_omega)
                phase = rng.uniform(0.0, 2.0 * math.pi)
                terms.append((axis, float(amp), float(omega), float(phase)))
        self._terms = terms  # assigned whole: that drops the cached table (_Harmonic.__setattr__)
        self._offset = np.zeros(3)
        self._offset = np.array([0.0, 0.0, self.height]) - self.derivatives(0.0)[0]

    def terms(self) -> list[tuple[int, float, float, float]]:
        return self._terms

    def offset(self) -> np.ndarray:
        return self._offset


@dataclass
class TrainingReferences(_Harmonic):
    """The references agents train on: each :meth:`reset` draws, with probability
    ``figure8_probability``, the figure-8 (:class:`Figure8`) at a speed omega drawn in
    ``omega_range`` [rad/s], else a :class:`RandomSmooth` reference. The lemniscate and the circle are
    never drawn (they stay held out), and a random reference is drawn from the episode's seed, so
    evaluation seeds give references no training seed gave.
    """

    figure8_probability: float = 0.5
    omega_range: tuple[float, float] = (0.6, 1.2)
    height: float = DEFAULT_HEIGHT
    speed: float = 1.0
    _terms: list[tuple[int, float, float, float]] = field(default_factory=list, repr=False)
    _offset: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)

    randomized = True

    def __post_init__(self) -> None:
        lo, hi = (float(x) for x in self.omega_range)
        if not (0.0 <= self.figure8_probability <= 1.0):
            raise ValueError(f"figure8_probability must lie in [0, 1], got {self.figure8_probability!r}")
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise ValueError(f"omega_range must be (low, high) with 0 < low <= high, got {self.omega_range!r}")
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        if rng.uniform() < self.figure8_probability:
            ref: _Harmonic = Figure8(omega=float(rng.uniform(*self.omega_range)), height=self.height)
        else:
            ref = RandomSmooth(height=self.height)
            ref.reset(rng)
        self._offset = np.asarray(ref.offset(), dtype=float)
        self._terms = list(ref.terms())  # assigned whole: that drops the cached table

    def terms(self) -> list[tuple[int, float, float, float]]:
        return self._terms

    def offset(self) -> np.ndarray:
        return self._offset


#: The Crazyswarm figure-8 (USC-ACTLab/crazyswarm, ``figure8.csv``, MIT licence; the examples'
#: ``figure8.py`` flies it): per piece its duration [s] and the x and y polynomials' coefficients of
#: t^0 .. t^7 in the piece's own time (z and yaw are zero). 7.28 s, at rest at the origin at both
#: ends.
CRAZYSWARM_FIGURE8 = (
    (1.050000, (-0.0, 0.0, -0.0, 0.480798, 0.022675, -0.128325, -0.063306, 0.043016),
     (0.0, -0.0, 0.0, -0.998070, 0.319252, 0.383615, -0.079148, -0.043921)),
    (0.710000, (0.396058, 0.834075, 0.177659, -0.474431, 0.044917, 0.006196, 0.023509, -0.012529),
     (-0.445604, -0.509485, 0.788518, 0.871157, -0.755213, -0.077059, 0.058616, 0.057071)),
    (0.620000, (0.922409, 0.455261, -0.632709, -0.258786, 0.087728, 0.107725, 0.045679, -0.057769),
     (-0.291165, 0.863185, 0.523727, -0.734922, 0.129373, 0.009896, 0.008797, -0.023621)),
    (0.700000, (0.923174, -0.462370, -0.664872, 0.291840, 0.203181, -0.052775, -0.092636, 0.030602),
     (0.289869, 0.791184, -0.547199, -0.456261, 0.013746, 0.138316, 0.098124, -0.077992)),
    (0.560000, (0.405364, -0.816991, 0.138708, 0.223831, -0.295030, -0.045158, 0.026762, 0.062636),
     (0.450742, -0.425968, -0.912384, 0.277703, 0.282769, 0.017778, -0.047575, -0.033170)),
    (0.560000, (0.001062, -0.658146, -0.007770, -0.269057, 0.089414, 0.098149, 0.032476, -0.047275),
     (0.001593, -1.002081, 0.008890, 0.685582, -0.095129, -0.061464, -0.028222, 0.037227)),
    (0.700000, (-0.402804, -0.808380, -0.125946, 0.190369, 0.226421, -0.022765, -0.069116, 0.012615),
     (-0.449354, -0.445467, 0.875153, 0.308753, -0.171169, -0.146177, -0.058826, 0.079921)),
    (0.620000, (-0.921641, -0.480850, 0.657024, 0.344668, -0.209824, -0.096006, -0.021079, 0.060385),
     (-0.292459, 0.829781, 0.589126, -0.618718, -0.155707, 0.074789, 0.087006, -0.034754)),
    (0.710000, (-0.923935, 0.472794, 0.654811, -0.332923, -0.125283, 0.028854, 0.060527, -0.026578),
     (0.288570, 0.787618, -0.616585, -0.482397, 0.287922, 0.070102, 0.000375, -0.034362)),
    (1.053185, (-0.398611, 0.798140, -0.199957, -0.346390, 0.101890, 0.024508, 0.025445, -0.005129),
     (0.447039, -0.346597, -0.651106, 0.385746, 0.109165, 0.156675, 0.044322, -0.144883)),
)  # fmt: skip


@dataclass
class CrazyswarmFigure8(Reference):
    """The Crazyflie community's figure-8 (Crazyswarm's examples, :data:`CRAZYSWARM_FIGURE8`): a
    horizontal figure-8 of 2.0 m by 1.0 m in ten 7th-order polynomial pieces (peak 1.2 m/s, 2.35
    m/s^2, snap 101 m/s^4), flown at its own speed on every vehicle and repeated after its 7.28 s.
    Published to six decimals, its pieces meet to 1e-5 in acceleration and 2e-4 in snap. Its ends
    are at rest with jerk free: it starts with a jerk of (2.9, -6.0) m/s^3 and ends with (4.4,
    -15.7), so at each repeat jerk and snap jump (by 9.7 m/s^3 and 110 m/s^4 in y) and the law's
    v with them.
    """

    height: float = DEFAULT_HEIGHT

    def __post_init__(self) -> None:
        durations = np.array([row[0] for row in CRAZYSWARM_FIGURE8])
        self._start = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
        self.period = float(durations.sum())
        coeffs = np.zeros((len(durations), 3, 8))  # (piece, axis, power)
        coeffs[:, 0] = [row[1] for row in CRAZYSWARM_FIGURE8]
        coeffs[:, 1] = [row[2] for row in CRAZYSWARM_FIGURE8]
        # per derivative d the coefficients of tau^k: k!/(k-d)! c_{k+d}
        self._deriv = np.zeros((len(durations), 5, 3, 8))
        for d in range(5):
            k = np.arange(8 - d)
            self._deriv[:, d, :, : 8 - d] = coeffs[:, :, d:] * (np.array([math.perm(j + d, d) for j in k]))

    def derivatives_batch(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        tt = np.where(t < 0.0, t, np.mod(t, self.period))  # before the start: the first piece extended
        piece = np.clip(np.searchsorted(self._start, tt, side="right") - 1, 0, len(self._start) - 1)
        tau = (tt - self._start[piece])[:, None, None]
        c = self._deriv[piece]  # (n, 5, 3, 8)
        out = c[..., 7].copy()
        for k in range(6, -1, -1):  # Horner, element by element: one time and a batch agree bit for bit
            out = out * tau + c[..., k]
        out[:, 0, 2] += self.height
        return out


REFERENCES: dict[str, type[Reference]] = {
    "figure8": Figure8,
    "lemniscate": Lemniscate,
    "circle": Circle,
    "random": RandomSmooth,
    "training": TrainingReferences,
    "setpoint": SetPoint,
    "crazyswarm_figure8": CrazyswarmFigure8,
}


#: The suites' payload (a fraction of the mass) and the share of the rotors' thrust it may take at
#: the figure-8's peak vertical acceleration: the rule of :func:`vehicle_speed`.
SPEED_PAYLOAD, SPEED_THRUST_SHARE = 0.3, 0.9


def vehicle_speed(params: QuadParams) -> float:
    """The speed at which ``params``' vehicle flies the built-in references: 1, or the largest
    factor k < 1 at which the figure-8 (peak vertical acceleration b (2 w k)^2) carried with the
    suites' payload, (1 + 0.3) m (g + b (2 w k)^2), asks at most 90 % of the rotors' thrust.

    The Hummingbird (thrust 10.2 times its weight) flies them at 1; the Crazyflie (1.53) at 0.45:
    the figure-8's 3 m/s^2 climb with 30 % payload would ask 111 % of its thrust. A vehicle that
    cannot hover with the payload within 90 % of its thrust gets the rule without the payload (a
    ``UserWarning`` says so: the suites' payload scenarios are beyond it); one that cannot hover
    within 90 % at all, a ``ValueError``.
    """
    fig = Figure8()
    peak = fig.b * (2.0 * fig.omega) ** 2
    lift = SPEED_THRUST_SHARE * params.total_thrust_max / params.mass
    if lift <= params.gravity:
        raise ValueError(f"the {params.name} cannot hover within {SPEED_THRUST_SHARE:.0%} of its thrust: no speed "
                         "of the built-in moving references suits it (give the env a Reference)")  # fmt: skip
    spare = lift / (1.0 + SPEED_PAYLOAD) - params.gravity
    if spare <= 0.0:
        warnings.warn(f"the {params.name} cannot hover with the suites' {SPEED_PAYLOAD:.0%} payload within "
                      f"{SPEED_THRUST_SHARE:.0%} of its thrust: its references' speed ignores the payload",
                      UserWarning, stacklevel=2)  # fmt: skip
        spare = lift - params.gravity
    return 1.0 if spare >= peak else math.sqrt(spare / peak)


def make_reference(reference: str | Reference, speed: float | Callable[[], float] = 1.0) -> Reference:
    """A reference by name (``REFERENCES``; a moving one flown at ``speed``, :class:`_Harmonic`,
    or at what the callable ``speed`` returns, asked only for a moving one) or a
    :class:`Reference` instance passed through as it is (a copy flown at ``speed`` where a moving
    one's own ``speed`` is None)."""
    if isinstance(reference, Reference) and not (isinstance(reference, _Harmonic) and reference.speed is None):
        return reference
    if isinstance(reference, Reference):
        ref = copy.copy(reference)  # speed=None: flown at the vehicle's speed, the caller's object untouched
    else:
        try:
            ref = REFERENCES[reference]()
        except KeyError:
            raise ValueError(f"unknown reference {reference!r}; choose one of {sorted(REFERENCES)}") from None
    if isinstance(ref, _Harmonic):
        k = speed() if callable(speed) else speed
        if not (math.isfinite(k) and k > 0.0):
            raise ValueError(f"speed must be finite and > 0, got {k!r}")
        ref.speed = float(k)
    return ref
