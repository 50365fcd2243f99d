"""A recorded configuration trained over several seeds and evaluated, one table row
(``quad-env experiments``). Each training seed is evaluated on the fixed evaluation seeds -- direct
agents on the nominal figure-8, residual ones on the headline suite, unless the caller says
otherwise -- and appended to ``<runs-dir>/experiments/<name>.jsonl``."""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import TrainConfig

#: Evaluation scenarios per mode (the caller's ``scenarios`` override them).
EVAL_SCENARIOS = {"direct": ("nominal",), "residual": ("headline",)}


def recorded_folder(script: str | Path) -> Path:
    """The recorded configurations (``experiments/agents/``, a folder of the repository, not
    installed): under the current folder, else beside the checkout of ``script`` (an editable
    install), so a listing works from anywhere in the checkout."""
    here = Path("experiments") / "agents"
    beside = Path(script).resolve().parents[1] / "experiments" / "agents"
    return next((d for d in (here, beside) if d.is_dir()), here)


def _train_and_evaluate(cfg: dict, seed: int, out: str, name: str, scenarios: list[str], episodes: int,
                        sets: list[str], argv: list[str]) -> dict:  # fmt: skip
    """One training seed of an experiment and its evaluation (a process-pool job)."""
    from agents.policy import load_policy
    from agents.train import train
    from quad_env.bench.evaluation import evaluate

    cfg = {**cfg, "run": {**cfg["run"], "seed": seed, "runs_dir": out}}
    config = TrainConfig.from_dict(cfg)
    t0 = time.perf_counter()
    run_dir = train(config, command=[*argv, "--seed", str(seed), "--runs-dir", out])
    wall = time.perf_counter() - t0
    recs = evaluate(load_policy(run_dir / "final_model.zip"), name, scenarios, episodes, config.env.id,
                    config.env.kwargs)  # fmt: skip
    per = {sc: [r for r in recs if r.scenario == sc] for sc in scenarios}
    return {"experiment": name, "seed": seed, "timesteps": config.total_timesteps, "wall_s": round(wall, 1),
            "rmse_cm": [round(100 * r.rmse, 2) for r in per[scenarios[0]]],
            "failed": [bool(r.failed) for r in per[scenarios[0]]],
            "reasons": [r.termination_reason for r in per[scenarios[0]]],
            "scenarios": {sc: {"rmse_cm": [round(100 * r.rmse, 2) for r in rr], "failed": sum(r.failed for r in rr)}
                          for sc, rr in per.items()},
            "run_dir": str(run_dir), "sets": sets}  # fmt: skip


def run(path: str | Path, seeds: int = 1, timesteps: int | None = None, sets: Sequence[str] = (),
        episodes: int = 10, runs_dir: str = "runs", first_seed: int = 0, scenarios: Sequence[str] | None = None,
        jobs: int = 1) -> dict[str, Any]:  # fmt: skip
    """Train ``seeds`` agents (seeds ``first_seed``, ...) of the configuration in ``path`` and
    evaluate each (``jobs`` at a time, in worker processes when > 1); returns the summary row."""
    from concurrent.futures import ProcessPoolExecutor

    from agents.command import configure
    from quad_env.bench.presets import expand_scenarios
    from quad_env.scenarios import make_scenario

    name = Path(path).stem
    config = configure(config=str(path), flags={"timesteps": timesteps}, sets=sets)  # all checked before any run
    cfg = config.to_dict()
    scenarios = expand_scenarios(scenarios or EVAL_SCENARIOS[config.mode])
    for sc in scenarios:
        make_scenario(sc)
    out = Path(runs_dir) / "experiments"
    out.mkdir(parents=True, exist_ok=True)
    argv = ["quad-env", "train", "--config", str(path), *(["--timesteps", str(timesteps)] if timesteps else []),
            *(x for s in sets for x in ("--set", s))]  # fmt: skip
    seed_list = list(range(first_seed, first_seed + seeds))
    n, rows = len(seed_list), []
    common = ([cfg] * n, seed_list, [str(out)] * n, [name] * n, [scenarios] * n, [episodes] * n, [list(sets)] * n,
              [argv] * n)  # fmt: skip
    with ProcessPoolExecutor(jobs) if jobs > 1 else contextlib.nullcontext() as pool:
        for row in pool.map(_train_and_evaluate, *common) if pool else map(_train_and_evaluate, *common):
            print(json.dumps(row), flush=True)
            with open(out / f"{name}.jsonl", "a") as f:
                f.write(json.dumps(row) + "\n")
            rows.append(row)
    summary = summary_row(name, sets, config.total_timesteps, rows, scenarios, episodes)
    print(summary)
    return {"summary": summary, "rows": rows}


def summary_row(name: str, sets: Sequence[str], timesteps: int, rows: Sequence[dict], scenarios: Sequence[str],
                episodes: int) -> str:  # fmt: skip
    """The experiment's markdown row: per scenario the mean over seeds with its 95 % CI, failures."""
    from quad_env.bench.stats import mean_ci95

    cells = []
    for sc in scenarios:
        m, ci = mean_ci95([float(np.mean(r["scenarios"][sc]["rmse_cm"])) for r in rows])
        fails = sum(r["scenarios"][sc]["failed"] for r in rows)
        ci_text = f" ± {ci:.1f}" if np.isfinite(ci) else ""
        cells.append(f"{sc} {m:.1f}{ci_text} cm" + (f" ({fails}/{episodes * len(rows)} failed)" if fails else ""))
    wall = np.mean([r["wall_s"] for r in rows])
    return f"| {name} {' '.join(sets)} | {timesteps:,} | {wall:.0f} s | {'; '.join(cells)} ({len(rows)} seeds) |"
