"""The tuning protocol: spaces, the shipped tuned settings, the task pool, and `quad-env tune`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import quad_env_command

import baselines.tuning as spaces
import quad_env.bench.tuning as tuning
from agents.registry import AGENTS
from baselines import CONTROLLERS, make_controller
from quad_env.bench.evaluation import EVAL_SEED_BASE, run_episodes
from quad_env.bench.jobs import TaskPool, run_parallel
from quad_env.tasks import FULL_OBS_DIM


def _actions(ctrl, steps: int = 3) -> np.ndarray:
    """The controller's actions on a fixed sequence of random full observations (a behaviour print)."""
    rng = np.random.default_rng(0)
    ctrl.reset()
    out = []
    for _ in range(steps):
        obs = 0.05 * rng.standard_normal((4, FULL_OBS_DIM))
        obs[:, -10:-6] = (1.0, 0.0, 0.0, 0.0)  # a level attitude in the "full" block
        out.append(ctrl.predict(obs)[0])
    return np.array(out)


@pytest.mark.parametrize("name", list(spaces.SPACES))
def test_space_start_is_the_hand_setting(name):
    """Each space's start, mapped to keyword arguments, is its base controller at its own defaults
    (the first trial is the hand design), and lies inside the searched ranges."""
    sp = spaces.space(name)
    assert sp.base in CONTROLLERS and name in CONTROLLERS
    for p in sp.params:
        assert p.low <= sp.start[p.name] <= p.high, p.name
    np.testing.assert_array_equal(_actions(make_controller(sp.base, **sp.kwargs(sp.start))),
                                  _actions(make_controller(sp.base)))  # fmt: skip
    with pytest.raises(ValueError, match="missing"):
        sp.kwargs({})


@pytest.mark.parametrize("vehicle", ["hummingbird", "crazyflie"])
@pytest.mark.parametrize("name", list(spaces.SPACES))
def test_tuned_id_loads_its_shipped_setting(name, vehicle):
    """The shipped file of each vehicle holds its parameters, the tuned id's defaults on that
    vehicle; the study stayed within the protocol's budget (an agent's training) and beat its start."""
    record = spaces.load(name, vehicle=vehicle)
    sp = spaces.space(name)
    assert record["controller"] == name and record["base"] == sp.base
    assert record.get("vehicle", "hummingbird") == vehicle
    assert set(record["params"]) == {p.name for p in sp.params}
    np.testing.assert_array_equal(_actions(make_controller(name, params=vehicle)),
                                  _actions(make_controller(sp.base, params=vehicle,
                                                           **sp.kwargs(record["params"]))))  # fmt: skip
    budget = record["budget"]
    assert budget["trials"] * budget["episodes_per_trial"] * 500 <= AGENTS["residual"].timesteps
    assert budget["env_steps"] <= budget["trials"] * budget["episodes_per_trial"] * 500
    # the one rule: never fewer screen points passed than the hand setting, and no worse RMSE at as many
    rank, start = (len(record["stress_failed"]), record["rmse_cm"]), (len(record["start_stress_failed"]),
                                                                        record["start_rmse_cm"])  # fmt: skip
    assert rank <= start, (rank, start)
    assert record["command"].startswith("quad-env tune")
    assert ("--vehicle crazyflie" in record["command"]) == (vehicle == "crazyflie")
    assert record["stress"] == tuning.stress_points(vehicle)
    assert record["seeds"][1] <= EVAL_SEED_BASE  # tuning episodes never use an evaluation seed


def test_a_tuned_id_takes_its_vehicles_setting_or_the_one_named(tmp_path, monkeypatch):
    """On each vehicle a tuned id loads that vehicle's file (the Hummingbird's at the top, another's
    in its folder); ``tuned_on`` takes another vehicle's setting with this vehicle's model; a
    vehicle with no study names the command that writes it."""
    record = spaces.load("pid")
    monkeypatch.setattr(spaces, "TUNED_DIR", tmp_path)
    (tmp_path / "crazyflie").mkdir()
    other = {**record, "params": {**record["params"], "k_rate": 33.0}}
    (tmp_path / "pid.json").write_text(json.dumps(record))
    (tmp_path / "crazyflie" / "pid.json").write_text(json.dumps(other))
    assert spaces.tuned_file("pid", vehicle="crazyflie") == tmp_path / "crazyflie" / "pid.json"
    assert make_controller("pid").k_rate == pytest.approx(record["params"]["k_rate"])
    cf = make_controller("pid", params="crazyflie")
    assert cf.k_rate == 33.0 and cf.tuned_on == "crazyflie" and cf.params.name == "crazyflie"
    moved = make_controller("pid", params="crazyflie", tuned_on="hummingbird")
    assert moved.k_rate == pytest.approx(record["params"]["k_rate"]) and moved.params.name == "crazyflie"
    assert make_controller("pid_no_guard", params="crazyflie").k_rate == 33.0  # a switch on the tuned id
    (tmp_path / "crazyflie" / "pid.json").unlink()
    with pytest.raises(FileNotFoundError, match="quad-env tune --controllers pid --vehicle crazyflie"):
        make_controller("pid", params="crazyflie")


def test_the_screen_asks_of_a_vehicle_what_it_can_lift():
    """The screen's payload point is cut to what the vehicle lifts within 90 % of its rotors' thrust
    (the Crazyflie: 0.38 of its mass); every other point, and the Hummingbird's, stay the protocol's."""
    from quad_env.params import CRAZYFLIE

    cf = tuning.stress_points("crazyflie")
    lift = 0.9 * CRAZYFLIE.total_thrust_max / (CRAZYFLIE.mass * CRAZYFLIE.gravity) - 1.0
    assert cf["payload"] == pytest.approx(lift, abs=5e-4) and 0.37 < cf["payload"] < 0.39
    assert {k: v for k, v in cf.items() if k != "payload"} == {k: v for k, v in tuning.STRESS.items()
                                                               if k != "payload"}  # fmt: skip
    assert tuning.stress_points() == tuning.STRESS


def test_missing_tuned_file_names_the_command(tmp_path, monkeypatch):
    monkeypatch.setattr(spaces, "TUNED_DIR", tmp_path)
    with pytest.raises(FileNotFoundError, match="quad-env tune --controllers pid"):
        make_controller("pid")
    with pytest.raises(ValueError, match="no tuning space"):
        spaces.space("linear_error")


def _square(x: int) -> int:
    return x * x


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_task_pool_returns_every_tag(backend):
    with TaskPool(backend, 2) as pool:
        for i in range(5):
            pool.submit(_square, i, ("tag", i))
        got = dict(pool.next_done() for _ in range(5))
        assert len(pool) == 0
        with pytest.raises(RuntimeError):
            pool.next_done()
    assert got == {("tag", i): i * i for i in range(5)}
    assert run_parallel(_square, range(4), backend, 2) == [0, 1, 4, 9]
    with pytest.raises(ValueError, match="backend"):
        TaskPool("threads")


def test_a_trial_is_the_benchmark_statistic_and_the_screen_ranked_by_one_rule():
    """A trial's RMSE is the mean of run_episodes' per-episode RMSE (failures charged) on the
    tuning seeds, its screen the axes it fails; trials rank by the one rule -- fewer failed screen
    points first, then the lower RMSE -- whatever the RMSEs (the hand PID fails a point, the
    observer design none)."""
    seeds = (tuning.TUNE_SEED_BASE, tuning.TUNE_SEED_BASE + 1)
    res = tuning.run_trial(tuning.Trial("pid_px4", (), seeds))
    records = run_episodes(make_controller("pid_px4"), tuning.TUNE_SCENARIO, seeds)
    assert res.rmse == pytest.approx(np.mean([r.rmse for r in records]), rel=1e-12)
    assert res.stress_failed and res.env_steps >= sum(r.steps for r in records) + 500
    screened = tuning.run_trial(tuning.Trial("linear_error_observer_wide", (), seeds[:1]))
    assert screened.stress_failed == () and screened.rank < res.rank
    worse = tuning.TrialResult(10.0, 0, 0, ())
    assert worse.rank < res.rank  # passing every point outranks any RMSE at fewer


def test_the_combined_point_sees_what_the_axes_alone_do_not():
    """``hard`` in the screen: L1 at a high-gain setting with one low-pass stage (an earlier
    study's, tuned without the point) fails it; the wide observer design passes it; the point
    costs its episodes."""
    high = (("kp", (5.93, 5.93, 19.19)), ("kd", (1.541, 1.541, 2.859)), ("kR", 506.1), ("kw", 53.75),
            ("cutoff", 14.4), ("filter_order", 1))  # fmt: skip
    fails = tuning.run_trial(tuning.Trial("l1_hand", high, (tuning.TUNE_SEED_BASE,), stress=()))
    assert fails.stress_failed == ("hard",)
    passes = tuning.run_trial(tuning.Trial("linear_error_observer_wide", (), (tuning.TUNE_SEED_BASE,), stress=()))
    assert passes.stress_failed == () and passes.env_steps == 500 * (1 + tuning.SCREEN_SCENARIOS["hard"])


@pytest.mark.slow
def test_tune_cli_writes_a_file_the_design_loads(tmp_path, monkeypatch):
    """`quad-env tune` with a tiny budget writes OUT/tuned/<id>.json (the shipped baselines/tuned/
    only when --tuned-dir names it); with that directory as the package's, the controller id is
    built at those parameters; its start trial is the hand setting."""
    shipped = (spaces.TUNED_DIR / "pid.json").read_bytes()
    quad_env_command("tune", "--controllers", "pid", "--trials", "3", "--tune-seeds", "1", "--jobs", "1",
                     "--out", str(tmp_path / "out"))  # fmt: skip
    assert (spaces.TUNED_DIR / "pid.json").read_bytes() == shipped  # by default the shipped file is left alone
    (tmp_path / "out" / "tuned").rename(tmp_path / "tuned")  # written under --out instead
    record = json.loads((tmp_path / "tuned" / "pid.json").read_text())
    assert record["budget"]["trials"] == 3
    assert record["budget"]["episodes_per_trial"] == 1 + tuning.SCREEN_EPISODES == 12
    assert record["command"].startswith("quad-env tune --controllers pid")
    start = tuning.run_trial(tuning.Trial("pid_px4", (), (tuning.TUNE_SEED_BASE,)))
    assert record["start_rmse_cm"] == pytest.approx(100 * start.rmse, abs=1e-4)
    assert record["start_stress_failed"] == list(start.stress_failed)
    assert (tmp_path / "out" / "pid" / "pareto.png").is_file()
    monkeypatch.setattr(spaces, "TUNED_DIR", tmp_path / "tuned")
    ctrl = make_controller("pid")
    assert ctrl.k_rate == pytest.approx(record["params"]["k_rate"])
    assert ctrl.k_pos[0] == pytest.approx(record["params"]["k_pos_xy"])
    lines = (tmp_path / "out" / "pid" / "trials.csv").read_text().splitlines()
    assert len(lines) == 4 and lines[0].startswith("number,")


def test_a_tuned_ids_cache_key_follows_its_setting_file(tmp_path):
    """A tuned id's job recipe depends on its file: a re-tuned design is evaluated anew, never taken
    from a benchmark's job cache; a hand id depends on nothing."""
    from quad_env.bench.jobs import Job, PolicySpec, controller_spec, job_key

    assert controller_spec("pid").depends == (str(spaces.tuned_file("pid")),)
    assert controller_spec("pid_px4").depends == ()
    # a switch or sensor variant reads its tuned family's file; another vehicle's row reads that one's
    assert (
        controller_spec("pid_no_guard").depends
        == controller_spec("pid_imu").depends
        == (str(spaces.tuned_file("pid")),)
    )
    cf = spaces.tuned_file("pid", vehicle="crazyflie")
    assert controller_spec("pid", "crazyflie").depends == (str(cf),)
    moved = controller_spec("pid", "crazyflie", "hummingbird")
    assert moved.name == "pid@hummingbird" and moved.depends == (str(spaces.tuned_file("pid")),)
    assert dict(moved.kwargs) == {"name": "pid", "params": "crazyflie", "tuned_on": "hummingbird"}
    assert controller_spec("kalman", "crazyflie", "hummingbird").name == "kalman"  # nothing tuned to move
    f = tmp_path / "pid.json"
    f.write_text("{}")
    job = Job(PolicySpec("pid", "baselines:make_controller", (("name", "pid"),), (str(f),)), "nominal", (1,))
    before = job_key(job)
    f.write_text('{"params": {}}')
    assert job_key(job) != before
    with pytest.raises(ValueError, match="unknown controller"):
        controller_spec("lqr")


def test_a_study_without_the_screen_flies_only_the_tuning_episodes():
    """--no-screen: every trial is the tuning episodes alone (what the table alone would pick)."""
    result = tuning.study("linear_error_observer_tuned", trials=2, episodes=1, workers=1, backend="serial",
                          screen=False)  # fmt: skip
    assert [t["env_steps"] for t in result.trials] == [500, 500]
    assert all(t["stress_failed"] == "" for t in result.trials)
    record = result.record("quad-env tune --no-screen", 1, 1, "serial", 0, screen=False)
    assert record["budget"]["episodes_per_trial"] == 1 and record["stress"] == {}
