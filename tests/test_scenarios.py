"""Scenarios: each effect reaches the plant as documented; composition; seeding; bad parameters."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import quad_env  # noqa: F401
from quad_env.params import VEHICLES, QuadParams
from quad_env.plant import QUADRATIC_DRAG, Effects, WindModel
from quad_env.scenarios import (
    NOISE_STD,
    SCENARIOS,
    ActionDelay,
    Compose,
    MotorLag,
    Payload,
    ScaleModel,
    Wind,
    make_scenario,
)
from quad_env.vehicles import lateral_authority, max_wind, wind_scale

P = QuadParams()


def hover(scenario, layer="linearized", **kw):
    env = gym.make("quad_env/Hover-v0", reset_noise_scale=0.0, scenario=scenario, action_layer=layer, **kw)
    env.reset(seed=0)
    return env


def test_payload_inertia_thrust_scaling_and_restore():
    u = hover("payload").unwrapped
    assert u.model.body_mass[u.physics.body_id] == pytest.approx(1.3 * P.mass)
    u = hover(["inertia", "thrust_coeff"]).unwrapped
    np.testing.assert_allclose(u.model.body_inertia[u.physics.body_id], 1.2 * np.array(P.inertia))
    assert u.model.actuator_gear[0, 2] == pytest.approx(0.9)
    u = hover("nominal").unwrapped
    assert u.model.body_mass[u.physics.body_id] == pytest.approx(P.mass)


def test_law_keeps_the_nominal_model_under_payload():
    env = hover("payload")
    _, _, _, _, info = env.step(np.zeros(3, np.float32))
    # the law assumes the nominal mass: S = m g + d_z z' (its drag model), not 1.3 m g
    assert info["velocity"][2] < 0  # the heavier vehicle sinks
    assert info["thrust"] == pytest.approx(P.hover_thrust + P.drag[2] * info["velocity"][2], rel=1e-9)


def test_motor_lag_is_first_order_with_rise_and_fall_constants():
    env = hover(MotorLag(rise=0.03, fall=0.06), layer="rotors")
    u = env.unwrapped
    hov = P.hover_thrust / 4
    env.step(np.full(4, hov + 1.0, np.float32))  # 20 ms at the higher command
    rise = (u.data.act - hov) / 1.0
    np.testing.assert_allclose(rise, 1 - np.exp(-0.02 / 0.03), rtol=2e-2)
    start = u.data.act.copy()
    env.step(np.full(4, hov, np.float32))
    fall = (start - u.data.act) / (start - hov)
    np.testing.assert_allclose(fall, 1 - np.exp(-0.02 / 0.06), rtol=2e-2)


@pytest.mark.parametrize("kind", ["constant", "sinusoidal", "dryden"])
def test_wind_force_is_drag_on_air_relative_velocity(kind):
    env = hover(Wind(kind, 8.5))
    env.step(np.zeros(3, np.float32))
    u = env.unwrapped
    w = sum(m.velocity(u.data.time - u.sim_dt) for m in u.fx.winds)  # the last physics step's wind
    force = u.physics.force[0:3]
    assert np.linalg.norm(force) > 0.5
    # with no quadratic drag the scenario force is exactly D w (the -D v part is joint damping)
    np.testing.assert_allclose(force, np.asarray(P.drag) * w, rtol=1e-9, atol=1e-12)


def test_constant_wind_magnitude_and_quadratic_drag():
    env = hover(["wind_constant_8.5", "quadratic_drag"])
    env.step(np.zeros(3, np.float32))
    u = env.unwrapped
    w = u.fx.winds[0].velocity(0.0)
    assert np.linalg.norm(w[:2]) == pytest.approx(8.5) and w[2] == 0.0
    u.plant.before_substep(u.data.time)  # recompute the force at the current state
    rel = u.physics.qvel[0:3] - w
    expected = np.asarray(P.drag) * w - np.asarray(QUADRATIC_DRAG) * np.linalg.norm(rel) * rel
    np.testing.assert_allclose(u.physics.force[0:3], expected, rtol=1e-12)


def test_sinusoidal_wind_has_its_amplitude_and_period():
    """speed + A sin(2 pi t / P + phase) along the heading: Neural-Fly's 8.5 + 2.4 sin t as a named
    scenario, and by default A = speed / 2, P = 5 s; the arguments belong to the sinusoidal kind."""
    t = np.linspace(0.0, 12.0, 61)
    for scenario, amp, period in (("wind_sinusoidal_8.5_2.4", 2.4, 2 * np.pi), ("wind_sinusoidal_8.5", 4.25, 5.0)):
        env = hover(scenario)
        wm = env.unwrapped.fx.winds[0]
        speed = np.array([wm.velocity(tt) @ wm.direction for tt in t])
        np.testing.assert_allclose(speed, 8.5 + amp * np.sin(2 * np.pi * t / period + wm.phase), atol=1e-12)
        assert np.allclose([np.cross(wm.velocity(tt), wm.direction) for tt in t], 0.0)
    for bad in (lambda: Wind("constant", 8.5, amplitude=1.0), lambda: Wind("sinusoidal", 8.5, period=0.0),
                lambda: Wind("sinusoidal", 8.5, amplitude=-1.0)):  # fmt: skip
        with pytest.raises(ValueError):
            bad()


def test_dryden_gusts_have_the_documented_statistics():
    rng = np.random.default_rng(0)
    wm = WindModel("dryden", 8.5, 0.0, rng)
    t = np.arange(0, 400.0, 0.05)
    g = np.array([wm.velocity(tt) - 8.5 * wm.direction for tt in t])
    np.testing.assert_allclose(g.std(axis=0), [0.2 * 8.5, 0.2 * 8.5, 0.1 * 8.5], rtol=0.25)
    # correlation time of the longitudinal gust ~ L_u / W = 1.4 s
    x = g[:, 0] - g[:, 0].mean()
    lag = round(1.4 / 0.05)
    rho = np.dot(x[:-lag], x[lag:]) / np.dot(x, x)
    assert 0.2 < rho < 0.55  # e^-1 = 0.37


def test_observation_noise_statistics_and_seeding():
    clean = gym.make("quad_env/Hover-v0", reset_noise_scale=0.0)
    noisy = gym.make("quad_env/Hover-v0", reset_noise_scale=0.0, scenario="noise")
    diffs = []
    for seed in range(200):
        diffs.append(noisy.reset(seed=seed)[0] - clean.reset(seed=seed)[0])
    np.testing.assert_allclose(np.std(diffs, axis=0)[:14], NOISE_STD[:14], rtol=0.2)
    a, _ = noisy.reset(seed=5)
    b, _ = noisy.reset(seed=5)
    np.testing.assert_array_equal(a, b)


def test_action_delay_acts_one_step_late():
    env = hover(ActionDelay())
    seq = [np.array([k, -k, 0.1 * k], np.float32) for k in range(1, 5)]
    applied = [env.step(a)[4]["virtual_input"] for a in seq]
    np.testing.assert_allclose(applied[0], 0.0)
    for k in range(1, 4):
        np.testing.assert_allclose(applied[k], seq[k - 1], rtol=1e-6)


def test_hard_is_the_documented_composition():
    hard = make_scenario("hard")
    assert isinstance(hard, Compose) and hard.needs_motor_lag
    names = [p.name for p in hard.parts]
    assert names == ["payload", "motor_lag", "wind_dryden_8.5", "quadratic_drag", "noise", "delay"]
    assert (hard.parts[0].quantity, hard.parts[0].factor) == ("mass", 1.3)
    u = hover("hard").unwrapped
    assert u.fx.mass_scale == pytest.approx(1.3) and u.fx.action_delay == 1 and u.fx.motor_lag == (0.03, 0.06)


def test_domain_randomization_draws_per_episode_and_is_seeded():
    env = gym.make("quad_env/Track-v0", scenario="randomized")
    u = env.unwrapped
    masses = []
    for seed in range(5):
        env.reset(seed=seed)
        masses.append(u.model.body_mass[u.physics.body_id])
    assert len(set(np.round(masses, 9))) == 5
    assert all(0.9 * P.mass <= m <= 1.4 * P.mass for m in masses)
    env.reset(seed=2)
    assert u.model.body_mass[u.physics.body_id] == masses[2]


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_named_scenario_runs(name):
    """The analytic law flies 0.2 s of every named scenario on four seeds: finite states, no
    ending, the position within 0.3 m of the reference (an unstable rotor-lag integration blows up
    within a few physics steps)."""
    from baselines import LinearErrorController

    env, law = gym.make("quad_env/Track-v2", scenario=name), LinearErrorController()
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for _ in range(10):
            obs, r, terminated, truncated, info = env.step(law.predict(obs)[0])
            assert not (terminated or truncated), (seed, info["termination_reason"])
        assert np.isfinite(obs).all() and np.isfinite(r), seed
        assert np.linalg.norm(info["position"] - info["reference_position"]) < 0.3, seed


def test_sparse_randomization_draws_each_group_with_its_probability():
    """randomized_sparse: each effect group in about half the episodes, independently, so some
    episodes are nominal; randomized itself draws every group every episode."""
    env = gym.make("quad_env/Track-v2", scenario="randomized_sparse")
    have = []
    for seed in range(200):
        env.reset(seed=seed)
        fx = env.unwrapped.fx
        have.append((fx.mass_scale != 1.0, fx.motor_lag is not None, bool(fx.winds), bool(np.any(fx.quadratic_drag))))
    have = np.array(have)
    assert np.all(np.abs(have.mean(axis=0) - 0.5) < 0.12), have.mean(axis=0)
    assert 3 <= np.sum(~have.any(axis=1)) <= 25  # a sixteenth nominal: 12.5 expected of 200
    env = gym.make("quad_env/Track-v2", scenario="randomized")
    env.reset(seed=3)
    fx = env.unwrapped.fx
    assert fx.mass_scale != 1.0 and fx.motor_lag is not None and fx.winds and np.any(fx.quadratic_drag)
    with pytest.raises(ValueError, match="effect_probability"):
        SCENARIOS["randomized"]().__class__(effect_probability=1.5)


def test_a_rotor_lag_too_short_to_integrate_raises():
    env = gym.make("quad_env/Track-v2", scenario="motor_lag")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="stably"):
        env.unwrapped.physics.set_motor_lag((0.001, 0.002))
    env.unwrapped.physics.set_motor_lag(None)  # one physics step: stable
    assert env.unwrapped.model.actuator_dynprm[0, 0] == env.unwrapped.sim_dt


def test_composition_by_name_and_list_and_bad_input():
    assert make_scenario("payload+delay").name == "payload+delay"
    assert make_scenario(["payload", Payload(0.1)]).parts[1].factor == 1.1  # a payload of 10 % of the mass
    for quantity, field in (("mass", "mass_scale"), ("inertia", "inertia_scale"), ("thrust", "thrust_scale")):
        fx = Effects()
        Compose(ScaleModel(quantity, 1.5), ScaleModel(quantity, 2.0)).apply(np.random.default_rng(0), fx)
        assert getattr(fx, field) == 3.0  # factors multiply
    with pytest.raises(ValueError, match="quantity"):
        ScaleModel("drag", 1.1)
    with pytest.raises(ValueError):
        make_scenario("blizzard")
    for bad in (lambda: Payload(-1.0), lambda: MotorLag(rise=0.0), lambda: Wind("gale", 3.0),
                lambda: Wind("constant", -1.0), lambda: ActionDelay(0)):  # fmt: skip
        with pytest.raises(ValueError):
            bad()


def test_suites_are_named_scenarios_and_expand():
    from quad_env.bench.presets import SUITES, expand_scenarios

    for members in SUITES.values():
        assert all(make_scenario(s).name == s for s in members)
    assert expand_scenarios(["suite"]) == list(SUITES["full"]) and len(SUITES["full"]) == 14
    assert expand_scenarios(["neural_fly"]) == ["nominal", "wind_constant_4.2", "wind_constant_8.5",
                                                "wind_constant_12.1", "wind_sinusoidal_8.5_2.4"]  # fmt: skip
    assert expand_scenarios(["headline", "delay"]) == [*SUITES["headline"], "delay"]


def test_two_winds_in_one_episode_are_refused():
    env = gym.make("quad_env/Track-v1", scenario=["wind_constant_8.5", "wind_dryden_4.2"])
    with pytest.raises(ValueError, match="at most one wind"):
        env.reset(seed=0)


def test_held_out_wind_speed_is_a_named_scenario():
    env = hover("wind_constant_15.0")
    u = env.unwrapped
    assert np.linalg.norm(u.fx.winds[0].velocity(0.0)) == pytest.approx(15.0)


def test_mixture_draws_one_part_per_episode_with_its_weights():
    """randomized_hard: half the episodes are exactly the hard combination, half domain
    randomisation; seeded; bad weights raise."""
    from quad_env.scenarios import Mixture

    env = gym.make("quad_env/Track-v1", scenario="randomized_hard")
    hard = gym.make("quad_env/Track-v1", scenario="hard")
    hard.reset(seed=0)
    ref = hard.unwrapped.fx.privileged()
    is_hard = []
    for seed in range(400):
        env.reset(seed=seed)
        p = env.unwrapped.fx.privileged()
        same = np.allclose(np.delete(p, [5, 6]), np.delete(ref, [5, 6]))  # the wind heading is drawn anew
        is_hard.append(same)
    assert 0.43 < np.mean(is_hard) < 0.57  # 400 draws of p = 0.5: 3.5 standard deviations
    env.reset(seed=7)
    a = env.unwrapped.fx.privileged()
    env.reset(seed=7)
    np.testing.assert_array_equal(a, env.unwrapped.fx.privileged())
    only = Mixture(("payload", "hard"), weights=(1.0, 0.0))
    assert only.needs_motor_lag and only.random_plant
    for bad in ((1.0,), (-1.0, 2.0), (0.0, 0.0), (np.nan, 1.0)):
        with pytest.raises(ValueError, match="weights"):
            Mixture(("payload", "hard"), weights=bad)
    with pytest.raises(ValueError, match="unknown scenario"):
        Mixture(("payload", "storm"))


def test_composed_and_parametrised_scenarios_have_readable_names():
    from quad_env.scenarios import Compose, InertiaError, Payload, ScaleModel, Wind

    assert make_scenario("payload+wind_dryden_8.5").name == "payload+wind_dryden_8.5"
    assert Compose(Payload(), Wind("dryden", 6.0)).name == "payload+wind_dryden_6.0"
    assert str(Compose(Payload(1.5), InertiaError())) == "payload_1.5+inertia"
    assert Wind("sinusoidal", 8.5, amplitude=2.4).name == "wind_sinusoidal_8.5_2.4"
    assert ScaleModel("thrust", 0.8).name == "thrust_0.8"
    assert Wind("constant", 4.2, name="mine").name == "mine"


def test_a_recorded_name_makes_its_scenario_again():
    """Names a scenario gives itself parse back into the same scenario (the same effects, seeded)."""
    from quad_env.plant import Effects
    from quad_env.scenarios import Compose, InertiaError, Payload, Wind

    for made in (Wind("dryden", 6.0), Wind("sinusoidal", 8.5, amplitude=2.4), Payload(1.5), InertiaError(1.1),
                 Compose(Payload(1.5), Wind("constant", 15.0))):  # fmt: skip
        again = make_scenario(made.name)
        assert again.name == made.name
        fx_a, fx_b = Effects(), Effects()
        made.apply(np.random.default_rng(3), fx_a)
        again.apply(np.random.default_rng(3), fx_b)
        assert (fx_a.mass_scale, fx_a.inertia_scale, len(fx_a.winds)) == (fx_b.mass_scale, fx_b.inertia_scale,
                                                                           len(fx_b.winds))  # fmt: skip
        for wa, wb in zip(fx_a.winds, fx_b.winds, strict=True):
            assert (wa.kind, wa.speed) == (wb.kind, wb.speed)
    with pytest.raises(ValueError, match="parametrised name"):
        make_scenario("wind_gale_6.0")


def test_payload_is_one_fraction_of_the_mass_everywhere():
    """``payload_<x>`` adds x of the vehicle's mass, as the ``payload`` scenario (0.3) and the
    envelope's payload axis count it."""
    from quad_env.bench.envelope import AXES

    assert make_scenario("payload_0.3").factor == make_scenario("payload").factor == pytest.approx(1.3)
    assert make_scenario("payload_1.5").factor == pytest.approx(2.5)
    assert AXES["payload"].build(0.3)[0].factor == make_scenario("payload_0.3").factor


def test_a_scenario_the_vehicle_cannot_fly_is_refused_with_its_range():
    """A typo (85 for 8.5 m/s), a payload beyond the rotors' lift, a thrust factor below the weight:
    a ValueError naming the vehicle's range, from gym.make and from the CLIs' check, never an
    episode flown. The wind bound is the steady drag that tilts the thrust axis to the 70 deg at
    which the episode ends: m g tan(70 deg) / d_xy."""
    import math

    import gymnasium as gym

    from quad_env.params import QuadParams

    p = QuadParams()
    top = max_wind(p, math.radians(70.0))
    assert top == pytest.approx(p.mass * p.gravity * math.tan(math.radians(70.0)) / p.drag[0])
    assert 60.0 < top < 61.0  # 60.3 m/s for the default vehicle
    for name, match in (("wind_dryden_85", "up to 60.3 m/s"), ("wind_constant_1000", "up to 60.3 m/s"),
                        ("wind_sinusoidal_45_20", "wind of 65 m/s"), ("payload_12", "x < 9.22"),
                        ("mass_11", "at most 10.22 times"), ("thrust_0.05", "must be > 0.098"),
                        ("hard+wind_dryden_85", "up to 60.3")):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            gym.make("quad_env/Track-v2", scenario=name)
    gym.make("quad_env/Track-v2", scenario="wind_constant_60.0")  # inside the range: flown
    # a vehicle with more drag holds against less wind; a scenario's wind is its force per unit mass
    draggy = p.replace(drag=(2 * p.drag[0], 2 * p.drag[1], p.drag[2]))
    gym.make("quad_env/Track-v2", scenario="wind_constant_40.0", vehicle=draggy)  # 20 m/s there: flown
    refusal = r"a wind of 35 m/s \(the scenario's times 0\.5 on this vehicle\).*up to 30\.2"
    with pytest.raises(ValueError, match=refusal):
        gym.make("quad_env/Track-v2", scenario="wind_constant_70.0", vehicle=draggy)


def test_on_the_crazyflie_a_wind_takes_the_hummingbirds_share_of_its_lateral_authority():
    """The vehicle-relative wind (docs/theory.md, "Vehicles"): the Crazyflie's force per unit mass
    from "8.5 m/s" over its lateral authority equals the Hummingbird's; 1 exactly there."""
    cf = VEHICLES["crazyflie"]
    assert wind_scale(P) == 1.0
    share = {}
    for name, p in VEHICLES.items():
        env = hover("wind_constant_8.5", vehicle=name)
        w = env.unwrapped.fx.winds[0].velocity(0.0)
        assert np.linalg.norm(w) == pytest.approx(8.5 * wind_scale(p))
        share[name] = p.drag[0] * np.linalg.norm(w) / p.mass / lateral_authority(p)
    assert share["crazyflie"] == pytest.approx(share["hummingbird"], rel=1e-12)
    assert wind_scale(cf) == pytest.approx(0.41, abs=0.005)
    assert lateral_authority(P) == pytest.approx(P.gravity * np.tan(np.radians(70)))  # by the tilt limit
    assert lateral_authority(cf) == pytest.approx(np.sqrt((4 * 0.12 / cf.mass) ** 2 - cf.gravity**2))  # by thrust
    # a sinusoidal wind's amplitude is scaled with its speed; the refusal reads the scaled wind
    wm = hover("wind_sinusoidal_8.5_2.4", vehicle="crazyflie").unwrapped.fx.winds[0]
    assert (wm.speed, wm.amplitude) == pytest.approx((8.5 * wind_scale(cf), 2.4 * wind_scale(cf)))
    # the same share of the authority: a named wind is flyable on both vehicles or on neither (the
    # Crazyflie's thrust holds 24.7 m/s sideways, the scaled 60.3)
    assert max_wind(cf, np.radians(70)) == pytest.approx(24.73, abs=0.01)
    for name in VEHICLES:
        gym.make("quad_env/Hover-v1", scenario="wind_constant_60.0", vehicle=name)
        with pytest.raises(ValueError, match="flies winds up to"):
            gym.make("quad_env/Hover-v1", scenario="wind_constant_61.0", vehicle=name)


def test_quadratic_drag_is_per_unit_mass_on_every_vehicle():
    for name, p in VEHICLES.items():
        u = hover("quadratic_drag", vehicle=name).unwrapped
        from quad_env import plant_kernels as R

        np.testing.assert_allclose(u.plant.row[R.R_CX : R.R_CZ + 1] / p.mass, np.asarray(QUADRATIC_DRAG) / P.mass,
                                   rtol=1e-15)  # fmt: skip
    assert hover("quadratic_drag").unwrapped.plant.row[R.R_CX] == QUADRATIC_DRAG[0]  # the Hummingbird to the bit


@pytest.mark.parametrize("name", ["randomized", "randomized_sparse"])
def test_a_randomised_plant_stays_within_what_its_vehicle_lifts(name):
    """Plant draws past the vehicle's max_mass_ratio (1.3 on the Crazyflie: what its references'
    speed allows) are drawn again; on the Hummingbird (7.0) every draw is the unguarded one, bit for
    bit; a ratio no draw meets cuts the mass to it."""
    from quad_env.vehicles import max_mass_ratio

    assert max_mass_ratio(VEHICLES["crazyflie"]) == pytest.approx(1.3)
    assert max_mass_ratio(VEHICLES["hummingbird"]) == pytest.approx(7.04, abs=0.01)
    sc = make_scenario(name)

    def draws(ratio: float) -> np.ndarray:
        out = []
        for seed in range(300):
            fx = Effects(max_mass_ratio=ratio)
            sc.apply(np.random.default_rng(seed), fx)
            out.append((fx.mass_scale, fx.inertia_scale, fx.thrust_scale, fx.action_delay))
        return np.array(out)

    free = draws(np.inf)
    np.testing.assert_array_equal(draws(max_mass_ratio(VEHICLES["hummingbird"])), free)
    cf = draws(1.3)
    assert np.all(cf[:, 0] <= 1.3 * cf[:, 2]) and np.any(free[:, 0] > 1.3 * free[:, 2])
    ok = free[:, 0] <= 1.3 * free[:, 2]  # only the draws past the ratio are drawn again
    np.testing.assert_array_equal(cf[ok, :3], free[ok, :3])
    assert np.all(np.any(cf[~ok, :3] != free[~ok, :3], axis=1))
    cut = draws(0.5)  # below every draw's mass/thrust (0.9 / 1.05): the mass is cut to the ratio
    drawn = cut[:, 0] != 1.0
    assert np.any(drawn) and np.allclose(cut[drawn, 0], 0.5 * cut[drawn, 2])


def test_no_training_episode_on_the_crazyflie_asks_more_than_its_rotors_give():
    """On the Crazyflie the training distribution's episodes are flyable: the model-based design flies
    every one of 20 tuning seeds of ``randomized_sparse`` without a failure (before the redraw, 2
    of them crashed on a plant at 1.00-1.03 times its weight in thrust)."""
    from baselines import make_controller
    from quad_env.bench.evaluation import run_episodes

    records = run_episodes(make_controller("kalman", params="crazyflie"), "randomized_sparse",
                           tuple(500_000 + i for i in range(20)), "quad_env/Track-v2")  # fmt: skip
    assert not any(r.failed for r in records)
    assert np.mean([r.rmse for r in records]) < 0.015  # measured 0.97 cm
