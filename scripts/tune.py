"""Tune hand designs by one protocol (Optuna's TPE on the agents' training distribution).

    quad-env tune                                          # every tunable design, into results/tune/tuned/
    quad-env tune --controllers pid --trials 148 --tune-seeds 20 --jobs 2
    quad-env tune --controllers se3 --trials 4 --tune-seeds 2 --out /tmp/tune   # a smoke run
    quad-env tune --tuned-dir baselines/tuned              # a study the tuned ids then load
    quad-env tune --summary                                # the shipped studies as a table (docs/tuning.md)

Each design's study writes ``<tuned-dir>/<id>.json`` (the parameters, the objective, the budget in
trials, env steps and wall time, and this command; ``<out>/tuned/`` by default, so a study never
overwrites the shipped settings unless told to) and ``<out>/<id>/trials.csv`` (every trial). The
controller ids load ``baselines/tuned/`` (what ``make_controller`` reads). The protocol
(distribution, seeds, objective, budget): ``quad_env/bench/tuning.py``.
"""

from __future__ import annotations

import csv
import os
import shlex
import sys
from pathlib import Path

from baselines.tuning import SPACES, TUNED_DIR, load
from quad_env.bench.cli import add_shared, parser
from quad_env.bench.tuning import EPISODES, TRIALS, TrialResult, study, write


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--controllers", nargs="+", default=list(SPACES), choices=list(SPACES), metavar="NAME",
                    help="tuned controller ids")  # fmt: skip
    ap.add_argument("--trials", type=int, default=TRIALS, help="trials per design")
    ap.add_argument(
        "--tune-seeds",
        type=int,
        default=EPISODES,
        help="tuning episodes per trial (env seeds 500,000 + i; the screen adds its 7)",
    )
    ap.add_argument("--sampler-seed", type=int, default=0, help="the TPE sampler's seed")
    add_shared(ap, "--jobs", "--backend")
    ap.add_argument("--tuned-dir", default=None,
                    help=f"where the tuned-setting files go (default: OUT/tuned, leaving the shipped ones alone; "
                         f"{TUNED_DIR} is the package's own, which the tuned ids load: a study written there "
                         "changes their defaults); --summary reads the package's unless given")  # fmt: skip
    ap.add_argument("--out", default="results/tune", help="directory of the per-trial tables")
    ap.add_argument("--no-screen", action="store_true",
                    help="leave the robustness screen out (what the table alone picks: docs/tuning.md)")  # fmt: skip
    ap.add_argument("--summary", action="store_true", help="only print the stored studies of --tuned-dir as a table")
    args = ap.parse_args(argv)
    if args.summary:
        print(summary(args.controllers, args.tuned_dir or str(TUNED_DIR)))
        return
    args.jobs = args.jobs or os.cpu_count() or 1
    if args.trials < 1 or args.tune_seeds < 1 or args.jobs < 1:
        ap.error("--trials, --tune-seeds and --jobs must be >= 1")
    words = ["quad-env", "tune", *(argv if argv is not None else sys.argv[1:])]
    command = shlex.join(words)
    for name in args.controllers:

        def progress(number: int, params: dict, res: TrialResult, name: str = name) -> None:
            if number % 10 == 0 or number == args.trials - 1:
                print(f"{name}: trial {number + 1}/{args.trials} {100 * res.rmse:.2f} cm ({res.failures} failed; "
                      f"screen failed: {' '.join(res.stress_failed) or 'none'})", flush=True)  # fmt: skip

        result = study(name, args.trials, args.tune_seeds, args.jobs, args.backend, args.sampler_seed, progress,
                       not args.no_screen)  # fmt: skip
        record = result.record(command, args.tune_seeds, args.jobs, args.backend, args.sampler_seed, not args.no_screen)
        path = write(result, record, args.tuned_dir or Path(args.out) / "tuned")
        out = Path(args.out) / name
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "trials.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(result.trials[0]))
            w.writeheader()
            w.writerows(result.trials)
        print(f"{name}: objective {100 * result.objective:.2f} cm (RMSE {100 * result.best.rmse:.2f} cm, screen "
              f"failed: {' '.join(result.best.stress_failed) or 'none'}; hand setting "
              f"{100 * result.start_objective:.2f} cm) in {result.wall_s:.0f} s, {result.env_steps:,} env steps; "
              f"{result.params} -> {path}")  # fmt: skip


def summary(names: list[str], directory: str) -> str:
    """Markdown: per tuned design its objective at the hand setting and tuned, the budget, the
    parameters (hand -> tuned)."""
    lines = ["| design | objective, hand setting [cm] | objective, tuned [cm] | RMSE, tuned [cm] | screen failed | "
             "trials x episodes | env steps | wall [s] | parameters (hand -> tuned) |",
             "|---|---:|---:|---:|---|---:|---:|---:|---|"]  # fmt: skip
    for name in names:
        r, sp = load(name, directory), SPACES[name]
        b = r["budget"]
        params = ", ".join(f"{k} {sp.start[k]:.4g} -> {v:.4g}" for k, v in r["params"].items())
        lines.append(f"| `{name}` (`{r['base']}`) | {r['start_objective_cm']:.2f} | {r['objective_cm']:.2f} | "
                     f"{r['rmse_cm']:.2f} | {' '.join(r['stress_failed']) or 'none'} | {b['trials']} x "
                     f"{b['episodes_per_trial']} | {b['env_steps']:,} | {b['wall_s']:.0f} | {params} |")  # fmt: skip
    return "\n".join(lines)


if __name__ == "__main__":
    main()
