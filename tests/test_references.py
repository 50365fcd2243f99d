"""References: analytic derivatives against finite differences, seeding, start points."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import quad_env  # noqa: F401
from quad_env.params import VEHICLES
from quad_env.references import (
    CRAZYSWARM_FIGURE8,
    DEFAULT_HEIGHT,
    REFERENCES,
    Figure8,
    RandomSmooth,
    make_reference,
    vehicle_speed,
)


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_derivatives_match_finite_differences(name):
    ref = make_reference(name)
    ref.reset(np.random.default_rng(0))
    h = 1e-4
    for t in (0.0, 0.37, 2.1, 5.5):
        d = ref.derivatives(t)
        assert d.shape == (5, 3)
        for n in range(4):
            fd = (ref.derivatives(t + h)[n] - ref.derivatives(t - h)[n]) / (2 * h)
            np.testing.assert_allclose(d[n + 1], fd, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(d[n + 1]).max()))


def test_figure8_is_neural_fly():
    d = Figure8().derivatives(0.4)
    assert d[0, 0] == pytest.approx(1.25 * np.sin(0.4))
    assert d[0, 2] == pytest.approx(1.5 + 0.75 * np.sin(0.8))
    assert d[0, 1] == 0.0


def test_random_reference_is_seeded_and_starts_at_the_centre():
    a, b = RandomSmooth(), RandomSmooth()
    a.reset(np.random.default_rng(5))
    b.reset(np.random.default_rng(5))
    np.testing.assert_array_equal(a.derivatives(1.3), b.derivatives(1.3))
    np.testing.assert_allclose(a.derivatives(0.0)[0], [0.0, 0.0, 1.5], atol=1e-12)
    b.reset(np.random.default_rng(6))
    assert not np.allclose(a.derivatives(1.3), b.derivatives(1.3))


def test_unknown_reference_raises():
    with pytest.raises(ValueError, match="unknown reference"):
        make_reference("spiral")


def test_a_field_edited_after_use_takes_effect():
    """The coefficient table is cached between calls; assigning a field (or drawing new random
    terms) rebuilds it, so the derivatives are those of a fresh reference with the new values."""
    ref = Figure8()
    t = np.linspace(0.0, 5.0, 11)
    before = ref.derivatives_batch(t)
    ref.omega, ref.b = 1.3, 0.5
    np.testing.assert_array_equal(ref.derivatives_batch(t), Figure8(omega=1.3, b=0.5).derivatives_batch(t))
    assert not np.array_equal(ref.derivatives_batch(t), before)
    rand = RandomSmooth()  # drawn (and its table built) with seed 0
    rand.reset(np.random.default_rng(7))
    position = np.array(rand.offset(), dtype=float)
    for axis, amp, omega, phase in rand.terms():  # the newly drawn sinusoids, summed by hand
        position[axis] += amp * np.sin(omega * 1.7 + phase)
    np.testing.assert_allclose(rand.derivatives(1.7)[0], position, atol=1e-12)
    np.testing.assert_allclose(rand.derivatives(0.0)[0], (0.0, 0.0, rand.height), atol=1e-12)


def test_training_references_draw_the_figure8_at_a_speed_or_a_random_one_never_a_held_out_one():
    """The agents' training distribution: per draw either Neural-Fly's figure-8 (its amplitudes) at
    an omega inside the range, or a random smooth reference; seeded; bad settings raise."""
    from quad_env.references import TrainingReferences

    ref, rng = TrainingReferences(), np.random.default_rng(3)
    kinds = []
    for _ in range(200):
        ref.reset(rng)
        terms = ref.terms()
        if len(terms) == 2 and terms[0][:2] == (0, 1.25) and terms[1][:2] == (2, 0.75):
            assert 0.6 <= terms[0][2] <= 1.2 and terms[1][2] == 2 * terms[0][2]
            kinds.append("figure8")
        else:
            assert len(terms) == 9  # RandomSmooth's 3 terms per axis: no lemniscate (x, y) or circle
            kinds.append("random")
        np.testing.assert_allclose(ref.derivatives(0.0)[0, 2], DEFAULT_HEIGHT)
    assert 70 < kinds.count("figure8") < 130
    a, b = TrainingReferences(), TrainingReferences()
    a.reset(np.random.default_rng(9))
    b.reset(np.random.default_rng(9))
    assert a.terms() == b.terms()
    with pytest.raises(ValueError, match="omega_range"):
        TrainingReferences(omega_range=(1.0, 0.5))
    with pytest.raises(ValueError, match="figure8_probability"):
        TrainingReferences(figure8_probability=1.5)


@pytest.mark.parametrize("name", ["figure8", "lemniscate", "circle", "training"])
def test_a_reference_at_a_speed_is_the_same_path_in_scaled_time(name):
    """speed k: p_k(t) = p(k t), so the i-th derivative is k^i times the reference's at k t."""
    k, t = 0.45, np.linspace(0.0, 9.0, 19)
    slow, fast = make_reference(name, speed=k), make_reference(name)
    powers = k ** np.arange(5)[None, :, None]
    np.testing.assert_allclose(slow.derivatives_batch(t), powers * fast.derivatives_batch(k * t), atol=1e-12)
    with pytest.raises(ValueError, match="speed"):
        make_reference(name, speed=0.0)


def test_each_vehicle_flies_the_references_at_the_speed_its_thrust_allows():
    """The rule of vehicle_speed: the figure-8's peak climb with the suites' 30 % payload asks 90 % of
    the Crazyflie's thrust; the Hummingbird flies at 1 (bit for bit: its speed is exactly 1)."""
    cf = VEHICLES["crazyflie"]
    k = vehicle_speed(cf)
    peak = Figure8().b * (2 * k) ** 2
    assert 1.3 * cf.mass * (cf.gravity + peak) == pytest.approx(0.9 * 4 * cf.rotor_thrust_max, rel=1e-12)
    assert k == pytest.approx(0.45, abs=0.001) and vehicle_speed(VEHICLES["hummingbird"]) == 1.0
    env = gym.make("quad_env/Track-v2", vehicle="crazyflie").unwrapped
    assert env.task.reference.speed == k
    mine = Figure8()  # a Reference given as an object is flown as given, with a warning
    with pytest.warns(UserWarning, match=r"flies the named references at speed 0\.45"):
        env = gym.make("quad_env/Track-v2", vehicle="crazyflie", reference=mine)
    assert env.unwrapped.task.reference.speed == 1.0 and repr(mine).endswith("speed=1.0)")
    gym.make("quad_env/Track-v2", vehicle="crazyflie", reference=Figure8(speed=k))  # as slow: no warning
    weak = cf.replace(rotor_thrust_max=0.1)  # lifts 1.28 times its weight: not with 30 % more
    with pytest.warns(UserWarning, match="ignores the payload"):
        assert 0.0 < vehicle_speed(weak) < 1.0  # the rule without the payload: 0.70
    with pytest.raises(ValueError, match="cannot hover within 90% of its thrust"):
        gym.make("quad_env/Track-v2", vehicle=cf.replace(rotor_thrust_max=0.085))
    gym.make("quad_env/Hover-v1", vehicle=cf.replace(rotor_thrust_max=0.085)).reset(seed=0)  # no speed needed
    gym.make("quad_env/Track-v2", vehicle=cf.replace(rotor_thrust_max=0.085), reference=Figure8(speed=0.3))  # given
    with pytest.raises(ValueError, match="speed must be finite"):
        Figure8(speed=0.0).derivatives(0.0)


def test_a_reference_given_without_a_speed_flies_at_the_vehicles():
    """``speed=None`` (the envelope's speed axis): each env flies a copy at its vehicle's speed, the
    omegas relative to it; the caller's object keeps None and cannot be flown on its own."""
    import gymnasium as gym

    rel = Figure8(omega=1.5, speed=None)
    t = np.linspace(0.0, 3.0, 7)
    for vehicle in ("hummingbird", "crazyflie"):
        env = gym.make("quad_env/Track-v2", vehicle=vehicle, reference=rel)
        k = vehicle_speed(env.unwrapped.params)
        np.testing.assert_array_equal(env.unwrapped.task.reference.derivatives_batch(t),
                                      Figure8(omega=1.5, speed=k).derivatives_batch(t))  # fmt: skip
        env.close()
    assert rel.speed is None
    with pytest.raises(ValueError, match="speed=None"):
        rel.derivatives(0.0)
    assert make_reference(rel, 0.5).speed == 0.5


def test_the_crazyswarm_figure8_is_the_communitys_trajectory():
    """Crazyswarm's figure-8: at rest at the centre at both ends of its 7.28 s (to 1e-4: six digits), its ten pieces
    meeting to the published digits (1e-5 in acceleration), flown at its own speed on every vehicle
    (no vehicle_speed scaling) and repeated; one time and a batch agree bit for bit."""
    import gymnasium as gym

    ref = make_reference("crazyswarm_figure8")
    assert ref.period == pytest.approx(7.283185)
    for t in (0.0, ref.period - 1e-9):
        np.testing.assert_allclose(ref.derivatives(t)[:3], [[0.0, 0.0, DEFAULT_HEIGHT], [0, 0, 0], [0, 0, 0]],
                                   atol=1e-4)  # fmt: skip
    for joint in np.cumsum([row[0] for row in CRAZYSWARM_FIGURE8])[:-1]:
        a, b = ref.derivatives_batch(np.array([joint - 1e-12, joint + 1e-12]))
        assert np.abs(a[:3] - b[:3]).max() < 2e-5 and np.abs(a - b).max() < 5e-4
    t = np.linspace(0.0, 20.0, 301)
    np.testing.assert_array_equal(ref.derivatives_batch(t)[150], ref.derivatives(t[150]))
    np.testing.assert_array_equal(ref.derivatives(1.0), ref.derivatives(1.0 + ref.period))
    peak = np.linalg.norm(ref.derivatives_batch(np.linspace(0.0, ref.period, 5001))[:, 1], axis=1).max()
    assert 1.15 < peak < 1.25
    env = gym.make("quad_env/Track-v2", vehicle="crazyflie", reference="crazyswarm_figure8")
    np.testing.assert_array_equal(env.unwrapped.task.reference.derivatives(2.0), ref.derivatives(2.0))
