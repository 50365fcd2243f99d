"""The plant side of a scenario: what an episode's scenarios ask of the plant (:class:`Effects`),
the wind model, and :class:`Plant`, which applies the effects to the MuJoCo model at reset and
during the physics steps through the compiled kernels of :mod:`quad_env.plant_kernels` (the same kernels
the batched vector env calls).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quad_env import plant_kernels
from quad_env.params import HUMMINGBIRD
from quad_env.physics import Physics

#: Quadratic parasitic drag coefficients [N/(m/s)^2] (RotorPy's Hummingbird c_Dx, c_Dy, c_Dz). A
#: scenario's coefficients are the Hummingbird's: another vehicle gets them per unit mass
#: (times m / m_Hummingbird), the same deceleration at the same air speed.
QUADRATIC_DRAG = (0.5e-2, 0.5e-2, 1e-2)
_REFERENCE_MASS = HUMMINGBIRD.mass


@dataclass
class Effects:
    """Everything the scenarios ask of the plant in one episode (filled at reset)."""

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    thrust_scale: float = 1.0
    motor_lag: tuple[float, float] | None = None  # (rise, fall) time constants [s]
    quadratic_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    winds: list[WindModel] = field(default_factory=list)
    noise_std: np.ndarray | None = None
    action_delay: int = 0
    #: The vehicle's wind speed factor (:func:`quad_env.vehicles.wind_scale`; 1 on the Hummingbird).
    wind_scale: float = 1.0
    #: The heaviest mass scale / thrust scale a randomised draw may give on the vehicle
    #: (:func:`quad_env.vehicles.max_mass_ratio`).
    max_mass_ratio: float = math.inf

    def add_wind(self, kind: str, speed: float, heading: float, rng: np.random.Generator,
                 amplitude: float | None = None, period: float = 5.0) -> None:  # fmt: skip
        """Add a wind of a scenario's ``speed`` and ``amplitude`` [m/s] (stated for the Hummingbird),
        flown at :attr:`wind_scale` times them."""
        k = self.wind_scale
        self.winds.append(WindModel(kind, speed * k, heading, rng, None if amplitude is None else amplitude * k,
                                    period))  # fmt: skip

    @property
    def aero(self) -> bool:
        """True when an aerodynamic force has to be computed every physics step."""
        return bool(self.winds) or bool(np.any(self.quadratic_drag))

    def privileged(self) -> np.ndarray:
        """The episode's plant parameters as numbers (:data:`PRIVILEGED`), for a critic that may
        know what the controller cannot (an asymmetric actor-critic): mass, inertia and thrust
        scales, rotor lag rise and fall [s] (0 without lag), mean wind (x, y) [m/s], whether the
        wind is sinusoidal or Dryden, quadratic drag in units of the Hummingbird's, noise on/off,
        action delay [steps]."""
        rise, fall = self.motor_lag if self.motor_lag is not None else (0.0, 0.0)
        wind = sum((w.speed * w.direction for w in self.winds), np.zeros(3))
        kinds = {w.kind for w in self.winds}
        return np.array([self.mass_scale, self.inertia_scale, self.thrust_scale, rise, fall, wind[0], wind[1],
                         float("sinusoidal" in kinds), float("dryden" in kinds),
                         float(self.quadratic_drag[2] / QUADRATIC_DRAG[2]), float(self.noise_std is not None),
                         float(self.action_delay)])  # fmt: skip


#: Names of :meth:`Effects.privileged`'s entries.
PRIVILEGED = ("mass_scale", "inertia_scale", "thrust_scale", "lag_rise", "lag_fall", "wind_x", "wind_y",
              "wind_sinusoidal", "wind_dryden", "quadratic_drag", "noise", "action_delay")  # fmt: skip
#: :meth:`Effects.privileged` of the nominal plant (a privileged actor reads the difference: zero there).
PRIVILEGED_NOMINAL = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


#: Dryden gusts (MIL-F-8785C, low altitude, h = 1.5 m) per (u, v, w) axis of the mean-wind frame:
#: intensity per unit mean wind speed (sigma / W) and length scale L [m] (time constant L / W).
DRYDEN_INTENSITY = (0.2, 0.2, 0.1)
DRYDEN_LENGTH = (11.9, 11.9, 1.5)


class WindModel:
    """Wind velocity w(t) in the world frame for one episode.

    Its parameters live in a plant row (:mod:`quad_env.plant_kernels`) and its Dryden gust in a wind
    state, both NumPy arrays the compiled physics-step kernels read; :meth:`velocity` evaluates
    the same kernel from Python.
    """

    def __init__(self, kind: str, speed: float, heading: float, rng: np.random.Generator,
                 amplitude: float | None = None, period: float = 5.0) -> None:  # fmt: skip
        self.kind, self.speed = kind, speed
        #: A sinusoidal wind's amplitude [m/s] (default half the mean speed) and period [s].
        self.amplitude = 0.5 * speed if amplitude is None else float(amplitude)
        self.period = float(period)
        self.direction = np.array([math.cos(heading), math.sin(heading), 0.0])
        self.phase = float(rng.uniform(0.0, 2.0 * math.pi))
        self.rng = rng
        # Dryden (MIL-F-8785C, low altitude, h = 1.5 m): intensities and time constants L / W.
        w = max(speed, 1e-6)
        self.sigma = np.array(DRYDEN_INTENSITY) * speed
        self.tau = np.array(DRYDEN_LENGTH) / w
        #: Gust (u, v, w) in the mean-wind frame and the time of its last update.
        self.state = np.zeros(plant_kernels.N_WIND_STATE)
        if kind == "dryden":
            self.state[0:3] = self.sigma * rng.standard_normal(3)  # stationary start
        self.row = np.zeros(plant_kernels.N_ROW)
        self.pack(self.row)

    def pack(self, row: np.ndarray) -> None:
        """Write this wind's parameters into a plant row."""
        R = plant_kernels
        row[R.R_KIND] = R.WIND_KINDS[self.kind]
        row[R.R_SPEED] = self.speed
        row[R.R_DIRX : R.R_DIRZ + 1] = self.direction
        row[R.R_PHASE] = self.phase
        row[R.R_SIGU : R.R_SIGW + 1] = self.sigma
        row[R.R_TAUU : R.R_TAUW + 1] = self.tau
        row[R.R_AMP], row[R.R_OMEGA] = self.amplitude, 2.0 * math.pi / self.period

    def draw(self, t: float) -> np.ndarray:
        """The normals the wind at time t consumes (three for a Dryden update, else none)."""
        return self.rng.standard_normal(3) if plant_kernels.needs_draw(t, self.row, self.state) else plant_kernels.ZERO3

    def velocity(self, t: float) -> np.ndarray:
        """Wind at time t; Dryden gusts advance by exact discretisation from the last call."""
        out = np.empty(3)
        plant_kernels.wind_at(t, self.row, self.state, self.draw(t), out)
        return out


class Plant:
    """Applies an episode's :class:`Effects` to the MuJoCo model and during the physics steps.

    What the physics steps need is packed at reset into a plant row and a wind state
    (:mod:`quad_env.plant_kernels`); :meth:`before_substep` runs the compiled kernel on them, and the
    batched vector env runs the same kernel on the same arrays (:meth:`use_rows`). An episode has
    at most one wind (composing two winds raises at reset).
    """

    def __init__(self, physics: Physics, wind_scale: float = 1.0, max_mass_ratio: float = math.inf) -> None:
        self.physics = physics
        self.drag = np.asarray(physics.params.drag, dtype=float)
        self.wind_scale = float(wind_scale)  # the vehicle's (quad_env.vehicles.wind_scale)
        self.max_mass_ratio = float(max_mass_ratio)  # the vehicle's (quad_env.vehicles.max_mass_ratio)
        self.fx = Effects()
        self.per_substep = False
        self.row = np.zeros(plant_kernels.N_ROW)
        self.wind_state = np.zeros(plant_kernels.N_WIND_STATE)
        self._wind_scratch = np.zeros(3)
        self._wind: WindModel | None = None

    def use_rows(self, row: np.ndarray, wind_state: np.ndarray) -> None:
        """Keep the plant row and wind state in these arrays (a batch's rows) from now on."""
        row[:] = self.row
        wind_state[:] = self.wind_state
        self.row, self.wind_state = row, wind_state
        if self._wind is not None:
            self._wind.state = wind_state

    def reset(self, scenario: Any, rng: np.random.Generator) -> Effects:
        """The next episode's effects of ``scenario`` (a :class:`quad_env.scenarios.Scenario`),
        applied to the model and packed into the plant row and wind state."""
        ph = self.physics
        fx = Effects(wind_scale=self.wind_scale, max_mass_ratio=self.max_mass_ratio)
        scenario.apply(rng, fx)
        if fx.motor_lag is not None and not ph.has_motor_lag:
            raise ValueError("this scenario needs rotor lag states; build the env with that scenario")
        if len(fx.winds) > 1:
            raise ValueError(f"an episode has at most one wind; the scenario gave {len(fx.winds)}")
        ph.restore_nominal()
        ph.scale_plant(fx.mass_scale, fx.inertia_scale, fx.thrust_scale)
        if ph.has_motor_lag:
            ph.set_motor_lag(fx.motor_lag)
        self.fx = fx
        self.per_substep = fx.aero or fx.motor_lag is not None
        R, row = plant_kernels, self.row
        row[:] = 0.0
        row[R.R_AERO] = float(fx.aero)
        row[R.R_DX : R.R_DZ + 1] = self.drag
        row[R.R_CX : R.R_CZ + 1] = fx.quadratic_drag * (ph.params.mass / _REFERENCE_MASS)
        self._wind = fx.winds[0] if fx.winds else None
        self.wind_state[:] = 0.0
        if self._wind is not None:
            self._wind.pack(row)
            self.wind_state[:] = self._wind.state
            self._wind.state = self.wind_state  # one gust state, shared with the wind model
        if fx.motor_lag is not None:
            row[R.R_LAG], row[R.R_RISE], row[R.R_FALL] = 1.0, fx.motor_lag[0], fx.motor_lag[1]
        return fx

    def draw(self, t: float) -> np.ndarray:
        """The normals the physics step at time t consumes from the env's generator."""
        return self._wind.draw(t) if self._wind is not None else plant_kernels.ZERO3

    def before_substep(self, t: float) -> None:
        """Aerodynamic force for this physics step (held over it) and lag direction switching:
        -D (v - w) - c ||v - w|| (v - w), of which the -D v part is the slide joints' damping."""
        ph = self.physics
        plant_kernels.before_substep(t, self.row, self.wind_state, self.draw(t), ph.qvel, ph.force, self._wind_scratch,
                              ph.ctrl, ph.data.act, ph.dynprm)  # fmt: skip
