"""Layer 3: every CLI runs end to end in a subprocess with a tiny budget."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

from conftest import require

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


def test_evaluate_cli(tmp_path):
    out = tmp_path / "eval"
    proc = run("scripts/evaluate.py", "--controllers", "linear_error", "se3", "--scenarios", "nominal", "delay",
               "--episodes", "1", "--workers", "2", "--out", str(out))  # fmt: skip
    assert "| linear_error | nominal |" in proc.stdout
    assert (out / "summary.md").read_text().count("\n") == 2 + 4
    assert (out / "command.txt").exists() and (out / "rmse_by_scenario.png").exists()


def test_bench_speed_cli():
    proc = run("scripts/bench_speed.py", "--steps", "200", "--repeats", "1", "--vector", "1", "32",
               "--vector-budget", "2000")  # fmt: skip
    assert "bare mj_step" in proc.stdout and "env steps/s" in proc.stdout
    assert "| QuadVectorEnv | 32 |" in proc.stdout and "physics path 'native'" in proc.stdout


def test_measure_exactness_cli():
    proc = run("scripts/measure_exactness.py", "--seeds", "1")
    assert "| exact | filter | 5 |" in proc.stdout and "figure8" in proc.stdout


def test_benchmark_cli_tiny(tmp_path):
    out = tmp_path / "bench"
    proc = run("scripts/benchmark.py", "--timesteps", "2048", "--seeds", "1", "--episodes", "1",
               "--scenarios", "nominal", "hard", "--runs-dir", str(tmp_path / "runs"), "--out", str(out),
               "--workers", "2", "--crash-seeds", "2")  # fmt: skip
    text = (out / "benchmark.md").read_text()
    assert "## Verdict" in text and "| ppo_residual_guarded | hard |" in text
    assert "## `hard` over 2 evaluation seeds" in text and "| linear_error_observer_split | " in text
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from benchmark import kind_of_run
    finally:
        sys.path.pop(0)
    with open(out / "training.csv") as f:  # a saved run's kind is found from its config
        for row in csv.DictReader(f):
            assert kind_of_run(Path(row["model"]).parent) == row["mode"]
    assert "| ppo_direct_isotropic | nominal |" in text
    for name in ("summary.csv", "episodes.csv", "training.csv", "commands.txt", "rmse_by_scenario.png",
                 "rmse_summary.png"):  # fmt: skip
        assert (out / name).exists(), name
    assert "wrote" in proc.stdout
    assert "timesteps, " in proc.stdout and "ETA" in proc.stdout  # each training run prints its progress
    (out / "rmse_summary.png").unlink()
    run("scripts/benchmark.py", "--replot", str(out))  # redrawn from episodes.csv alone
    assert (out / "rmse_summary.png").exists()
    gen = run("scripts/generalization.py", "--from", str(out), "--out", str(tmp_path / "gen"), "--episodes", "1",
              "--workers", "1", "--cells", "figure8:wind_constant_15.0", "circle:hard").stdout  # fmt: skip
    assert "| controller | figure8: wind_constant_15.0 | circle: hard |" in gen
    assert "direct PPO, isotropic linear actor (1 seeds)" in gen
    table = run("scripts/benchmark.py", "--table", str(out)).stdout
    assert "| controller | nominal | hard |" in table
    assert "| **residual PPO, isotropic, fast + slow estimate, gSDE, guards (default) (1 seeds)** |" in table
    assert "| residual PPO, scheduled-gain MLP actor (1 seeds) |" in table


def test_benchmark_trains_and_evaluates_on_ray(tmp_path):
    """--backend ray runs the training jobs (seeds x agent kinds) as Ray tasks too, on a local cluster."""
    require("ray")
    out = tmp_path / "bench"
    proc = run("scripts/benchmark.py", "--timesteps", "2048", "--seeds", "1", "--episodes", "1",
               "--scenarios", "nominal", "--runs-dir", str(tmp_path / "runs"), "--out", str(out),
               "--workers", "2", "--backend", "ray")  # fmt: skip
    assert proc.stdout.count("trained ") == 3  # the quick preset's agent kinds, as their Ray tasks finished
    assert "timesteps," in proc.stdout  # the runs' progress lines reach the driver's output
    text = (out / "benchmark.md").read_text()
    assert "| ppo_residual_guarded | nominal |" in text and "| ppo_direct_isotropic | nominal |" in text


def test_record_cli_writes_videos_and_a_strip(tmp_path):
    out = tmp_path / "videos"
    proc = run("scripts/record.py", "--controllers", "linear_error", "--scenarios", "nominal", "--seconds", "0.4",
               "--width", "160", "--height", "120", "--out", str(out), "--strip", str(tmp_path / "strip.png"),
               "--strip-times", "0.1", "0.3")  # fmt: skip
    video = out / "linear_error_nominal.mp4"
    assert video.stat().st_size > 1000 and "wrote" in proc.stdout
    from PIL import Image

    assert Image.open(tmp_path / "strip.png").size == (320, 120)  # two frames side by side


def test_killed_benchmark_reuses_what_it_finished(tmp_path):
    """Kill a tiny benchmark as soon as its first training run is recorded; the rerun with the
    same --out reuses that run, and a third run reuses every training run and evaluation job."""
    import signal
    import time

    out, runs = tmp_path / "bench", tmp_path / "runs"
    args = [sys.executable, "scripts/benchmark.py", "--timesteps", "2048", "--seeds", "1", "--episodes", "1",
            "--scenarios", "nominal", "--runs-dir", str(runs), "--out", str(out), "--workers", "1"]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    deadline = time.time() + 300
    while not list((out / "cache").glob("train_*.json")) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(list((out / "cache").glob("train_*.json"))) == 1, "killed after exactly one finished run"
    assert not (out / "benchmark.md").exists() and not list(out.glob(".*.tmp"))  # nothing half-written
    second = run(*args[1:])
    assert second.stdout.count("reused training run") == 1 and second.stdout.count("trained ") == 2
    third = run(*args[1:])
    assert third.stdout.count("reused training run") == 3 and "trained " not in third.stdout
    n_jobs = 10 + 3  # baselines (benchmark.BASELINES) and agents (one per kind), one scenario
    assert f"reused {n_jobs} of {n_jobs} evaluation jobs" in third.stdout
    assert (out / "benchmark.md").read_text().count("| ppo_direct_isotropic | nominal |") == 1


def test_guard_grid_cli_tiny():
    """scripts/guard_grid.py on two evaluation seeds prints both grids and the without-tilt line."""
    out = run("scripts/guard_grid.py", "--seeds", "2").stdout
    assert "| hand observer | 0 (" in out and "| fast hand observer |" in out
    assert "(2.0, 6.0, 60.0)" in out and "without the tilt guard: hand observer 0 (" in out


def test_experiments_cli_tiny(tmp_path):
    """One tiny experiment end to end (train, evaluate, summary row, the jsonl record), and every
    named experiment is a valid TrainConfig (so a documented command cannot rot silently)."""
    import json

    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import benchmark
        import experiments
    finally:
        sys.path.pop(0)
    from agents.config import TrainConfig, resolve

    for name, fields in experiments.EXPERIMENTS.items():
        assert TrainConfig(**{**experiments.BASE, **fields}).total_timesteps > 0, name
    for kind, fields in benchmark.AGENT_KINDS.items():  # and every agent kind the benchmark trains
        cfg = resolve(TrainConfig(**fields))
        assert cfg.mode == kind.split("_")[0], kind
    # the previous direct defaults stay pinned where recorded runs need them
    assert resolve(TrainConfig(**benchmark.AGENT_KINDS["direct_randomized"])).ppo["ent_coef"] == 0.005
    proc = run("scripts/experiments.py", "direct-isotropic", "--timesteps", "1024", "--episodes", "1",
               "--set", "n_envs=8", "--set", "ppo.batch_size=256", "--runs-dir", str(tmp_path))  # fmt: skip
    assert "| direct-isotropic n_envs=8 ppo.batch_size=256 | 1,024 |" in proc.stdout
    (row,) = [json.loads(x) for x in (tmp_path / "experiments" / "direct-isotropic.jsonl").read_text().splitlines()]
    assert row["seed"] == 0 and len(row["rmse_cm"]) == 1 and row["scenarios"]["nominal"]["failed"] in (0, 1)


def test_every_agent_kind_is_found_from_its_resolved_config(tmp_path):
    """benchmark.kind_of_run (what --agents labels a saved run with): every kind's own resolved
    config maps back to that kind, the more specific one where two match (direct_randomized over
    direct)."""
    import yaml

    from agents.config import resolve

    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import benchmark
    finally:
        sys.path.pop(0)
    for kind in benchmark.AGENT_KINDS:
        run_dir = tmp_path / kind
        run_dir.mkdir()
        cfg = resolve(benchmark._config(kind, 0, 1000, None, ()))
        (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
        assert benchmark.kind_of_run(run_dir) == kind
    # a run saved before the guards existed (no "guard" key) had them off
    old = resolve(benchmark._config("residual_isotropic_two_sde", 0, 1000, None, ())).to_dict()
    del old["guard"]
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "config.yaml").write_text(yaml.safe_dump(old, sort_keys=False))
    assert benchmark.kind_of_run(tmp_path / "old") == "residual_isotropic_two_sde"
