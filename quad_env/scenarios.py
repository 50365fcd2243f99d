"""Scenarios: what the plant does that the analytic model (25)-(26) does not know.

A scenario never touches the controller's model (``QuadParams`` given to the env stays nominal);
it changes the *plant* at reset and adds effects during the episode. Scenarios compose:
``Compose(Payload(), Wind("dryden", 8.5))``; named ones come from :data:`SCENARIOS` via
``gym.make(..., scenario="wind_dryden_8.5")``. Every random draw uses the env's seeded generator.

Magnitudes and their sources:

* Payload +30 % mass at the centre of mass (inertia unchanged) -- the payload case RotorPy and
  Neural-Fly evaluate [O'Connell et al., "Neural-Fly enables rapid learning for agile flight in
  strong winds", Science Robotics 7(66), 2022].
* Inertia +20 %, thrust coefficient -10 % -- typical identification/battery-sag errors; our choice.
* Motor lag: first order, rise 30 ms, fall 60 ms (rotors spin down slower than up); "tens of ms"
  as for small brushless rotors; RotorPy's Hummingbird uses 5 ms, a Crazyflie ~ 30-50 ms.
* Wind at Neural-Fly's wind-tunnel speeds 0, 4.2, 8.5, 12.1 m/s, blowing horizontally with a
  seeded heading. The force is the vehicle's own aerodynamics on the *air-relative* velocity:
  the modelled linear drag D acts on (v - w), i.e. the plant gets an extra +D w the model does
  not know (Hummingbird-scaled: 8.5 m/s -> 1.9 N = 0.39 m g). Kinds: constant; sinusoidal (speed
  w0 + A sin(2 pi t / P + phase), by default A = w0 / 2 and P = 5 s; Neural-Fly's tunnel setting
  8.5 + 2.4 sin t is ``Wind("sinusoidal", 8.5, amplitude=2.4, period=2 pi)``, the scenario
  ``wind_sinusoidal_8.5_2.4``); Dryden turbulence -- the mean wind plus first-order
  Gauss-Markov gusts with the MIL-F-8785C low-altitude intensities and length scales at
  h = 1.5 m (sigma_u = sigma_v = 0.2 W, sigma_w = 0.1 W, L_u = L_v = 11.9 m, L_w = 1.5 m,
  time constants L / W), the first-order (longitudinal) Dryden form used for all axes.
* Quadratic parasitic drag -c ||v - w|| (v - w) (per world axis c) with RotorPy's Hummingbird c_D = (0.5e-2, 0.5e-2,
  1e-2) N/(m/s)^2, beyond the modelled linear D; on another vehicle per unit mass (c m / 0.5 kg).
* Observation noise: Gaussian, motion-capture quality (position 5 mm, velocity 2 cm/s,
  acceleration 0.05 m/s^2, jerk 0.2 m/s^3, yaw 0.01 rad, yaw rate 0.02 rad/s).
* One-step action delay: the action acts one agent step late (the first: the neutral action).
* "hard": payload + motor lag + Dryden wind at 8.5 m/s + quadratic drag + noise + delay.

The magnitudes are stated for the Hummingbird; on another vehicle (``vehicle=``, docs/vehicles.md)
payload and model errors are the same fractions, a wind's speed is scaled by :func:`wind_scale`
(0.41 on the Crazyflie), the quadratic drag is per unit mass, and noise, delay and rotor time
constants are absolute (``motor_lag_<rise>_<fall>`` states others, e.g. the Crazyflie's 0.14 s).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from quad_env.params import QuadParams
from quad_env.plant import QUADRATIC_DRAG, Effects
from quad_env.tasks import FULL_OBS_DIM, OBS
from quad_env.vehicles import max_wind, wind_scale

#: Standard deviation of the observation noise per observation block (blocks not named: exact).
NOISE_BY_BLOCK = {"e_p": 0.005, "e_v": 0.02, "e_a": 0.05, "e_j": 0.2, "e_yaw": 0.01, "yaw_rate": 0.02,
                  "quat": 0.005, "rates": 0.02}  # fmt: skip


def _noise_std() -> np.ndarray:
    std = np.zeros(FULL_OBS_DIM)
    for block, sigma in NOISE_BY_BLOCK.items():
        std[getattr(OBS, block)] = sigma
    return std


#: The noise std per column of the "full" observation ("flat" is its first ``OBS_DIM`` entries).
NOISE_STD = _noise_std()


class Scenario:
    """Base scenario: changes nothing (the nominal plant)."""

    name = "nominal"
    #: True when the plant needs rotor activation states (built into the model once).
    needs_motor_lag = False
    #: True when the plant's parameters are drawn anew per episode (envs cannot share a model).
    random_plant = False

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        """Add this scenario's effects for the next episode to ``fx``."""

    def check(self, params: QuadParams, max_tilt: float) -> None:
        """Raise ValueError, naming the range, where no controller can fly this scenario on the
        vehicle ``params`` whose episode ends past ``max_tilt`` [rad] (the env calls it once, at
        construction): a typo such as ``wind_dryden_85`` is refused, not flown."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    def __str__(self) -> str:
        return self.name


class Nominal(Scenario):
    """The nominal model: the plant is exactly what the law assumes."""


#: Model quantities :class:`ScaleModel` can scale, and the ``Effects`` field each one sets.
SCALABLE = {"mass": "mass_scale", "inertia": "inertia_scale", "thrust": "thrust_scale"}


@dataclass(repr=True)
class ScaleModel(Scenario):
    """The plant's ``quantity`` ("mass" at the centre of mass, "inertia", or "thrust": rotor thrust
    and reaction torque per command) is ``factor`` times what the model assumes."""

    quantity: str = "mass"
    factor: float = 1.3
    name: str | None = None  # None: "<quantity>_<factor>", e.g. "mass_1.3"

    def __post_init__(self) -> None:
        if self.quantity not in SCALABLE:
            raise ValueError(f"quantity must be one of {sorted(SCALABLE)}, got {self.quantity!r}")
        _positive(f"{self.quantity} factor", self.factor)
        if self.name is None:
            self.name = f"{self.quantity}_{self.factor}"

    def check(self, params: QuadParams, max_tilt: float) -> None:
        lift = params.total_thrust_max / params.hover_thrust  # thrust-to-weight ratio of the model
        if self.quantity == "mass" and not self.factor < lift:
            raise ValueError(f"{self.name}: a mass factor of {self.factor} needs more than the rotors' total thrust; "
                             f"this vehicle lifts at most {lift:.2f} times its mass (a payload_<x> adds x < "
                             f"{lift - 1:.2f} of it)")  # fmt: skip
        if self.quantity == "thrust" and not self.factor > 1.0 / lift:
            raise ValueError(f"{self.name}: a thrust factor of {self.factor} cannot lift this vehicle; it must be > "
                             f"{1.0 / lift:.3f}")  # fmt: skip

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        field_name = SCALABLE[self.quantity]
        setattr(fx, field_name, getattr(fx, field_name) * self.factor)


def Payload(fraction: float = 0.3) -> ScaleModel:  # noqa: N802 - a named scenario
    """A payload at the centre of mass (inertia unchanged) of ``fraction`` of the vehicle's mass:
    +30 % by default. Named ``payload_<fraction>`` (``payload`` at 0.3), as the envelope's payload
    axis counts it: one meaning and one unit (a fraction of the nominal mass) everywhere."""
    if not (math.isfinite(fraction) and fraction >= 0.0):
        raise ValueError(f"payload fraction must be finite and >= 0, got {fraction!r}")
    return ScaleModel("mass", 1.0 + fraction, name="payload" if fraction == 0.3 else f"payload_{fraction}")


def InertiaError(inertia_scale: float = 1.2) -> ScaleModel:  # noqa: N802
    """Inertia differs from the model by a factor (+20 % by default)."""
    return ScaleModel("inertia", inertia_scale, name="inertia" if inertia_scale == 1.2 else f"inertia_{inertia_scale}")


def ThrustCoefficientError(thrust_scale: float = 0.9) -> ScaleModel:  # noqa: N802
    """Rotor thrust and reaction torque per command differ from the model (-10 % by default)."""
    name = "thrust_coeff" if thrust_scale == 0.9 else f"thrust_coeff_{thrust_scale}"
    return ScaleModel("thrust", thrust_scale, name=name)


@dataclass(repr=True)
class MotorLag(Scenario):
    """First-order rotor lag with separate rise and fall time constants [s]."""

    rise: float = 0.03
    fall: float = 0.06
    name: str = "motor_lag"
    needs_motor_lag = True

    def __post_init__(self) -> None:
        _positive("rise", self.rise)
        _positive("fall", self.fall)

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        fx.motor_lag = (self.rise, self.fall)


@dataclass(repr=True)
class Wind(Scenario):
    """Horizontal wind of ``kind`` "constant", "sinusoidal" or "dryden" at mean ``speed`` [m/s];
    a sinusoidal one varies as speed + amplitude sin(2 pi t / period + phase) (``amplitude`` [m/s],
    default half the speed; ``period`` [s]; the phase and the heading are drawn per episode)."""

    kind: str = "constant"
    speed: float = 8.5
    name: str | None = None  # None: "wind_<kind>_<speed>" (and "_<amplitude>" if given), as in SCENARIOS
    amplitude: float | None = None
    period: float = 5.0

    def __post_init__(self) -> None:
        if self.kind not in ("constant", "sinusoidal", "dryden"):
            raise ValueError(f"wind kind must be constant, sinusoidal or dryden, got {self.kind!r}")
        if not (math.isfinite(self.speed) and self.speed >= 0.0):
            raise ValueError(f"wind speed must be finite and >= 0, got {self.speed!r}")
        if self.amplitude is not None and not (math.isfinite(self.amplitude) and self.amplitude >= 0.0):
            raise ValueError(f"wind amplitude must be None or finite and >= 0, got {self.amplitude!r}")
        _positive("wind period", self.period)
        if self.kind != "sinusoidal" and (self.amplitude is not None or self.period != 5.0):
            raise ValueError("amplitude and period are a sinusoidal wind's")
        if self.name is None:
            self.name = f"wind_{self.kind}_{float(self.speed)}" + (
                "" if self.amplitude is None else f"_{self.amplitude}"
            )

    def check(self, params: QuadParams, max_tilt: float) -> None:
        top = max_wind(params, max_tilt)
        gusts = 0.0 if self.kind != "sinusoidal" else 0.5 * self.speed if self.amplitude is None else self.amplitude
        k = wind_scale(params)
        peak = (self.speed + gusts) * k
        if peak > top:
            scaled = "" if k == 1.0 else f" (the scenario's times {k:.3g} on this vehicle)"
            raise ValueError(f"{self.name}: a wind of {peak:g} m/s{scaled} needs more than the "
                             f"{math.degrees(max_tilt):.0f} deg of tilt at which the episode ends (its drag alone); "
                             f"this vehicle flies winds up to {top:.1f} m/s")  # fmt: skip

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        heading = float(rng.uniform(0.0, 2.0 * math.pi))
        fx.add_wind(self.kind, self.speed, heading, rng, self.amplitude, self.period)


@dataclass(repr=True)
class QuadraticDrag(Scenario):
    """Parasitic drag -c ||v - w|| (v - w), c per world axis, beyond the modelled linear D."""

    coefficients: tuple[float, float, float] = QUADRATIC_DRAG
    name: str = "quadratic_drag"

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        fx.quadratic_drag = fx.quadratic_drag + np.asarray(self.coefficients, dtype=float)


@dataclass(repr=True)
class ObservationNoise(Scenario):
    """Gaussian observation noise, ``scale`` times :data:`NOISE_STD`."""

    scale: float = 1.0
    name: str = "noise"

    def __post_init__(self) -> None:
        _positive("scale", self.scale)

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        fx.noise_std = self.scale * NOISE_STD


@dataclass(repr=True)
class ActionDelay(Scenario):
    """The action acts ``steps`` agent steps late."""

    steps: int = 1
    name: str = "delay"

    def __post_init__(self) -> None:
        if int(self.steps) != self.steps or self.steps < 1:
            raise ValueError(f"delay steps must be a positive integer, got {self.steps!r}")

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        fx.action_delay = max(fx.action_delay, int(self.steps))


class Compose(Scenario):
    """Several scenarios at once (their effects multiply or add)."""

    def __init__(self, *parts: Scenario, name: str | None = None) -> None:
        self.parts = tuple(parts)
        self.name = name or "+".join(p.name for p in parts)
        self.needs_motor_lag = any(p.needs_motor_lag for p in parts)
        self.random_plant = any(p.random_plant for p in parts)

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        for p in self.parts:
            p.apply(rng, fx)

    def check(self, params: QuadParams, max_tilt: float) -> None:
        for p in self.parts:
            p.check(params, max_tilt)

    def __repr__(self) -> str:
        return f"Compose({', '.join(map(repr, self.parts))}, name={self.name!r})"


#: How often :class:`DomainRandomization` draws a plant again before cutting its mass.
_REDRAWS = 100


@dataclass(repr=True)
class DomainRandomization(Scenario):
    """Training-time randomisation over the same knobs, drawn per episode (uniform ranges).

    ``effect_probability`` < 1 draws each of the four effect groups -- the plant's scales (mass,
    inertia, thrust), the rotor lag, the wind and the quadratic drag -- only with that probability
    per episode (else the group stays nominal), so the episodes include each effect alone, in
    every combination and none at all (``randomized_sparse``: 0.5, a sixteenth of its episodes
    nominal). With 1 (``randomized``) every group is drawn every episode.

    A plant draw heavier relative to its thrust than the vehicle flies its references with
    (:func:`quad_env.vehicles.max_mass_ratio`: 1.3 on the Crazyflie, 7.0 on the Hummingbird, where no
    draw comes near) is drawn again, at most 100 times, then its mass is cut to the ratio.
    """

    mass_scale: tuple[float, float] = (0.9, 1.4)
    inertia_scale: tuple[float, float] = (0.8, 1.3)
    thrust_scale: tuple[float, float] = (0.85, 1.05)
    lag_rise: tuple[float, float] = (0.005, 0.05)
    lag_fall_ratio: tuple[float, float] = (1.0, 2.5)
    wind_speed: tuple[float, float] = (0.0, 12.1)
    quadratic_drag_scale: tuple[float, float] = (0.0, 1.5)
    noise_probability: float = 0.5
    delay_probability: float = 0.3
    effect_probability: float = 1.0
    name: str = "randomized"
    needs_motor_lag = True
    random_plant = True

    def __post_init__(self) -> None:
        for key in ("noise_probability", "delay_probability", "effect_probability"):
            if not (0.0 <= getattr(self, key) <= 1.0):
                raise ValueError(f"{key} must be in [0, 1], got {getattr(self, key)!r}")

    def _draw(self, rng: np.random.Generator) -> bool:
        """Whether this episode has the next effect group (no draw at all with probability 1, so
        ``randomized`` keeps its sequence of random numbers)."""
        return self.effect_probability >= 1.0 or rng.random() < self.effect_probability

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        if self._draw(rng):
            for _ in range(_REDRAWS):  # a plant the vehicle cannot fly its references with is drawn again
                m, j, t = (rng.uniform(*r) for r in (self.mass_scale, self.inertia_scale, self.thrust_scale))
                if fx.mass_scale * m <= fx.max_mass_ratio * fx.thrust_scale * t:
                    break
            else:
                m = fx.max_mass_ratio * fx.thrust_scale * t / fx.mass_scale
            fx.mass_scale *= m
            fx.inertia_scale *= j
            fx.thrust_scale *= t
        if self._draw(rng):
            rise = rng.uniform(*self.lag_rise)
            fx.motor_lag = (rise, rise * rng.uniform(*self.lag_fall_ratio))
        if self._draw(rng):
            kind = ("constant", "sinusoidal", "dryden")[int(rng.integers(3))]
            fx.add_wind(kind, rng.uniform(*self.wind_speed), rng.uniform(0, 2 * math.pi), rng)
        if self._draw(rng):
            fx.quadratic_drag = fx.quadratic_drag + rng.uniform(*self.quadratic_drag_scale) * np.array(QUADRATIC_DRAG)
        if rng.random() < self.noise_probability:
            fx.noise_std = NOISE_STD.copy()
        if rng.random() < self.delay_probability:
            fx.action_delay = max(fx.action_delay, 1)


class Mixture(Scenario):
    """One of ``parts`` (scenarios or names) per episode, drawn with the probabilities ``weights``
    (normalised; default equal), called ``name``: a training mixture, e.g. half the episodes domain
    randomisation, half the ``hard`` combination."""

    def __init__(self, parts: Iterable[Scenario | str], weights: Iterable[float] | None = None,
                 name: str | None = None) -> None:  # fmt: skip
        self.parts = tuple(make_scenario(p) for p in parts)
        if not self.parts:
            raise ValueError("a mixture needs at least one scenario")
        w = np.ones(len(self.parts)) if weights is None else np.asarray(list(weights), dtype=float)
        if w.shape != (len(self.parts),) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError(f"weights must be {len(self.parts)} finite numbers >= 0 with a positive sum, "
                             f"got {weights!r}")  # fmt: skip
        self.weights = w / w.sum()
        self.name = name or "|".join(p.name for p in self.parts)
        self.needs_motor_lag = any(p.needs_motor_lag for p in self.parts)
        self.random_plant = len(self.parts) > 1 or any(p.random_plant for p in self.parts)

    def apply(self, rng: np.random.Generator, fx: Effects) -> None:
        self.parts[int(rng.choice(len(self.parts), p=self.weights))].apply(rng, fx)

    def check(self, params: QuadParams, max_tilt: float) -> None:
        for p in self.parts:
            p.check(params, max_tilt)

    def __repr__(self) -> str:
        return f"Mixture({list(self.parts)!r}, weights={self.weights.tolist()!r}, name={self.name!r})"


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")


def _hard() -> Scenario:
    return Compose(Payload(), MotorLag(), Wind("dryden", 8.5), QuadraticDrag(), ObservationNoise(), ActionDelay(),
                   name="hard")  # fmt: skip


#: Named scenarios for ``gym.make(..., scenario=NAME)`` and the benchmark.
SCENARIOS: dict[str, object] = {
    "nominal": Nominal,
    "payload": Payload,
    "inertia": InertiaError,
    "thrust_coeff": ThrustCoefficientError,
    "motor_lag": MotorLag,
    "quadratic_drag": QuadraticDrag,
    "noise": ObservationNoise,
    "delay": ActionDelay,
    "hard": _hard,
    "randomized": DomainRandomization,
    # each effect group drawn with probability 0.5: every effect alone, combined, or none
    "randomized_sparse": lambda: DomainRandomization(effect_probability=0.5, name="randomized_sparse"),
    # a training mixture: half domain randomisation, half "hard" (fresh gusts each episode; docs/agents.md)
    "randomized_hard": lambda: Mixture(("randomized", "hard"), name="randomized_hard"),
}
for _kind in ("constant", "sinusoidal", "dryden"):
    for _speed in (4.2, 8.5, 12.1):
        SCENARIOS[f"wind_{_kind}_{_speed}"] = lambda k=_kind, s=_speed: Wind(k, s, name=f"wind_{k}_{s}")
#: Neural-Fly's time-varying tunnel setting: 8.5 + 2.4 sin(t) m/s.
SCENARIOS["wind_sinusoidal_8.5_2.4"] = lambda: Wind("sinusoidal", 8.5, name="wind_sinusoidal_8.5_2.4", amplitude=2.4,
                                                    period=2.0 * math.pi)  # fmt: skip
#: Outside the training range of ``randomized`` (0-12.1 m/s): the generalisation check's wind.
SCENARIOS["wind_constant_15.0"] = lambda: Wind("constant", 15.0, name="wind_constant_15.0")


_NUMBER = r"(-?\d+(?:\.\d*)?)"  # signed, so a negative magnitude gets its range error
#: Parametrised names, the ones the scenarios give themselves (so a recorded name makes its scenario).
_PARAMETRISED = (
    (re.compile(rf"wind_(constant|dryden)_{_NUMBER}"), lambda m: Wind(m[1], float(m[2]), name=m[0])),
    (re.compile(rf"wind_sinusoidal_{_NUMBER}(?:_{_NUMBER})?"),
     lambda m: Wind("sinusoidal", float(m[1]), name=m[0], amplitude=None if m[2] is None else float(m[2]))),
    (re.compile(rf"payload_{_NUMBER}"), lambda m: Payload(float(m[1]))),
    (re.compile(rf"motor_lag_{_NUMBER}_{_NUMBER}"), lambda m: MotorLag(float(m[1]), float(m[2]), name=m[0])),
    (re.compile(rf"thrust_coeff_{_NUMBER}"), lambda m: ScaleModel("thrust", float(m[1]), name=m[0])),
    (re.compile(rf"(mass|inertia|thrust)_{_NUMBER}"), lambda m: ScaleModel(m[1], float(m[2]), name=m[0])),
)  # fmt: skip


def _parametrised(name: str):
    """A factory for a parametrised scenario name (``wind_dryden_6.0``, ``payload_1.5``), or None."""
    for pattern, build in _PARAMETRISED:
        m = pattern.fullmatch(name)
        if m is not None:
            return lambda m=m, build=build: build(m)
    return None


def make_scenario(scenario: str | Scenario | Iterable[str | Scenario] | None) -> Scenario:
    """A scenario by name, an instance, or a list of either (composed). None means nominal."""
    if scenario is None:
        return Nominal()
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str):
        if "+" in scenario:
            return make_scenario(scenario.split("+"))
        factory = SCENARIOS.get(scenario) or _parametrised(scenario)
        if factory is None:
            raise ValueError(f"unknown scenario {scenario!r}; choose one of {sorted(SCENARIOS)} or a parametrised "
                             "name (wind_<kind>_<speed>[_<amplitude>] [m/s], payload_<fraction of the mass>, and "
                             "the factors inertia_<x>, thrust_coeff_<x>, mass_<x>, thrust_<x>)")  # fmt: skip
        made = factory()
        made.name = scenario
        return made
    parts = [make_scenario(s) for s in scenario]
    return parts[0] if len(parts) == 1 else Compose(*parts)
