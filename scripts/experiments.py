"""Train and evaluate a recorded configuration: several training seeds, one table row.

    quad-env experiments experiments/agents/direct-odd.yaml --seeds 5 --jobs 2
    quad-env experiments experiments/agents/residual-linear.yaml --timesteps 3000000 --set ppo.learning_rate=1e-3
    quad-env experiments --list
    quad-env experiments --table        # what each recorded configuration measured (docs/agents.md)

A configuration is a :class:`agents.config.TrainConfig` in a YAML file: an agent kind and the
settings it changes, and for a recorded one (``experiments/agents/`` of the repository) the
``result`` row of what it measured (agents.records); ``train --config FILE`` trains the same.
``--set key=value`` changes one more thing (YAML value; ``ppo.`` and ``env_kwargs.`` reach into
those mappings). Each training seed is evaluated on the fixed evaluation seeds -- direct agents
on the nominal figure-8, residual ones on the headline suite, unless ``--scenarios`` says otherwise -- and appended to
``<runs-dir>/experiments/<name>.jsonl``; the row printed at the end is the one the docs record.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from pathlib import Path

import numpy as np

from agents.config import TrainConfig, apply_override, check, resolve
from agents.policy import load_policy
from agents.train import train
from quad_env.bench.cli import add_shared, check_positive, parser
from quad_env.bench.evaluation import evaluate
from quad_env.bench.stats import mean_ci95

#: The recorded configurations: a folder of the repository (not installed): under the current
#: folder, else beside this checkout's scripts/ (an editable install), so --list works anywhere.
EXPERIMENTS = next((d for d in (Path("experiments") / "agents",
                                Path(__file__).resolve().parents[1] / "experiments" / "agents") if d.is_dir()),
                   Path("experiments") / "agents")  # fmt: skip
#: Evaluation scenarios per mode (``--scenarios`` overrides).
EVAL_SCENARIOS = {"direct": ("nominal",), "residual": ("headline",)}


def _train_and_evaluate(cfg: dict, seed: int, out: str, name: str, scenarios: list[str], episodes: int,
                        sets: list[str], argv: list[str]) -> dict:  # fmt: skip
    """One training seed of an experiment and its evaluation (a process-pool job)."""
    config = TrainConfig.from_dict(cfg, seed=seed, runs_dir=out)
    t0 = time.perf_counter()
    run_dir = train(config, command=[*argv, "--seed", str(seed), "--runs-dir", out])
    wall = time.perf_counter() - t0
    policy = load_policy(run_dir / "final_model.zip")
    recs = evaluate(policy, name, scenarios, episodes, config.env_id, config.env_kwargs)
    per = {sc: [r for r in recs if r.scenario == sc] for sc in scenarios}
    return {"experiment": name, "seed": seed, "timesteps": config.total_timesteps, "wall_s": round(wall, 1),
            "rmse_cm": [round(100 * r.rmse, 2) for r in per[scenarios[0]]],
            "failed": [bool(r.failed) for r in per[scenarios[0]]],
            "reasons": [r.termination_reason for r in per[scenarios[0]]],
            "scenarios": {sc: {"rmse_cm": [round(100 * r.rmse, 2) for r in rr], "failed": sum(r.failed for r in rr)}
                          for sc, rr in per.items()},
            "run_dir": str(run_dir), "sets": sets}  # fmt: skip


def run(path: str | Path, seeds: int = 1, timesteps: int | None = None, sets: tuple[str, ...] = (),
        episodes: int = 10, runs_dir: str = "runs", first_seed: int = 0, scenarios: list[str] | None = None,
        jobs: int = 1) -> dict:  # fmt: skip
    """Train ``seeds`` agents (seeds ``first_seed``, ...) of the configuration in ``path`` and
    evaluate each (``jobs`` at a time, in worker processes when > 1); returns the summary row."""
    from concurrent.futures import ProcessPoolExecutor

    from quad_env.bench.presets import expand_scenarios
    from quad_env.scenarios import make_scenario

    name = Path(path).stem
    cfg = TrainConfig.from_file(path).to_dict()
    if timesteps:
        cfg["total_timesteps"] = timesteps
    for s in sets:
        apply_override(cfg, s)
    config = resolve(TrainConfig.from_dict(cfg))  # every setting checked before any run starts
    check(config)
    cfg = config.to_dict()
    scenarios = expand_scenarios(scenarios or EVAL_SCENARIOS[config.mode])
    for sc in scenarios:
        make_scenario(sc)
    out = Path(runs_dir) / "experiments"
    out.mkdir(parents=True, exist_ok=True)
    argv = [
        "quad-env",
        "train",
        "--config",
        str(path),
        *(["--timesteps", str(timesteps)] if timesteps else []),
        *(x for s in sets for x in ("--set", s)),
    ]
    seed_list = list(range(first_seed, first_seed + seeds))
    rows = []
    with ProcessPoolExecutor(jobs) if jobs > 1 else contextlib.nullcontext() as pool:
        n = len(seed_list)
        common = ([cfg] * n, seed_list, [str(out)] * n, [name] * n, [scenarios] * n, [episodes] * n,
                  [list(sets)] * n, [argv] * n)  # fmt: skip
        results = pool.map(_train_and_evaluate, *common) if pool else map(_train_and_evaluate, *common)
        for row in results:
            print(json.dumps(row), flush=True)
            with open(out / f"{name}.jsonl", "a") as f:
                f.write(json.dumps(row) + "\n")
            rows.append(row)
    wall = np.mean([r["wall_s"] for r in rows])
    cells = []
    for sc in scenarios:
        m, ci = mean_ci95([float(np.mean(r["scenarios"][sc]["rmse_cm"])) for r in rows])
        fails = sum(r["scenarios"][sc]["failed"] for r in rows)
        ci_text = f" ± {ci:.1f}" if np.isfinite(ci) else ""
        cells.append(f"{sc} {m:.1f}{ci_text} cm" + (f" ({fails}/{episodes * seeds} failed)" if fails else ""))
    summary = (f"| {name} {' '.join(sets)} | {cfg['total_timesteps']:,} | {wall:.0f} s | {'; '.join(cells)} "
               f"({seeds} seeds) |")  # fmt: skip
    print(summary)
    return {"summary": summary, "rows": rows}


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("config", nargs="?", help=f"a configuration file ({EXPERIMENTS}/*.yaml)")
    ap.add_argument("--list", action="store_true", help="list the recorded configurations and exit")
    ap.add_argument("--table", action="store_true", help="print the recorded configurations' results and exit")
    ap.add_argument("--seeds", type=int, default=1, help="training seeds")
    ap.add_argument("--first-seed", type=int, default=0, help="training seed of the first run")
    ap.add_argument("--timesteps", type=int, default=None, help="PPO timesteps (default: the file's)")
    add_shared(ap, "--eval-seeds", "--jobs", "--runs-dir")
    ap.add_argument(
        "--scenarios",
        nargs="+",
        default=None,
        help="evaluation scenarios or suites (default: nominal for direct, headline for residual)",
    )
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="one more override (YAML value)")
    args = ap.parse_args(argv)
    if args.list or args.table or not args.config:
        if not EXPERIMENTS.is_dir():
            ap.error(f"no {EXPERIMENTS}/ here: the recorded configurations are a folder of the repository's root")
        from agents.records import experiment_table

        files = sorted(EXPERIMENTS.glob("*.yaml"))
        print(experiment_table(files) if args.table else "\n".join(map(str, files)))
        return
    check_positive(ap, seeds=args.seeds, eval_seeds=args.eval_seeds, jobs=args.jobs, timesteps=args.timesteps)
    if not Path(args.config).is_file():
        ap.error(f"no configuration file {args.config}")
    try:
        TrainConfig.from_file(args.config)
    except (TypeError, ValueError, KeyError) as e:
        ap.error(f"{args.config}: {e}")
    jobs = min(args.jobs or os.cpu_count() or 1, args.seeds)  # training seeds at a time
    run(args.config, args.seeds, args.timesteps, tuple(args.set), args.eval_seeds, args.runs_dir, args.first_seed,
        args.scenarios, jobs)  # fmt: skip


if __name__ == "__main__":
    main()
