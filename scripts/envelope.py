"""Sweep each disturbance to where each controller breaks: the robustness envelope.

    quad-env envelope                                   # every baseline, every axis
    quad-env envelope --controllers linear_error pid --axes speed rotor_lag --eval-seeds 3
    quad-env envelope --agents runs/<run>/final_model.zip --controllers se3
    quad-env envelope --controllers kalman pid --vehicle crazyflie --eval-seeds 3
    quad-env envelope --compare results/envelope_hb results/envelope_cf --labels hummingbird crazyflie

Writes <out>/envelope.md (breaking points, RMSE at fixed magnitudes, the plots), envelope.csv (every
evaluated point), envelope_<axis>.png and command.txt. Finished jobs are cached under <out>/cache:
rerunning with the same --out after a kill evaluates only what is missing. The axes and how the
breaking point is found: quad_env/bench/envelope.py. ``--vehicle``: the baselines assume and fly that
vehicle (the agents must have been trained on it); the axes are in its relative units
(docs/vehicles.md), a magnitude it cannot fly at all counted as failed. ``--compare DIR DIR``
puts finished runs (their envelope.csv) on one report and one plot per axis, each controller
labelled by its run (``--labels``, default the folders' names): two vehicles' envelopes side by side.
"""

from __future__ import annotations

from pathlib import Path

from baselines import CONTROLLERS
from quad_env.bench.cli import (
    add_shared,
    check_agents,
    check_controllers,
    check_positive,
    check_vehicle,
    command_line,
    parser,
)
from quad_env.bench.envelope import AXES, compare, report, sweep
from quad_env.bench.jobs import named_specs
from quad_env.params import VEHICLES


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--controllers", nargs="*", default=None, metavar="NAME",
                    help="baselines (baselines.CONTROLLERS; default: all of them without --agents, none with "
                         "them)")  # fmt: skip
    ap.add_argument("--axes", nargs="+", default=list(AXES), choices=list(AXES), help="axes")
    ap.add_argument("--refine", type=int, default=3, help="bisection rounds after the grid")
    ap.add_argument("--env-id", default="quad_env/Track-v2", help="env id")
    add_shared(ap, "--agents", "--eval-seeds", "--jobs", "--backend")
    ap.add_argument("--out", default="results/envelope", help="output directory")
    ap.add_argument("--vehicle", default="hummingbird", choices=sorted(VEHICLES),
                    help="the vehicle the baselines assume and fly (docs/vehicles.md)")  # fmt: skip
    ap.add_argument("--compare", nargs="+", metavar="DIR", help="only put these finished runs on one report")
    ap.add_argument("--labels", nargs="+", help="with --compare: a label per run (default: the folders' names)")
    args = ap.parse_args(argv)
    if args.compare is not None:
        labels = args.labels or [Path(d).name for d in args.compare]
        missing = [d for d in args.compare if not (Path(d) / "envelope.csv").is_file()]
        if missing or len(args.compare) < 2 or len(labels) != len(args.compare):
            ap.error(f"--compare needs two or more folders holding envelope.csv and one label each; missing: {missing}")
        command = command_line("envelope", argv)
        print(compare(args.compare, labels, args.out, command))
        (Path(args.out) / "command.txt").write_text(command + "\n")
        return
    args.agents = check_agents(ap, args.agents)
    if args.controllers is None:
        args.controllers = [] if args.agents else list(CONTROLLERS)
    check_positive(ap, eval_seeds=args.eval_seeds, jobs=args.jobs)
    check_controllers(ap, args.controllers, args.vehicle)
    try:
        check_vehicle(args.agents, args.vehicle)
    except ValueError as e:
        ap.error(str(e))
    specs = named_specs(args.controllers, args.agents, args.vehicle)
    if not specs:
        raise SystemExit("nothing to sweep: give --controllers or --agents")
    out = Path(args.out)
    points = sweep(specs, args.axes, args.eval_seeds, args.refine, args.env_id, args.backend, args.jobs,
                   out / "cache", vehicle=args.vehicle)  # fmt: skip
    command = command_line("envelope", argv)
    print(report(points, args.axes, out, args.eval_seeds, command))
    (out / "command.txt").write_text(command + "\n")
    print(f"wrote {out}/")


if __name__ == "__main__":
    main()
