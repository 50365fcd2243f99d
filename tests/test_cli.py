"""Layer 3: every CLI runs end to end in a subprocess with a tiny budget."""

from __future__ import annotations

import csv
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, quad_env_command, require, run

from quad_env.bench.presets import PRESETS

pytestmark = pytest.mark.slow  # every test here runs a CLI in a subprocess


def test_evaluate_cli(tmp_path):
    out = tmp_path / "eval"
    proc = run("scripts/evaluate.py", "--controllers", "linear_error", "se3", "--scenarios", "nominal", "delay",
               "--eval-seeds", "1", "--jobs", "2", "--out", str(out))  # fmt: skip
    assert "| linear_error | nominal |" in proc.stdout
    assert (out / "summary.md").read_text().count("\n") == 2 + 4
    assert (out / "command.txt").exists() and (out / "rmse_by_scenario.png").exists()


def test_export_c_cli_writes_compiles_and_times_the_law(tmp_path):
    if shutil.which("cc") is None:
        pytest.skip("needs the system C compiler (cc)")
    out = tmp_path / "cf"
    proc = run("scripts/export_c.py", "--vehicle", "crazyflie", "--out", str(out), "--bench", "--design", "kalman")
    assert proc.stdout.count("without a warning") == 2 and '"vehicle": "crazyflie"' in proc.stdout
    assert {p.name for p in out.iterdir()} >= {"quad_law.c", "quad_law.h", "quad_vehicle.h", "libquad_law.so",
                                               "quad_kalman.c", "quad_kalman.h", "quad_design.h",
                                               "quad_design_tables.h", "libquad_kalman.so"}  # fmt: skip
    assert ".mass = 0.0319f," in (out / "quad_vehicle.h").read_text()
    assert "#define QK_NSTART 83" in (out / "quad_design.h").read_text()  # the Crazyflie's start gains
    assert '"ns_per_step": ' in proc.stdout and '"design": "kalman"' in proc.stdout


def test_export_c_writes_a_saved_agents_actor_for_its_vehicle(tmp_path):
    """``export-c --agents``: a residual trained (one rollout) on the Crazyflie gets quad_actor.h beside
    the Crazyflie's law row, as its env packs it (the base design's yaw gains); they compile
    together; naming another vehicle is a usage error."""
    if shutil.which("cc") is None:
        pytest.skip("needs the system C compiler (cc)")
    runs, out = tmp_path / "runs", tmp_path / "c"
    quad_env_command("train", "--kind", "residual", "--timesteps", "256", "--set", "ppo.n_envs=8",
                     "--set", "env.kwargs.vehicle=crazyflie", "--runs-dir", str(runs), "--no-progress",
                     "--checkpoint-freq", "0", "--eval-freq", "0")  # fmt: skip
    (zip_path,) = runs.glob("*/final_model.zip")
    run("scripts/export_c.py", "--agents", str(zip_path), "--out", str(out))
    assert ".mass = 0.0319f," in (out / "quad_vehicle.h").read_text()
    assert ".kp_yaw = 9.0f," in (out / "quad_vehicle.h").read_text()
    (out / "main.c").write_text('#include "quad_vehicle.h"\n#include "quad_actor.h"\nint main(void) {\n'
                                "  float o[QL_ACTOR_N_OBS] = {0}, a[3];\n  ql_actor(o, a);\n"
                                "  return a[0] == 0.0f && QL_VEHICLE.mass > 0.0f ? 0 : 1;\n}\n")  # fmt: skip
    cmd = ["cc", "-std=c11", "-Wall", "-Wextra", "-Werror", f"-I{out}", "-o", str(out / "m"), str(out / "main.c"),
           str(out / "quad_law.c"), "-lm"]  # fmt: skip
    build = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert build.returncode == 0 and not build.stderr.strip(), build.stderr
    subprocess.run([str(out / "m")], check=True)  # an odd actor: zero in, zero out
    bad = subprocess.run([sys.executable, str(ROOT / "scripts/export_c.py"), "--agents", str(zip_path), "--vehicle",
                          "hummingbird", "--out", str(out)], capture_output=True, text=True, check=False)  # fmt: skip
    assert bad.returncode == 2 and "trained on the crazyflie" in bad.stderr


def test_bench_speed_cli():
    proc = run("scripts/bench_speed.py", "--steps", "200", "--repeats", "1", "--vector", "1", "32",
               "--vector-budget", "2000")  # fmt: skip
    assert "bare mj_step" in proc.stdout and "env steps/s" in proc.stdout
    assert "| QuadVectorEnv | 32 |" in proc.stdout and "physics path 'native'" in proc.stdout


def test_measure_exactness_cli():
    proc = run("scripts/measure_exactness.py", "--sequences", "1")
    assert "| exact | filter | 5 |" in proc.stdout and "figure8" in proc.stdout


def test_benchmark_cli_tiny(tmp_path):
    out = tmp_path / "bench"
    proc = run("scripts/benchmark.py", "--timesteps", "2048", "--seeds", "1", "--eval-seeds", "1",
               "--scenarios", "nominal", "hard", "--runs-dir", str(tmp_path / "runs"), "--out", str(out),
               "--jobs", "2", "--crash-seeds", "2", "--envelope-axes", "delay")  # fmt: skip
    text = (out / "benchmark.md").read_text()
    assert "## Verdict" in text and "| ppo_residual | hard |" in text
    assert "fewer than 2 training seeds, so its CI is undefined" in text  # one seed: no better/worse claims
    assert "## `hard` over 2 evaluation seeds" in text and "| linear_error_observer_tuned | " in text
    assert "| `linear_error_observer_tuned` |" in text and "## Budgets" in text
    assert "## Envelope: breaking points" in text and "| controller | delay | score |" in text
    from agents.policy import kind_of

    with open(out / "training.csv") as f:  # each saved agent carries its kind; the folder is named by it
        rows = list(csv.DictReader(f))
    assert sorted(row["kind"] for row in rows) == ["direct_bootstrapped", "residual"]  # the quick preset's kinds
    for row in rows:
        assert kind_of(row["model"]) == row["kind"] and f"__{row['kind']}__0__" in row["model"]
    from quad_env.bench.cli import check_vehicle

    check_vehicle([rows[0]["model"]], "hummingbird")
    with pytest.raises(ValueError, match="trained on the hummingbird, this run is on the crazyflie"):
        check_vehicle([rows[0]["model"]], "crazyflie")
        assert int(row["timesteps"]) == 8192  # 2048 asked: one rollout of 32 steps x 256 envs, as stated
    for name in ("summary.csv", "episodes.csv", "training.csv", "commands.txt", "rmse_by_scenario.png",
                 "rmse_summary.png"):  # fmt: skip
        assert (out / name).exists(), name
    assert "wrote" in proc.stdout
    assert "timesteps, " in proc.stdout and "ETA" in proc.stdout  # each training run prints its progress
    (out / "rmse_summary.png").unlink()
    run("scripts/benchmark.py", "--replot", str(out))  # redrawn from episodes.csv alone
    assert (out / "rmse_summary.png").exists()
    gen = run("scripts/generalization.py", "--results", str(out), "--out", str(tmp_path / "gen"), "--eval-seeds", "1",
              "--jobs", "1", "--cells", "figure8:wind_constant_15.0", "circle:hard").stdout  # fmt: skip
    assert "| controller | figure8: wind_constant_15.0 | circle: hard |" in gen
    assert "| `ppo_residual` (1 seeds) |" in gen and "| `kalman_adaptive` |" in gen
    table = run("scripts/benchmark.py", "--table", str(out)).stdout
    assert "| controller | nominal | hard |" in table
    assert "| `ppo_residual` (1 seeds) |" in table and "| `ppo_direct_bootstrapped` (1 seeds) |" in table


def test_benchmark_trains_and_evaluates_on_ray(tmp_path):
    """--backend ray runs the training jobs (seeds x agent kinds) as Ray tasks too, on a local cluster."""
    require("ray")
    out = tmp_path / "bench"
    proc = run("scripts/benchmark.py", "--timesteps", "2048", "--seeds", "1", "--eval-seeds", "1",
               "--scenarios", "nominal", "--runs-dir", str(tmp_path / "runs"), "--out", str(out),
               "--jobs", "2", "--backend", "ray", "--no-envelope", "--kinds", "residual",
               "residual_general")  # fmt: skip
    assert proc.stdout.count("trained ") == 2  # the two agent kinds, as their Ray tasks finished
    assert "timesteps," in proc.stdout  # the runs' progress lines reach the driver's output
    text = (out / "benchmark.md").read_text()
    assert "| ppo_residual | nominal |" in text and "| ppo_residual_general | nominal |" in text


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
    args = [sys.executable, "scripts/benchmark.py", "--timesteps", "2048", "--seeds", "1", "--eval-seeds", "1",
            "--scenarios", "nominal", "--runs-dir", str(runs), "--out", str(out), "--jobs", "1",
            "--no-envelope"]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    deadline = time.time() + 300
    while not list((out / "cache").glob("train_*.pkl")) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(list((out / "cache").glob("train_*.pkl"))) == 1, "killed after exactly one finished run"
    assert not (out / "benchmark.md").exists() and not list(out.glob(".*.tmp"))  # nothing half-written
    second = run(*args[1:])
    assert second.stdout.count("reused training run") == 1 and second.stdout.count("trained ") == 1
    third = run(*args[1:])
    assert third.stdout.count("reused training run") == 2 and "trained " not in third.stdout
    n_jobs = len(PRESETS["quick"].designs) + 2  # baselines, agents (one per kind), one scenario
    assert f"reused {n_jobs} of {n_jobs} evaluation jobs" in third.stdout
    assert (out / "benchmark.md").read_text().count("| ppo_residual | nominal |") == 1


def test_guard_grid_cli_tiny():
    """scripts/guard_grid.py on two evaluation seeds prints the three grids and the without-tilt line."""
    out = run("scripts/guard_grid.py", "--hard-seeds", "2").stdout
    assert "| hand observer | 0 (" in out and "| fast hand observer |" in out
    assert "(2.0, 6.0, 60.0)" in out and "without the tilt guard: hand observer 0 (" in out
    assert "| controller | none | 0.9 | 0.95 | 1.0 |" in out and "| kalman_adaptive | " in out


def test_experiments_cli_tiny(tmp_path):
    """One tiny experiment end to end from a config file: train, evaluate, the summary row, the
    jsonl record (one evaluation seed of the nominal figure-8, 1024 timesteps: it flies or fails,
    and the record says which)."""
    import json

    proc = quad_env_command("experiments", "experiments/agents/direct-isotropic.yaml", "--timesteps", "1024",
               "--eval-seeds", "1", "--set", "ppo.n_envs=8", "--set", "ppo.batch_size=256",
               "--runs-dir", str(tmp_path))  # fmt: skip
    assert "| direct-isotropic ppo.n_envs=8 ppo.batch_size=256 | 1,024 |" in proc.stdout
    (row,) = [json.loads(x) for x in (tmp_path / "experiments" / "direct-isotropic.jsonl").read_text().splitlines()]
    cfg = yaml_load(Path(row["run_dir"]) / "config.yaml")
    assert (row["seed"], row["timesteps"], cfg["ppo"]["n_envs"], cfg["ppo"]["batch_size"]) == (0, 1024, 8, 256)
    assert len(row["rmse_cm"]) == 1 and row["scenarios"]["nominal"]["failed"] == int(row["failed"][0])
    listed = quad_env_command("experiments", "--list").stdout.split()
    assert "experiments/agents/direct-isotropic.yaml" in listed and len(listed) >= 50
    exe = Path(sys.executable).with_name("quad-env")  # from another folder: the checkout's recorded files
    elsewhere = subprocess.run([str(exe), "experiments", "--list"], cwd=tmp_path, capture_output=True, text=True)
    assert elsewhere.returncode == 0 and len(elsewhere.stdout.split()) == len(listed), elsewhere.stderr
    assert all(Path(p).is_file() for p in elsewhere.stdout.split())
    rerun = shlex.split((Path(row["run_dir"]) / "command.txt").read_text())
    assert rerun[:4] == ["quad-env", "train", "--config", "experiments/agents/direct-isotropic.yaml"]


def yaml_load(path: Path) -> dict:
    import yaml

    return yaml.safe_load(path.read_text())


def test_train_cli_trains_the_default_kind_and_its_command_reruns_it(tmp_path, kind="residual_general"):
    """``train --kind <k>`` with a tiny budget trains the registry kind, setting for setting, in a
    folder named by the kind; the budget is rounded up to whole rollouts and the output says so;
    ``command.txt`` is a command that, run as it stands, trains the same configuration again."""
    import yaml

    from agents.config import TrainConfig

    runs = tmp_path / "runs"
    proc = quad_env_command("train", "--kind", kind, "--timesteps", "1000", "--runs-dir", str(runs), "--no-progress",
                            "--checkpoint-freq", "0", "--eval-freq", "0")  # fmt: skip
    (run_dir,) = runs.iterdir()
    assert f"__{kind}__0__" in run_dir.name
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    want = TrainConfig.of(kind).to_dict()
    differ = {f"{s}.{k}" for s in want if s != "kind" for k in want[s] if saved[s][k] != want[s][k]}
    assert differ == {"ppo.n_timesteps", "run.runs_dir", "run.progress_bar", "run.eval_freq", "run.checkpoint_freq"}
    rollout = saved["ppo"]["n_steps"] * saved["ppo"]["n_envs"]
    assert saved["ppo"]["n_timesteps"] == rollout  # 1000 asked: one whole rollout
    assert "--timesteps 1,000: PPO trains whole rollouts" in proc.stdout and f"{rollout:,} timesteps" in proc.stdout
    assert want["ppo"]["n_timesteps"] >= PRESETS["full"].timesteps[kind]
    command = shlex.split((run_dir / "command.txt").read_text())
    assert command[:2] == ["quad-env", "train"]
    quad_env_command(*command[1:])
    second = next(d for d in runs.iterdir() if d != run_dir)
    assert yaml.safe_load((second / "config.yaml").read_text()) == saved


def test_a_saved_zip_loads_on_its_own_and_outputs_are_named_by_run(tmp_path):
    """A ``final_model.zip`` copied out of its run folder loads and flies the same; two agents of one
    kind get a video each, named by their runs, and no baseline nobody asked for."""
    import shutil

    import numpy as np

    from agents.policy import kind_of, load_policy

    runs = tmp_path / "runs"
    quad_env_command("train", "--kind", "direct", "--timesteps", "1", "--runs-dir", str(runs), "--no-progress",
                     "--checkpoint-freq", "0", "--eval-freq", "0", "--set", "ppo.n_envs=8")  # fmt: skip
    (a,) = runs.iterdir()
    b = shutil.copytree(a, runs / f"{a.name}-2")  # a second run of the same kind
    alone = tmp_path / "elsewhere" / "mine.zip"
    alone.parent.mkdir()
    alone.write_bytes((a / "final_model.zip").read_bytes())
    original, copied = load_policy(a / "final_model.zip"), load_policy(alone)
    obs = np.random.default_rng(0).normal(size=(4, 23)).astype(np.float32)
    assert np.array_equal(original.predict(obs)[0], copied.predict(obs)[0]) and kind_of(alone) == "direct"
    assert copied.name == "mine" and original.name == a.name
    videos = tmp_path / "videos"
    quad_env_command("record", "--agents", str(a / "final_model.zip"), str(b / "final_model.zip"), "--seconds", "0.1",
                     "--width", "64", "--height", "48", "--out", str(videos))  # fmt: skip
    assert sorted(p.name for p in videos.glob("*.mp4")) == sorted(f"{d.name}_nominal.mp4" for d in (a, b))
    out = tmp_path / "eval"
    quad_env_command("evaluate", "--agents", str(alone), "--scenarios", "nominal", "--eval-seeds", "1", "--no-plots",
                     "--out", str(out))  # fmt: skip
    assert [line.split(" | ")[0] for line in (out / "summary.md").read_text().splitlines()[2:]] == ["| mine"]


def test_a_missing_model_fails_at_once_naming_its_path(tmp_path):
    """``evaluate --agents`` of a path that is not there: exit 2 at argument parsing, the path in the
    message, no output folder and nothing evaluated first (an evaluation prints its rows on stdout)."""
    exe = Path(sys.executable).with_name("quad-env")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([str(exe), "evaluate", "--agents", "runs/nope/final_model.zip", "--out", str(tmp_path / "e")],
                          capture_output=True, text=True, cwd=ROOT, env=env)  # fmt: skip
    assert proc.returncode == 2 and "runs/nope/final_model.zip" in proc.stderr and not (tmp_path / "e").exists()
    assert proc.stdout == "" and "usage:" in proc.stderr


def test_envelope_cli_tiny_and_resumed(tmp_path):
    """scripts/envelope.py on two controllers and one axis: the tables, the plot, the CSV; a rerun
    with the same --out reuses every job from its cache."""
    out = tmp_path / "env"
    args = ("scripts/envelope.py", "--controllers", "linear_error", "pid", "--axes", "delay", "--eval-seeds", "1",
            "--refine", "1", "--jobs", "2", "--out", str(out))  # fmt: skip
    proc = run(*args)
    text = (out / "envelope.md").read_text()
    assert "## Breaking points" in text and "| linear_error |" in text and "| pid |" in text
    assert (out / "envelope_delay.png").stat().st_size > 1000 and "wrote" in proc.stdout
    rows = (out / "envelope.csv").read_text().splitlines()
    assert rows[0] == "controller,axis,magnitude,rmse_m,failed,seeds" and len(rows) > 2 * 6
    again = run(*args)
    assert "reused" in again.stdout and (out / "envelope.md").read_text() == text


#: What each README command gets appended in the test (argparse: a later flag wins), so that
#: it runs with a tiny budget; a script the README shows that is missing here fails the test.
TINY = {
    "train.py": ["--timesteps", "1024", "--no-progress"],
    "evaluate.py": ["--eval-seeds", "1", "--scenarios", "nominal", "--no-plots"],
    "record.py": ["--seconds", "0.2", "--width", "96", "--height", "72"],
    "envelope.py": ["--axes", "delay", "--eval-seeds", "1", "--refine", "0"],
    "benchmark.py": ["--timesteps", "1024", "--seeds", "1", "--eval-seeds", "1", "--scenarios", "nominal",
                     "--crash-seeds", "0", "--no-envelope", "--no-generalization", "--no-curves", "--kinds", "direct"],
    "experiments.py": ["--timesteps", "1024", "--eval-seeds", "1", "--set", "ppo.n_envs=8", "--seeds", "1"],
    "tune.py": ["--trials", "2", "--tune-seeds", "1", "--jobs", "1"],
    # the README's PPO line ends in its --hyperparams (the zoo's stand-in policy): these continue that list
    "rl_zoo3.ppo": ["n_envs:2", "n_steps:256", "batch_size:256", "-n", "512", "--eval-freq", "-1"],
    "rl_zoo3.sac": ["-n", "150", "--eval-freq", "-1", "--hyperparams", "learning_starts:100"],
}  # fmt: skip


def readme_commands() -> list[list[str]]:
    """The ``quad-env ...`` and ``python -m rl_zoo3.train ...`` commands of the README's bash blocks,
    split into arguments, each as (key, arguments): ``quad-env train X`` is ("train.py", ["train",
    "X"]), ``python -m rl_zoo3.train --algo sac ...`` ("rl_zoo3.sac", ["-m", "rl_zoo3.train", ...])."""
    import re
    import shlex

    from quad_env_scripts.cli import COMMANDS

    text = (ROOT / "README.md").read_text()
    out = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith("python -m rl_zoo3.train"):
                args = shlex.split(line)[1:]
                out.append((f"rl_zoo3.{args[args.index('--algo') + 1]}", args))
            elif line.startswith("quad-env "):
                args = shlex.split(line)[1:]
                out.append((COMMANDS[args[0]][0] + ".py", args))
    return out


def test_every_readme_command_runs_with_a_tiny_budget(tmp_path):
    """Each command the README shows, in order, with a tiny budget and outputs in a temporary
    folder (``quad-env`` ones through the installed console script); ``runs/<run>`` is the run the
    README's first training command made."""
    cmds = readme_commands()
    assert cmds and cmds[0][0] == "train.py"  # the training command comes first: the others use its run
    runs, run_dir = tmp_path / "runs", None
    for k, (name, cmd) in enumerate(cmds):
        assert name in TINY, f"README command {cmd} has no tiny budget in TINY"
        if run_dir is not None:
            cmd = [a.replace("runs/<run>", str(run_dir)) for a in cmd]
        assert not any("<" in a for a in cmd), cmd
        extra = ["--runs-dir", str(runs)] if name in ("train.py", "benchmark.py", "experiments.py") else []
        if name in ("evaluate.py", "record.py", "envelope.py", "benchmark.py", "tune.py"):
            extra += ["--out", str(tmp_path / f"out{k}")]
        if name == "tune.py":  # never the package's own tuned settings
            extra += ["--tuned-dir", str(tmp_path / f"tuned{k}")]
        if name.startswith("rl_zoo3."):
            require("rl_zoo3")
            extra += ["--log-folder", str(tmp_path / f"zoo{k}")]
        (run if cmd[0] == "-m" else quad_env_command)(*cmd, *TINY[name], *extra)
        if name == "train.py" and run_dir is None:
            run_dir = next(runs.iterdir())


def test_the_console_script_dispatches_every_command():
    """``quad-env`` lists every command with its summary; ``quad-env <command> --help`` is that
    module's own help; an unknown command exits 2 with the list."""
    from quad_env_scripts.cli import COMMANDS

    text = quad_env_command("--help").stdout
    for name, (module, summary) in COMMANDS.items():
        assert f"{name}" in text and summary in text and (ROOT / "scripts" / f"{module}.py").exists()
    assert {m for m, _ in COMMANDS.values()} == {p.stem for p in (ROOT / "scripts").glob("*.py")} - {"cli", "__init__"}
    assert "--eval-seeds" in quad_env_command("evaluate", "--help").stdout
    exe = Path(sys.executable).with_name("quad-env")
    proc = subprocess.run([str(exe), "no-such-command"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "unknown command" in proc.stderr


def test_a_wheel_carries_the_console_script_the_commands_and_no_experiments(tmp_path):
    """A non-editable install gets the CLI: the wheel holds the ``quad-env`` entry point, every
    command module (as quad_env_scripts), the hyperparameters and the tuned settings; the recorded
    experiments stay in the repository."""
    import zipfile

    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path), str(ROOT)], check=True, capture_output=True, timeout=600)  # fmt: skip
    (wheel,) = tmp_path.glob("quad_env-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    assert "quad-env = quad_env_scripts.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()
    for module in ("cli", "train", "benchmark", "evaluate", "record", "envelope"):
        assert f"quad_env_scripts/{module}.py" in names
    assert not [n for n in names if n.startswith(("experiments/", "agents/configs/"))]  # the archive stays out
    assert "agents/kinds/residual.yml" in names and "baselines/tuned/kalman_adaptive.json" in names
    assert {f"quad_env/flight/{name}" for name in ("quad_law.c", "quad_law.h", "bench_law.c")} <= set(names)


def test_the_readme_python_example_runs_and_prints_what_it_says():
    import re
    import subprocess

    code = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)[0]  # the example
    proc = subprocess.run([sys.executable, "-W", "ignore", "-c", code], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    error, reason = proc.stdout.split()
    assert 0.004 < float(error) < 0.02 and reason == "None"  # the README: about 0.01 m (0.0087), no failure
