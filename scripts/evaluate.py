"""Evaluate controllers on scenarios over the fixed evaluation seeds; write tables and plots.

    quad-env evaluate --controllers linear_error se3 --scenarios nominal payload hard
    quad-env evaluate --controllers linear_error --agents runs/<run>/final_model.zip
    quad-env evaluate --scenarios suite --eval-seeds 10 --jobs 2 --backend process
    quad-env evaluate --controllers kalman indi --scenarios quick --vehicle crazyflie
    quad-env evaluate --controllers indi pid --scenarios quick --vehicle crazyflie --tuned-on hummingbird
    quad-env evaluate --controllers kalman pid --vehicle crazyflie --reference crazyswarm_figure8
    quad-env evaluate --agents runs/<run>/final_model.zip --vehicle crazyflie --transfer

Without ``--controllers`` the default baselines run, unless ``--agents`` is given: then only the
agents (``--controllers`` names the baselines to add). ``--tuned-on`` flies the tuned designs at
the setting tuned on another vehicle (rows ``<name>@<vehicle>``: the transfer table), ``--transfer``
the agents on ``--vehicle`` whatever they trained on (``<run>@<vehicle>``). Every name
and path is checked before any job starts. Writes <out>/summary.md, summary.csv, episodes.csv,
episodes.npz, trajectories_*.png, errors_*.png, rmse_by_scenario.png and command.txt.
"""

from __future__ import annotations

from pathlib import Path

from quad_env.bench import cli
from quad_env.bench.evaluation import eval_seeds
from quad_env.bench.jobs import Job, named_specs, run_jobs
from quad_env.bench.presets import SUITES
from quad_env.bench.reports import write_results
from quad_env.bench.tables import summary_table
from quad_env.params import VEHICLES
from quad_env.references import REFERENCES

#: The baselines evaluated when neither --controllers nor --agents is given.
DEFAULT_CONTROLLERS = ("linear_error", "linear_error_in_loop", "kalman_adaptive", "se3", "pid")


def main(argv: list[str] | None = None) -> None:
    ap = cli.parser(__doc__)
    ap.add_argument("--controllers", nargs="*", default=None, metavar="NAME",
                    help=f"baselines (baselines.CONTROLLERS; default: {' '.join(DEFAULT_CONTROLLERS)} without "
                         "--agents, none with them)")  # fmt: skip
    ap.add_argument("--scenarios", nargs="+", default=["nominal", "payload", "wind_constant_8.5", "hard"],
                    help=f"scenarios or suites ({', '.join(SUITES)}; 'suite' = full; quad_env.scenarios)")  # fmt: skip
    ap.add_argument("--env-id", default="quad_env/Track-v2", help="env id")
    ap.add_argument("--reference", default=None, choices=sorted(REFERENCES),
                    help="the reference flown (default: the env's, the figure-8)")  # fmt: skip
    ap.add_argument("--warmup", type=float, default=3.0, help="seconds excluded from the RMSE")
    ap.add_argument(
        "--vehicle",
        default="hummingbird",
        choices=sorted(VEHICLES),
        help="the vehicle the baselines assume and fly, and the agents were trained on (docs/vehicles.md)",
    )
    ap.add_argument(
        "--tuned-on",
        default=None,
        choices=sorted(VEHICLES),
        help="the tuned designs at the setting tuned on this vehicle (default: --vehicle's)",
    )
    ap.add_argument("--transfer", action="store_true",
                    help="fly the agents on --vehicle whatever they trained on (their base design rebuilt for it; "
                         "rows <run>@<trained vehicle>)")  # fmt: skip
    cli.add_shared(ap, "--agents", "--eval-seeds", "--backend", "--jobs")
    ap.add_argument("--out", default="results/eval", help="output directory")
    ap.add_argument("--no-plots", action="store_true", help="tables and files only")
    args = ap.parse_args(argv)
    agents, length = cli.check_agents(ap, args.agents), cli.episode_seconds(ap, args.env_id)
    if not 0.0 <= args.warmup < length:
        ap.error(f"--warmup must be in [0, {length:g}) s (an episode of {args.env_id}), got {args.warmup:g}")
    controllers = ([] if agents else list(DEFAULT_CONTROLLERS)) if args.controllers is None else args.controllers
    cli.check_positive(ap, eval_seeds=args.eval_seeds, jobs=args.jobs)
    scenarios = cli.check_scenarios(ap, args.scenarios, args.vehicle)
    cli.check_controllers(ap, controllers, args.vehicle, args.tuned_on)
    if not controllers and not agents:
        ap.error("nothing to evaluate: give --controllers or --agents")
    try:
        if not args.transfer:
            cli.check_vehicle(agents, args.vehicle)
    except ValueError as e:
        ap.error(str(e))
    print(f"evaluating {' '.join(controllers + agents)} on {' '.join(scenarios)}", flush=True)
    seeds = tuple(eval_seeds(args.eval_seeds))
    specs = named_specs(controllers, agents, args.vehicle, args.tuned_on, args.transfer)
    extra = () if args.reference is None else (("reference", args.reference),)
    jobs = [Job(spec, s, seeds, args.env_id, extra, args.warmup) for spec in specs for s in scenarios]
    rows = write_results(run_jobs(jobs, backend=args.backend, workers=args.jobs), args.out, plots=not args.no_plots)
    Path(args.out, "command.txt").write_text(cli.command_line("evaluate", argv) + "\n")
    print(summary_table(rows))
    print(f"wrote {args.out}/")


if __name__ == "__main__":
    main()
