"""QuadParams: validation, the derived drag, the mixer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quad_env.params import QuadParams


def test_defaults_are_the_cited_hummingbird():
    p = QuadParams()
    assert p.mass == 0.5 and p.arm_length == 0.17 and p.inertia == (3.65e-3, 3.68e-3, 7.03e-3)
    assert p.rotor_thrust_max == pytest.approx(5.57e-6 * 1500**2)
    assert p.yaw_moment_ratio == pytest.approx(1.36e-7 / 5.57e-6)


def test_drag_is_rotorpy_rotor_drag_linearised_at_hover():
    p = QuadParams()
    w_hover = math.sqrt(p.mass * p.gravity / (4 * 5.57e-6))
    assert p.drag[0] == pytest.approx(4 * 1.19e-4 * w_hover)
    assert p.drag[2] == pytest.approx(4 * 2.32e-4 * w_hover)


def test_mixer_inverse_and_layout():
    p = QuadParams()
    F = np.array([1.0, 2.0, 3.0, 4.0])
    S, Mx, My, Mz = p.mixer @ F
    L, c = p.arm_length, p.yaw_moment_ratio
    assert (S, Mx, My, Mz) == pytest.approx((10.0, L * (2 - 4), L * (1 - 3), c * (-1 + 2 - 3 + 4)))  # (2)-(5)
    np.testing.assert_allclose(p.mixer_inverse @ p.mixer, np.eye(4), atol=1e-12)


@pytest.mark.parametrize(
    "changes",
    [
        {"mass": -1.0},
        {"mass": float("nan")},
        {"gravity": 0.0},
        {"inertia": (1e-3, 1e-3, -1e-3)},
        {"inertia": (1e-3, 1e-3, 5e-3)},  # violates the triangle inequality
        {"inertia": (1e-3, 1e-3)},
        {"drag": (-0.1, 0.0, 0.0)},
        {"arm_length": 0.0},
        {"rotor_thrust_max": 0.5},  # cannot lift 0.5 kg
        {"rotor_thrust_min": 20.0},
    ],
)
def test_invalid_parameters_raise(changes):
    with pytest.raises(ValueError):
        QuadParams(**changes)


def test_frozen_and_replace():
    p = QuadParams()
    with pytest.raises(AttributeError):
        p.mass = 1.0  # type: ignore[misc]
    q = p.replace(mass=0.65)
    assert q.mass == 0.65 and p.mass == 0.5
    with pytest.raises(ValueError):
        p.replace(mass=-2.0)
