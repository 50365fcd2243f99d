"""The paper's hand-tuned linear error dynamics, eqs. (30), (32), (33) with the errata.

    v_z = z_r'' + a_1 (z_r' - z') + a_0 (z_r - z)
    v_x = x_r'''' + b_3 (x_r''' - x''') + b_2 (x_r'' - x'') + b_1 (x_r' - x') + b_0 (x_r - x)

(the printed (32)/(33) repeat the velocity error where b_2 multiplies the *acceleration* error).
With v = (x'''', y'''', z'') the errors obey e_z'' + a_1 e_z' + a_0 e_z = 0 and
e'''' + b_3 e''' + b_2 e'' + b_1 e' + b_0 e = 0.

Default poles, and why: four at -4 rad/s for x and y, two at -6 rad/s for z. Real, repeated
poles give no overshoot (no tilt excursions beyond what the reference needs); -4 rad/s settles a
position error in about 2 s, keeps b_0 = 256 (a 1 cm error asks 2.6 m/s^4 of snap, far inside the
rotor limits) and stays an order below the agent's Nyquist rate (157 rad/s at 50 Hz) and the
v_z filter (20 rad/s). z, which the paper notes can be two orders lower, is made faster (-6)
because thrust acts on it directly.

Two ways to run it:

* :meth:`LinearErrorController.predict` -- a policy at the agent rate on the env's observation,
  under exactly an RL agent's conditions (held v, v_z through the layer's filter);
* :meth:`LinearErrorController.in_loop_layer` -- an action layer evaluating the law at every RK4
  stage with the reference at the stage time (its best case).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from baselines.base import Controller
from quad_env.layers import ErrorLawInLoop


def poly_from_poles(poles: Sequence[float]) -> np.ndarray:
    """Coefficients (c_0, ..., c_{n-1}) of prod (s - p) = s^n + c_{n-1} s^{n-1} + ... + c_0."""
    coeffs = np.real(np.poly(np.asarray(poles, dtype=complex)))  # highest power first
    return coeffs[::-1][:-1].copy()


class LinearErrorController(Controller):
    """Linear error dynamics on the linearised plant, from poles or coefficients.

    Args:
        poles_xy: Four closed-loop poles [rad/s] of x and y (left half plane).
        poles_z: Two closed-loop poles [rad/s] of z.
        gains: Instead of poles: (a_0, a_1, b_0, b_1, b_2, b_3) directly.
    """

    action_layer = "linearized"
    name = "linear_error"

    def __init__(
        self,
        poles_xy: Sequence[float] = (-4.0, -4.0, -4.0, -4.0),
        poles_z: Sequence[float] = (-6.0, -6.0),
        gains: Sequence[float] | None = None,
    ) -> None:
        if gains is None:
            if len(poles_xy) != 4 or len(poles_z) != 2:
                raise ValueError("need four poles for x/y and two for z")
            if max(np.real(poles_xy)) >= 0 or max(np.real(poles_z)) >= 0:
                raise ValueError("poles must lie in the open left half plane")
            a = poly_from_poles(poles_z)
            b = poly_from_poles(poles_xy)
            gains = (*a, *b)
        self.gains = np.asarray(gains, dtype=float)
        if self.gains.shape != (6,) or not np.isfinite(self.gains).all():
            raise ValueError(f"gains must be six finite numbers, got {gains!r}")

    @property
    def a(self) -> np.ndarray:
        """(a_0, a_1) of (30)."""
        return self.gains[:2]

    @property
    def b(self) -> np.ndarray:
        """(b_0, b_1, b_2, b_3) of (32)/(33)."""
        return self.gains[2:]

    def act(self, obs: np.ndarray) -> np.ndarray:
        # obs holds errors actual - reference; the paper's e is reference - actual.
        a0, a1 = self.a
        b0, b1, b2, b3 = self.b
        ep, ev, ea, ej = obs[:, 0:3], obs[:, 3:6], obs[:, 6:9], obs[:, 9:12]
        ref_acc, ref_snap = obs[:, 14:17], obs[:, 17:20]
        v = np.empty((len(obs), 3))
        v[:, 0:2] = ref_snap[:, 0:2] - b3 * ej[:, 0:2] - b2 * ea[:, 0:2] - b1 * ev[:, 0:2] - b0 * ep[:, 0:2]
        v[:, 2] = ref_acc[:, 2] - a1 * ev[:, 2] - a0 * ep[:, 2]
        return v

    def in_loop_layer(self, residual_max: Sequence[float] = (100.0, 100.0, 5.0)) -> ErrorLawInLoop:
        """An action layer running this law at every RK4 stage (zero action = this controller)."""
        return ErrorLawInLoop(self.gains, residual_max)
