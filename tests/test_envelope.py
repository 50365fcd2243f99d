"""The robustness envelope: breaking points, the sweep against direct evaluation, the axes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import quad_env  # noqa: F401
from baselines import make_controller
from quad_env.bench.envelope import AXES, Point, breaking_point, breaking_table, sweep
from quad_env.bench.evaluation import eval_seeds, run_episodes
from quad_env.bench.jobs import PolicySpec


def _pts(flags: dict[float, bool]) -> list[Point]:
    return [Point("c", "a", x, 0.01, 0 if ok else 1, 1) for x, ok in flags.items()]


def test_breaking_point_is_the_last_magnitude_before_the_first_failure():
    assert breaking_point(_pts({2.0: True, 0.0: True, 3.0: False, 1.0: True})).text() == "2"
    assert breaking_point(_pts({0.0: True, 1.0: False, 2.0: True})).flown == 0.0  # the first failure decides
    assert breaking_point(_pts({0.0: True, 4.0: True})).text() == "≥ 4"
    assert breaking_point(_pts({0.5: False, 1.0: False})).text() == "< 0.5"


@pytest.mark.parametrize("axis", list(AXES))
def test_every_axis_builds_its_envs(axis):
    """Every grid magnitude and mark of every axis makes an env that resets and steps (the
    largest ones may fail the episode, never the construction)."""
    a = AXES[axis]
    assert list(a.grid) == sorted(a.grid)
    for x in (*a.grid, *a.marks):
        scenario, kwargs = a.build(x)
        env = gym.make("quad_env/Track-v2", scenario=scenario, **kwargs)
        obs, _ = env.reset(seed=0)
        obs, *_ = env.step(np.zeros(3, np.float32))
        assert np.isfinite(obs).all()
        env.close()


def test_sweep_refines_to_what_direct_evaluation_says():
    """A coarse delay grid and one bisection round: the breaking point is the largest magnitude
    flown by every seed, checked against running the episodes directly."""
    spec = PolicySpec("linear_error", "baselines:make_controller", (("name", "linear_error"),))
    points = sweep([spec], ["delay"], n_seeds=2, refine=1, backend="serial", grids={"delay": (0.0, 4.0, 6.0)})
    mags = sorted(p.magnitude for p in points)
    assert 5.0 in mags  # the bisection's midpoint of (4, 6)
    flies = {}
    for x in (4.0, 5.0, 6.0):
        scenario, kwargs = AXES["delay"].build(x)
        records = run_episodes(make_controller("linear_error"), scenario, eval_seeds(2), "quad_env/Track-v2", kwargs)
        flies[x] = not any(r.failed for r in records)
    b = breaking_point(points)
    assert flies[4.0] and not flies[6.0]  # the interval the bisection works in
    assert b.flown == (5.0 if flies[5.0] else 4.0)
    assert "| linear_error |" in breaking_table(points, ["delay"])


def test_wide_split_observer_flies_the_payloads_the_default_box_crashes():
    """The wide Box lets the guarded split design hover an unmodelled +80 % payload, which the
    default +-8 m/s^2 v_z Box clips into a crash, and fly a start perturbation of five times the
    default, which the default snap Box clips into divergence; its setpoint limits hold 30 m/s of
    wind, which the default ones clip into divergence. Where none acts it flies as that design (to
    the slower twist law's nanometres)."""
    seeds = eval_seeds(2)
    scenario, kwargs = AXES["payload"].build(0.8)
    narrow = run_episodes(make_controller("linear_error_observer_split_guarded"), scenario, seeds,
                          "quad_env/Track-v2", kwargs)  # fmt: skip
    wide = run_episodes(make_controller("linear_error_observer_wide"), scenario, seeds, "quad_env/Track-v2", kwargs)
    assert all(r.termination_reason == "crash" for r in narrow) and not any(r.failed for r in wide)
    scenario, kwargs = AXES["offset"].build(5.0)
    seeds5 = eval_seeds(5)
    narrow = run_episodes(make_controller("linear_error_observer_split_guarded"), scenario, seeds5,
                          "quad_env/Track-v2", kwargs)  # fmt: skip
    wide = run_episodes(make_controller("linear_error_observer_wide"), scenario, seeds5, "quad_env/Track-v2", kwargs)
    assert any(r.termination_reason == "diverged" for r in narrow) and not any(r.failed for r in wide)
    scenario, kwargs = AXES["wind"].build(30.0)  # the acceleration setpoint that holds 30 m/s of wind
    narrow = run_episodes(make_controller("linear_error_observer_split_guarded"), scenario, seeds,
                          "quad_env/Track-v2", kwargs)  # fmt: skip
    wide = run_episodes(make_controller("linear_error_observer_wide"), scenario, seeds, "quad_env/Track-v2", kwargs)
    assert all(r.termination_reason == "diverged" for r in narrow) and not any(r.failed for r in wide)
    for scen in ("nominal", "wind_constant_8.5"):
        a = run_episodes(make_controller("linear_error_observer_split_guarded"), scen, seeds)
        b = run_episodes(make_controller("linear_error_observer_wide"), scen, seeds)
        for x, y in zip(a, b, strict=True):  # only the slower twist law acts (the start's yaw): 4e-9 m measured
            np.testing.assert_allclose(x.position, y.position, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match="v_max"):
        make_controller("linear_error_observer_wide", v_max=(1000.0, 1000.0, 4.0))


def test_a_magnitude_the_vehicle_cannot_fly_is_failed_without_a_job(tmp_path):
    """On the Crazyflie (it lifts 1.53 times its weight) a payload of 0.6 is no scenario at all: the
    sweep marks it failed for every seed instead of building an env the scenario check refuses, and
    bisects towards it like any failure; the speed axis is relative to the vehicle's own speed."""
    from quad_env.bench.jobs import controller_spec

    spec = controller_spec("kalman", "crazyflie")
    points = sweep([spec], ["payload"], n_seeds=1, refine=1, backend="serial", grids={"payload": (0.0, 0.6)},
                   cache_dir=tmp_path, vehicle="crazyflie")  # fmt: skip
    by = {p.magnitude: p for p in points}
    assert by[0.6].failed == by[0.6].seeds == 1 and by[0.6].rmse == 3.0 and by[0.0].flies
    assert 0.3 in by  # the bisection's midpoint, flown
    assert len(list(tmp_path.rglob("*.pkl"))) == len(points) - 1  # a job (cached) for every point but 0.6
    env = gym.make("quad_env/Track-v2", vehicle="crazyflie", **AXES["speed"].build(2.0)[1])
    assert env.unwrapped.task.reference.speed == pytest.approx(0.45, abs=1e-3)  # omega 2, at the vehicle's 0.45
    assert env.unwrapped.task.reference.omega == 2.0


def test_two_runs_envelopes_on_one_report(tmp_path):
    """``quad-env envelope --compare``: two finished runs' points, each controller labelled by its
    run, on one breaking table and one plot per axis they share."""
    from quad_env.bench.envelope import compare, read_csv, write_csv

    a = [Point("pid", "delay", 0.0, 0.01, 0, 2), Point("pid", "delay", 2.0, 0.5, 1, 2),
         Point("pid", "wind", 0.0, 0.01, 0, 2)]  # fmt: skip
    b = [Point("pid", "delay", 0.0, 0.02, 0, 2), Point("pid", "delay", 2.0, 0.03, 0, 2)]
    for name, pts in (("hb", a), ("cf", b)):
        (tmp_path / name).mkdir()
        write_csv(pts, tmp_path / name / "envelope.csv")
    assert read_csv(tmp_path / "hb" / "envelope.csv") == [Point(p.controller, p.axis, p.magnitude, p.rmse, p.failed,
                                                                 p.seeds) for p in a]  # fmt: skip
    md = compare([tmp_path / "hb", tmp_path / "cf"], ["hummingbird", "crazyflie"], tmp_path / "out")
    assert "| pid (hummingbird) | 0 |" in md and "| pid (crazyflie) | ≥ 2 |" in md
    assert "wind" not in md.split("## Breaking points")[1].split("\n")[2]  # only the shared axis
    assert (tmp_path / "out" / "envelope_delay.png").exists() and not (tmp_path / "out" / "envelope_wind.png").exists()
    with pytest.raises(ValueError, match="two or more"):
        compare([tmp_path / "hb"], ["hb"], tmp_path / "x")
