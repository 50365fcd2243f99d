"""Layer 3: every CLI runs end to end in a subprocess with a tiny budget."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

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
    proc = run("scripts/bench_speed.py", "--steps", "200", "--repeats", "1")
    assert "bare mj_step" in proc.stdout and "env steps/s" in proc.stdout


def test_measure_exactness_cli():
    proc = run("scripts/measure_exactness.py", "--seeds", "1")
    assert "| exact | filter | 5 |" in proc.stdout and "figure8" in proc.stdout
