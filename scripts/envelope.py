"""Sweep each disturbance to where each controller breaks: the robustness envelope.

    quad-env envelope                                   # every baseline, every axis
    quad-env envelope --controllers linear_error pid --axes speed rotor_lag --eval-seeds 3
    quad-env envelope --agents runs/<run>/final_model.zip --controllers se3

Writes <out>/envelope.md (breaking points, RMSE at fixed magnitudes, the plots), envelope.csv (every
evaluated point), envelope_<axis>.png and command.txt. Finished jobs are cached under <out>/cache:
rerunning with the same --out after a kill evaluates only what is missing. The axes and how the
breaking point is found: quad_env/bench/envelope.py.
"""

from __future__ import annotations

from pathlib import Path

from baselines import CONTROLLERS
from quad_env.bench.cli import (
    add_shared,
    agent_labels,
    check_agents,
    check_controllers,
    check_positive,
    command_line,
    parser,
)
from quad_env.bench.envelope import AXES, report, sweep
from quad_env.bench.jobs import PolicySpec, controller_spec


def agent_specs(paths: list[str]) -> list[PolicySpec]:
    """Recipes of saved agents, named after their runs (:func:`quad_env.bench.cli.agent_labels`)."""
    return [PolicySpec(label, "agents.policy:load_policy", (("path", str(p)),))
            for label, p in zip(agent_labels(paths), paths, strict=True)]  # fmt: skip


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
    args = ap.parse_args(argv)
    args.agents = check_agents(ap, args.agents)
    if args.controllers is None:
        args.controllers = [] if args.agents else list(CONTROLLERS)
    check_positive(ap, eval_seeds=args.eval_seeds, jobs=args.jobs)
    check_controllers(ap, args.controllers)
    specs = [controller_spec(n) for n in args.controllers]
    specs += agent_specs(args.agents)
    if not specs:
        raise SystemExit("nothing to sweep: give --controllers or --agents")
    out = Path(args.out)
    points = sweep(specs, args.axes, args.eval_seeds, args.refine, args.env_id, args.backend, args.jobs,
                   out / "cache")  # fmt: skip
    command = command_line("envelope", argv)
    print(report(points, args.axes, out, args.eval_seeds, command))
    (out / "command.txt").write_text(command + "\n")
    print(f"wrote {out}/")


if __name__ == "__main__":
    main()
