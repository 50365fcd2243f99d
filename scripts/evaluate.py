"""Evaluate controllers on scenarios over the fixed evaluation seeds; write tables and plots.

    quad-env evaluate --controllers linear_error se3 --scenarios nominal payload hard
    quad-env evaluate --controllers linear_error --agents runs/<run>/final_model.zip
    quad-env evaluate --scenarios suite --eval-seeds 10 --jobs 2 --backend process

Writes <out>/summary.md, summary.csv, episodes.csv, episodes.npz, trajectories_*.png,
errors_*.png, rmse_by_scenario.png and command.txt.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from quad_env.bench.cli import parser
from quad_env.bench.evaluation import eval_seeds
from quad_env.bench.jobs import Job, PolicySpec, controller_spec, run_jobs
from quad_env.bench.reports import to_markdown, write_results
from quad_env.scenarios import SCENARIOS, SUITES, expand_scenarios


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = parser(__doc__)
    ap.add_argument("--controllers", nargs="*", default=["linear_error", "linear_error_in_loop", "se3", "pid"],
                    help="baseline names (baselines.CONTROLLERS)")  # fmt: skip
    ap.add_argument("--agents", nargs="*", default=[], metavar="ZIP", help="saved agents (final_model.zip)")
    names = ", ".join(sorted(SCENARIOS))
    ap.add_argument("--scenarios", nargs="+", default=["nominal", "payload", "wind_constant_8.5", "hard"],
                    help=f"scenarios or suites ({', '.join(SUITES)}; 'suite' = full); all: {names}")  # fmt: skip
    ap.add_argument("--env-id", default="quad_env/Track-v2", help="env id")
    ap.add_argument("--eval-seeds", type=int, default=5, help="evaluation seeds per scenario")
    ap.add_argument("--warmup", type=float, default=3.0, help="seconds excluded from the RMSE")
    ap.add_argument("--backend", choices=["process", "serial", "ray"], default="process", help="where the jobs run")
    ap.add_argument("--jobs", type=int, default=None, help="parallel jobs (default: the machine's cores)")
    ap.add_argument("--out", default="results/eval", help="output directory")
    ap.add_argument("--no-plots", action="store_true", help="tables and files only")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    scenarios = expand_scenarios(args.scenarios)
    for s in scenarios:
        if s not in SCENARIOS and "+" not in s:
            raise SystemExit(f"unknown scenario {s!r}")
    specs = [controller_spec(name) for name in args.controllers]
    for path in args.agents:
        label = Path(path).parent.name or Path(path).stem
        specs.append(PolicySpec(label, "agents.policy:load_policy", (("path", str(path)),)))
    seeds = tuple(eval_seeds(args.eval_seeds))
    jobs = [Job(spec, s, seeds, args.env_id, (), args.warmup) for spec in specs for s in scenarios]
    records = run_jobs(jobs, backend=args.backend, workers=args.jobs)
    rows = write_results(records, args.out, plots=not args.no_plots)
    Path(args.out, "command.txt").write_text(shlex.join([sys.executable, *sys.argv]) + "\n")
    print(to_markdown(rows))
    print(f"wrote {args.out}/")


if __name__ == "__main__":
    main()
