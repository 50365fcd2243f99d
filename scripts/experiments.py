"""Train and evaluate a recorded configuration: several training seeds, one table row.

    quad-env experiments experiments/agents/direct-odd.yaml --seeds 5 --jobs 2
    quad-env experiments experiments/agents/residual-linear.yaml --timesteps 3000000 --set ppo.learning_rate=1e-3
    quad-env experiments --list
    quad-env experiments --table        # what each recorded configuration measured (docs/agents.md)

A configuration file is an agent kind and the keys it changes (agents/config.py), and for a
recorded one (``experiments/agents/`` of the repository) the ``result`` row of what it measured;
``train --config FILE`` trains the same. Each seed's evaluation is appended to
``<runs-dir>/experiments/<name>.jsonl``; the row printed at the end is the one the docs record.
"""

from __future__ import annotations

import os

from agents.command import configure
from agents.experiment import recorded_folder, run
from quad_env.bench.cli import add_shared, check_positive, check_scenarios, parser


def main(argv: list[str] | None = None) -> None:
    folder = recorded_folder(__file__)
    ap = parser(__doc__)
    ap.add_argument("config", nargs="?", help=f"a configuration file ({folder}/*.yaml)")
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
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="change one more key (a YAML value, e.g. ppo.gamma=0.995); may be repeated")  # fmt: skip
    args = ap.parse_args(argv)
    if args.list or args.table or not args.config:
        if not folder.is_dir():
            ap.error(f"no {folder}/ here: the recorded configurations are a folder of the repository's root")
        from agents.records import experiment_table

        files = sorted(folder.glob("*.yaml"))
        print(experiment_table(files) if args.table else "\n".join(map(str, files)))
        return
    check_positive(ap, seeds=args.seeds, eval_seeds=args.eval_seeds, jobs=args.jobs, timesteps=args.timesteps)
    if args.scenarios:
        check_scenarios(ap, args.scenarios)
    jobs = min(args.jobs or os.cpu_count() or 1, args.seeds)  # training seeds at a time
    try:
        configure(config=args.config, flags={"timesteps": args.timesteps}, sets=args.set)
    except (TypeError, ValueError, KeyError) as e:
        ap.error(f"{args.config}: {e}")
    run(args.config, args.seeds, args.timesteps, tuple(args.set), args.eval_seeds, args.runs_dir, args.first_seed,
        args.scenarios, jobs)  # fmt: skip


if __name__ == "__main__":
    main()
