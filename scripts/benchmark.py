"""The benchmark: train (or load) the default PPO agents, evaluate them with the hand designs.

    quad-env benchmark                  # quick: the residual and the cloned direct agent, the quick suite
    quad-env benchmark --full           # every agent kind, 5 training seeds, the full suite
    quad-env benchmark --vehicle crazyflie   # the quick preset on the Crazyflie (designs tuned on it)
    quad-env benchmark --agents runs/<run>/final_model.zip runs/<other>/final_model.zip   # no training
    quad-env benchmark --table results/benchmark_quick    # only print a finished run's main table

Writes ``results/benchmark_<preset>/`` (``benchmark.md``, CSV and NPZ files, plots, ``cache/``: a
rerun after a kill redoes only what is missing); the presets and the run: quad_env.bench.presets,
quad_env.bench.benchmark. Designs are deterministic given the seed, so their 95 % CIs are over
evaluation episodes; agents' CIs are over training seeds.
"""

from __future__ import annotations

from quad_env.bench import benchmark as bench
from quad_env.bench.cli import (
    add_shared,
    check_agents,
    check_controllers,
    check_positive,
    check_scenarios,
    check_vehicle,
    command_line,
    parser,
)
from quad_env.bench.envelope import AXES
from quad_env.bench.presets import KINDS, PRESETS
from quad_env.params import VEHICLES


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--full", action="store_true", help="the full preset (about an hour on 2 cores)")
    ap.add_argument("--seeds", type=int, help="training seeds per kind (default: the preset's, quick 1, full 5)")
    ap.add_argument("--timesteps", type=int, help="PPO timesteps per agent (default: the preset's per kind)")
    ap.add_argument("--eval-seeds", type=int, help="evaluation seeds per scenario (default: the preset's)")
    ap.add_argument("--crash-seeds", type=int, help="also run `hard` over this many evaluation seeds (default: the "
                    "preset's, full 100, quick 0)")  # fmt: skip
    ap.add_argument("--scenarios", nargs="+", help="evaluation scenarios or suites (default: the preset's suite)")
    ap.add_argument("--no-envelope", action="store_true", help="skip the envelope sweep")
    ap.add_argument("--no-generalization", action="store_true", help="skip the held-out cells (full preset)")
    ap.add_argument(
        "--no-transfer",
        action="store_true",
        help="skip the transfer table (full preset: the families at the other vehicles' settings)",
    )
    ap.add_argument("--vehicle", default="hummingbird", choices=sorted(VEHICLES),
                    help="the vehicle the designs are tuned on and the agents train on (docs/vehicles.md); "
                         "results/benchmark_<preset>_<vehicle> unless --out")  # fmt: skip
    ap.add_argument("--no-curves", action="store_true",
                    help="skip the training runs' periodic evaluations for the learning curves (--full only; part of "
                         "the training cache key, so runs cached with the other choice train again)")  # fmt: skip
    ap.add_argument("--envelope-axes", nargs="+", choices=list(AXES), metavar="AXIS", help="sweep only these axes")
    ap.add_argument("--train-scenario", help="training scenario (default: each kind's, agents/kinds/)")
    ap.add_argument("--kinds", nargs="+", choices=KINDS, help="agent kinds to train (default: the preset's)")
    ap.add_argument("--agents", nargs="*", help="evaluate these saved agents instead of training")
    add_shared(ap, "--jobs", "--backend", "--runs-dir")
    ap.add_argument("--out", help="results directory (default: results/benchmark_<preset>)")
    ap.add_argument("--table", nargs="+", metavar="DIR", help="only print the main table of DIR/episodes.csv")
    ap.add_argument("--replot", metavar="DIR", help="only redraw DIR/rmse_summary.png from DIR/episodes.csv")
    ap.add_argument("--short", action="store_true", help="with --table: only the README's rows")
    args = ap.parse_args(argv)
    check_positive(ap, seeds=args.seeds, eval_seeds=args.eval_seeds, jobs=args.jobs, timesteps=args.timesteps)
    try:
        if args.table or args.replot:
            print(bench.finished_table(args.table, args.scenarios, args.short) if args.table
                  else f"wrote {bench.replot(args.replot)}")  # fmt: skip
            return
        for names in (args.scenarios, [args.train_scenario] if args.train_scenario else None):
            check_scenarios(ap, names or [], args.vehicle)
        check_agents(ap, args.agents or None)  # --agents alone: the designs, no agent
        check_controllers(ap, PRESETS["full" if args.full else "quick"].designs, args.vehicle)  # their settings
        # two saved agents of one kind and seed, or one trained on another vehicle: said before any work
        check_vehicle([t.model for t in bench.saved_agents(args.agents or [])], args.vehicle)
    except (FileNotFoundError, ValueError) as e:
        ap.error(str(e))
    options = bench.Options(
        preset="full" if args.full else "quick", seeds=args.seeds, timesteps=args.timesteps,
        eval_seeds=args.eval_seeds, crash_seeds=args.crash_seeds, scenarios=tuple(args.scenarios or ()) or None,
        kinds=tuple(args.kinds or ()) or None, train_scenario=args.train_scenario,
        agents=None if args.agents is None else tuple(args.agents), envelope=not args.no_envelope,
        generalization=not args.no_generalization, curves=not args.no_curves, transfer=not args.no_transfer,
        vehicle=args.vehicle,
        envelope_axes=tuple(args.envelope_axes or ()) or None,
        jobs=args.jobs, backend=args.backend, runs_dir=args.runs_dir, out=args.out)  # fmt: skip
    bench.run(options, command_line("benchmark", argv))


if __name__ == "__main__":
    main()
