"""Tune hand designs by one protocol (Optuna's TPE on the agents' training distribution).

    quad-env tune                                          # every tunable design, into results/tune/tuned/
    quad-env tune --controllers pid --trials 128 --tune-seeds 20 --jobs 2
    quad-env tune --controllers se3 --trials 4 --tune-seeds 2 --out /tmp/tune   # a smoke run
    quad-env tune --tuned-dir baselines/tuned              # a study the tuned ids then load
    quad-env tune --summary                                # the shipped studies as a table (docs/tuning.md)
    quad-env tune --vehicle crazyflie --tuned-dir baselines/tuned   # the Crazyflie's settings

Each design's study writes ``<tuned-dir>/<id>.json`` (the parameters, the objective, the budget in
trials, env steps and wall time, and this command; ``<out>/tuned/`` by default, so a study never
overwrites the shipped settings unless told to; ``<tuned-dir>/<vehicle>/<id>.json`` on a vehicle
other than the Hummingbird) and ``<out>/<id>/trials.csv`` (every trial). The controller ids load
``baselines/tuned/`` for the vehicle they fly (what ``make_controller`` reads). The protocol
(distribution, seeds, objective, budget): ``quad_env/bench/tuning.py``.
"""

from __future__ import annotations

import os
from pathlib import Path

from baselines.tuning import REFERENCE, SPACES, TUNED_DIR
from quad_env.bench.cli import add_shared, command_line, parser
from quad_env.bench.tuning import EPISODES, SCREEN_EPISODES, TRIALS, run_studies, summary
from quad_env.params import VEHICLES


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--controllers", nargs="+", default=list(SPACES), choices=list(SPACES), metavar="NAME",
                    help="tuned controller ids")  # fmt: skip
    ap.add_argument("--trials", type=int, default=TRIALS, help="trials per design")
    ap.add_argument("--tune-seeds", type=int, default=EPISODES,
                    help=f"tuning episodes per trial (env seeds 500,000 + i; the screen adds its "
                         f"{SCREEN_EPISODES})")  # fmt: skip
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
    ap.add_argument("--vehicle", default=REFERENCE, choices=sorted(VEHICLES),
                    help="the vehicle the designs assume and are tuned on (docs/vehicles.md)")  # fmt: skip
    args = ap.parse_args(argv)
    if args.summary:
        print(summary(args.controllers, args.tuned_dir or str(TUNED_DIR), args.vehicle))
        return
    jobs = args.jobs or os.cpu_count() or 1
    if args.trials < 1 or args.tune_seeds < 1 or jobs < 1:
        ap.error("--trials, --tune-seeds and --jobs must be >= 1")
    run_studies(args.controllers, args.trials, args.tune_seeds, jobs, args.backend, args.sampler_seed,
                not args.no_screen, args.tuned_dir or Path(args.out) / "tuned", args.out,
                command_line("tune", argv), args.vehicle)  # fmt: skip


if __name__ == "__main__":
    main()
