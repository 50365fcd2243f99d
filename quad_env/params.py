"""Physical parameters of the simulated quadrotor (AscTec Hummingbird, '+' configuration).

Every number is in SI units. Sources:

* [RotorPy] S. Folk et al., "RotorPy: A Python-based Multirotor Simulator with Aerodynamics for
  Education and Research", 2023, file ``rotorpy/vehicles/hummingbird_params.py`` (mass, inertia,
  arm length, thrust coefficient ``k_eta``, yaw-moment coefficient ``k_m``, rotor speed limit,
  rotor drag ``k_d`` and induced-inflow coefficient ``k_z``).
* [Buhl2011] M. Buhl, O. Fritsch, B. Lohmann, at - Automatisierungstechnik 59(6), 2011:
  model (25)-(26), mixer (4)-(5), '+' rotor layout of Bild 1.

The paper's linear drag ``D = diag(d_x, d_y, d_z)`` has no numbers in the paper. We take the
linearisation at hover of RotorPy's rotor drag (horizontal, ``-k_d * w_i * v`` per rotor) and
induced inflow (vertical, ``-k_z * w_i * v_z`` per rotor): ``d_xy = 4 k_d w_hover``,
``d_z = 4 k_z w_hover`` with ``w_hover = sqrt(m g / (4 k_eta))``. ``tests/test_params.py`` checks
that derivation against the defaults below.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

# RotorPy hummingbird coefficients used to derive the defaults (see module docstring).
_K_ETA = 5.57e-06  # N/(rad/s)^2, rotor thrust coefficient [RotorPy]
_K_M = 1.36e-07  # N m/(rad/s)^2, rotor yaw-moment coefficient [RotorPy]
_K_D = 1.19e-04  # N/(rad/s * m/s), rotor drag coefficient [RotorPy]
_K_Z = 2.32e-04  # N/(rad/s * m/s), induced inflow coefficient [RotorPy]
_W_MAX = 1500.0  # rad/s, maximum rotor speed [RotorPy]
_MASS = 0.500
_G = 9.81
_W_HOVER = math.sqrt(_MASS * _G / (4.0 * _K_ETA))


@dataclass(frozen=True)
class QuadParams:
    """Physical parameters of the quadrotor, SI units.

    Attributes:
        mass: Vehicle mass m [kg] [RotorPy].
        gravity: Gravitational acceleration g [m/s^2].
        inertia: Principal moments of inertia (J_x, J_y, J_z) about the body axes [kg m^2]
            [RotorPy]. Body axes are principal axes (diagonal J), as in the paper's (23).
        arm_length: Distance L from the centre of mass to each rotor [m] [RotorPy].
        yaw_moment_ratio: c = k_m / k_eta, rotor reaction torque per unit thrust [m] [RotorPy].
        drag: Linear translational damping (d_x, d_y, d_z) of model (25) [N s/m]; derived from
            RotorPy's rotor drag at hover (module docstring).
        rotor_thrust_min: Lowest rotor thrust [N] (rotors do not reverse).
        rotor_thrust_max: Highest rotor thrust k_eta * w_max^2 [N] [RotorPy].
    """

    mass: float = _MASS
    gravity: float = _G
    inertia: tuple[float, float, float] = (3.65e-3, 3.68e-3, 7.03e-3)
    arm_length: float = 0.17
    yaw_moment_ratio: float = _K_M / _K_ETA
    drag: tuple[float, float, float] = (
        4.0 * _K_D * _W_HOVER,
        4.0 * _K_D * _W_HOVER,
        4.0 * _K_Z * _W_HOVER,
    )
    rotor_thrust_min: float = 0.0
    rotor_thrust_max: float = _K_ETA * _W_MAX**2

    def __post_init__(self) -> None:
        for name in ("mass", "gravity", "arm_length", "yaw_moment_ratio"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"QuadParams.{name} must be finite and > 0, got {value!r}")
        for name, n in (("inertia", 3), ("drag", 3)):
            value = tuple(float(x) for x in getattr(self, name))
            if len(value) != n or not all(math.isfinite(x) for x in value):
                raise ValueError(f"QuadParams.{name} must be {n} finite numbers, got {value!r}")
            object.__setattr__(self, name, value)
        if min(self.inertia) <= 0.0:
            raise ValueError(f"QuadParams.inertia must be > 0, got {self.inertia!r}")
        jx, jy, jz = self.inertia
        if jx + jy < jz or jy + jz < jx or jz + jx < jy:
            raise ValueError(f"QuadParams.inertia violates the triangle inequality: {self.inertia!r}")
        if min(self.drag) < 0.0:
            raise ValueError(f"QuadParams.drag must be >= 0, got {self.drag!r}")
        if not (0.0 <= self.rotor_thrust_min < self.rotor_thrust_max < math.inf):
            raise ValueError(
                "need 0 <= rotor_thrust_min < rotor_thrust_max < inf, got "
                f"{self.rotor_thrust_min!r}, {self.rotor_thrust_max!r}"
            )
        if 4.0 * self.rotor_thrust_max <= self.hover_thrust:
            raise ValueError("four rotors at rotor_thrust_max cannot lift the vehicle")

    @property
    def hover_thrust(self) -> float:
        """Total thrust S = m g that holds the vehicle at hover [N]."""
        return self.mass * self.gravity

    @property
    def mixer(self) -> np.ndarray:
        """Matrix A with (S, M_x, M_y, M_z) = A @ (F_1, F_2, F_3, F_4), paper eqs. (2)-(5).

        Torques are in the paper's FRD body frame. Rotor 1 is at the front (+x), 2 on the
        left (-y in FRD), 3 at the rear, 4 on the right; rotors 1 and 3 turn so that their
        reaction torque is -c F about the FRD z axis (eq. 5).
        """
        ell, c = self.arm_length, self.yaw_moment_ratio
        return np.array(
            [
                [1.0, 1.0, 1.0, 1.0],
                [0.0, ell, 0.0, -ell],
                [ell, 0.0, -ell, 0.0],
                [-c, c, -c, c],
            ]
        )

    @property
    def mixer_inverse(self) -> np.ndarray:
        """Inverse of :attr:`mixer`: rotor thrusts from (S, M_x, M_y, M_z)."""
        return np.linalg.inv(self.mixer)

    def replace(self, **changes: object) -> QuadParams:
        """Return a copy with some fields changed (validated like the constructor)."""
        return dataclasses.replace(self, **changes)
