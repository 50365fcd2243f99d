"""The benchmark's report pieces: the verdict's minimum difference, the family and Neural-Fly tables,
the budgets, the envelope score and the plots' series limit (no training, no subprocess)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quad_env.bench.envelope import AXES, Breaking, Point, axis_score, breaking_table, score
from quad_env.bench.evaluation import EpisodeRecord
from quad_env.bench.presets import FAMILIES
from quad_env.bench.reports import SERIES_PER_PLOT, plot_rmse_bars, series_groups
from quad_env.bench.stats import SummaryRow
from quad_env.bench.tables import budget_table, combined_table, flight_rows, neural_fly_table
from quad_env.bench.training import Trained, TrainTask, train_key
from quad_env.bench.verdict import verdict


def _row(controller: str, scenario: str, rmse: float, ci: float) -> SummaryRow:
    return SummaryRow(controller, scenario, 10, rmse, ci, rmse, ci, rmse, 0.0, "-", 0.0, 0.0)


def _agent(scenario: str, rmse: float, ci: float) -> dict:
    return {"controller": "ppo_x", "scenario": scenario, "seeds": 5, "rmse": rmse, "rmse_ci": ci, "failure_rate": 0.0}


def test_verdict_calls_differences_below_the_minimum_level():
    """CIs apart but 0.01 cm apart is level; 10 % apart with CIs apart is better or worse; the
    reference is the best *family* design (an ablation row never is)."""
    tuned = "linear_error_observer_tuned"
    base = [_row(tuned, "a", 0.0100, 1e-6), _row(tuned, "b", 0.10, 1e-4), _row(tuned, "c", 0.10, 1e-4),
            _row("linear_error_observer_wide", "b", 0.01, 1e-4),
            _row("linear_error_in_loop", "c", 0.001, 1e-6)]  # fmt: skip
    agents = {"x": [_agent("a", 0.0099, 1e-6), _agent("b", 0.09, 1e-4), _agent("c", 0.11, 1e-4)]}
    (line,) = verdict(base, agents)
    assert "better (CIs apart) in b," in line and "level in a," in line and "worse in c of 3" in line
    assert "linear_error_observer_wide" not in line and "linear_error_in_loop" not in line
    # within the absolute floor (0.05 cm) even a 50 % difference is level
    (line,) = verdict([_row("pid", "a", 0.0004, 1e-7)], {"x": [_agent("a", 0.0002, 1e-7)]})
    assert "level in a" in line


def _record(controller: str, scenario: str, rmse: float, seed: int = 0) -> EpisodeRecord:
    return EpisodeRecord(controller, scenario, seed, rmse, rmse, False, None, 500, 0.0, 0.0, 0.0)


def test_tables_are_labelled_by_controller_id_and_carry_the_flight_column():
    records = [_record(name, s, 0.01 * (i + 1), seed) for i, name in enumerate(FAMILIES)
               for s in ("nominal", "wind_sinusoidal_8.5_2.4") for seed in range(3)]  # fmt: skip
    records += [_record("ppo_residual/s0", "nominal", 0.02), _record("ppo_residual/s1", "nominal", 0.03)]
    table = combined_table(records, ["nominal"])
    for name in FAMILIES:
        assert f"| `{name}` |" in table
    assert "| `ppo_residual` (2 seeds) | 2.50 ± " in table
    lines = neural_fly_table(records)
    text = "\n".join(lines)
    assert "another vehicle in real air" in text
    assert "| INDI | 7.7 | 11.1 |" in text  # the released logs' numbers, nominal and 8.5 + 2.4 sin t
    assert set(flight_rows()) >= {"INDI", "L1 adaptive", "Neural-Fly", "nonlinear baseline"}


def test_budget_table_lists_every_tuned_design_beside_the_agents():
    from baselines.tuning import SPACES

    lines = budget_table(
        [Trained("residual", 0, "x.zip", 190.0), Trained("residual", 1, "y.zip", 210.0)], {"residual": 2_000_000}
    )
    text = "\n".join(lines)
    for name in SPACES:
        assert f"| `{name}` | TPE, " in text
    assert "| `ppo_residual` | PPO, 2 seed(s) | 2,000,000 each | 200 each |" in text
    lines = budget_table([Trained("direct_bootstrapped", 0, "z.zip", 41.0)], {"direct_bootstrapped": 8192})
    assert "| `ppo_direct_bootstrapped` | cloning `kalman`, PPO, 1 seed(s) | 212,992 each | 41 each |" in lines


def test_envelope_score_is_the_capped_mean_of_the_axes():
    def pts(controller, axis, flown, fails):
        out = [Point(controller, axis, x, 0.01, 0, 1) for x in flown]
        return out + [Point(controller, axis, x, 3.0, 1, 1) for x in fails]

    a = AXES["wind"]
    assert axis_score(Breaking("c", "wind", 20.0, 25.0)) == pytest.approx(20.0 / a.scale)
    assert axis_score(Breaking("c", "wind", 80.0, None)) == 1.0  # capped
    assert axis_score(Breaking("c", "speed", None, 1.0)) == 0.0
    assert axis_score(Breaking("c", "speed", 2.5, 3.0)) == pytest.approx((2.5 - 1.0) / (4.0 - 1.0))
    points = pts("c", "wind", (0.0, 20.0), (25.0,)) + pts("c", "delay", (0.0, 1.0, 2.0, 3.0), (4.0,))
    assert score(points, "c", ("wind", "delay")) == pytest.approx(0.5 * (20.0 / 40.0 + 3.0 / 6.0))
    assert np.isnan(score(points, "c", ("wind", "noise")))
    assert breaking_table(points, ("wind", "delay")).splitlines()[-1].endswith("| 0.50 |")


def test_plots_hold_at_most_eight_series(tmp_path: Path):
    names = [f"c{i}" for i in range(11)]
    groups = series_groups(names, tmp_path / "p.png")
    assert [len(g) for g, _ in groups] == [SERIES_PER_PLOT, 3]
    assert [f.name for _, f in groups] == ["p.png", "p_2.png"]
    files = plot_rmse_bars({n: {"nominal": (0.01, 0.001)} for n in names}, ["nominal"], tmp_path / "bars.png")
    assert [f.name for f in files] == ["bars.png", "bars_2.png"] and all(f.exists() for f in files)


def test_the_training_cache_key_is_the_configuration_it_trains():
    """The benchmark's training cache key is the configuration without its folder: another folder is
    the same run, another seed, budget or kind file value another; a residual on a re-tuned base is
    another configuration, a direct agent has no base."""
    from unittest import mock

    direct, res = TrainTask("direct", 0, 3_014_656, None, "runs"), TrainTask("residual", 0, 2_007_040, None, "runs")
    keys = train_key(direct), train_key(res)
    assert train_key(TrainTask("direct", 0, 3_014_656, None, "elsewhere")) == keys[0]
    assert train_key(TrainTask("direct", 1, 3_014_656, None, "runs")) != keys[0]
    assert train_key(TrainTask("direct", 0, 3_014_656, "randomized", "runs")) != keys[0]
    from agents.registry import AGENTS

    gamma = {**AGENTS["direct"].ppo["quad_env/Track-v2"], "gamma": 0.995}
    with mock.patch.dict(AGENTS["direct"].ppo, {"quad_env/Track-v2": gamma}):  # an edited kind file
        assert train_key(direct) != keys[0]
    with mock.patch("agents.bases.base_setting", lambda base: {"window": 2.0}):
        assert train_key(res) != keys[1] and train_key(direct) == keys[0]


def test_the_full_presets_learning_curves_are_plotted_beside_the_designs(tmp_path):
    """A run with an ``eval.csv`` (what PeriodicEval writes) becomes a curve of its kind; the
    designs are evaluated on the same 3 seeds (cached like every job) and the section links the
    files it wrote. The quick preset has no curves (its trainings do not evaluate themselves)."""
    from agents.curves import CURVE_DESIGNS, read_curve
    from quad_env.bench.benchmark import Options, curves_section, plan

    run = tmp_path / "runs" / "quad_env_Track-v2__residual__0__x"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text("kind: residual\n")
    rows = ["timesteps,train_wall_s,scenario,rmse,failure_rate"]
    rows += [f"{k * 1000},{k * 2.0:.2f},{s},{0.1 / (k + 1)},0" for k in range(3) for s in ("nominal", "hard")]
    (run / "eval.csv").write_text("\n".join(rows) + "\n")
    curve = read_curve(run)
    np.testing.assert_array_equal(curve.timesteps, [0, 1000, 2000])
    np.testing.assert_allclose(curve.rmse["hard"], [0.1, 0.05, 0.1 / 3])
    p = plan(Options(preset="full", out=str(tmp_path / "out"), jobs=1, backend="serial"))
    assert p.preset.curve_freq == 200_000 and plan(Options(preset="quick")).preset.curve_freq == 0
    trained = [Trained("residual", 0, str(run / "final_model.zip"), 1.0)]
    (line,) = [x for x in curves_section(p, trained) if "curves.png" in x]
    assert all(d in line for d in CURVE_DESIGNS) and "every 200,000 timesteps" in line
    assert (p.out / "curves.png").stat().st_size > 10_000
    assert len((p.out / "curves.csv").read_text().splitlines()) == 1 + 6 + 2 * len(CURVE_DESIGNS)


def test_a_run_on_the_crazyflie_trains_there_and_shows_the_transfer_rows(tmp_path):
    """``--vehicle crazyflie``: its own results folder, agents trained with the vehicle set (their
    rerun command too), and the full preset's transfer table: each tuned family at its own setting
    and at the Hummingbird's, on the Crazyflie, as measured rows (the quick preset has none)."""
    from quad_env.bench.benchmark import Options, plan, transfer_section
    from quad_env.bench.evaluation import eval_seeds
    from quad_env.bench.jobs import Job, controller_spec

    assert plan(Options(vehicle="crazyflie")).out == Path("results/benchmark_quick_crazyflie")
    assert plan(Options()).out == Path("results/benchmark_quick") and not plan(Options()).preset.transfer
    task = TrainTask("residual", 0, 2048, None, "runs", vehicle="crazyflie")
    assert task.config().env.kwargs["vehicle"] == "crazyflie"
    assert "env.kwargs.vehicle=crazyflie" in task.command() and train_key(task) != train_key(
        TrainTask("residual", 0, 2048, None, "runs")
    )
    p = plan(Options(preset="full", vehicle="crazyflie", scenarios=("nominal",), eval_seeds=1,
                     out=str(tmp_path), jobs=1, backend="serial"))  # fmt: skip
    own = p.run_jobs([Job(controller_spec(n, "crazyflie"), "nominal", tuple(eval_seeds(1))) for n in ("indi", "pid")])
    md = "\n".join(transfer_section(p, own))
    assert "## Transfer" in md and "Flown on the crazyflie" in md
    rows = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| `")}
    assert {"`indi`", "`indi@hummingbird`", "`pid`", "`pid@hummingbird`", "`kalman_adaptive@hummingbird`"} <= set(rows)
    assert "`kalman@hummingbird`" not in rows  # nothing tuned: nothing to move
    assert all(len(line.split("|")) == 4 and line.split("|")[2].strip() for line in rows.values())
