r"""Generalisation: trained agents on references and a wind speed they never trained on.

    quad-env generalization --results results/benchmark_full --out results/generalization

Reads the agents of benchmark runs (``DIR/training.csv``) and evaluates them with the linearised
layer's designs on the fixed evaluation seeds in the held-out cells (quad_env.bench.presets.CELLS,
quad_env.bench.generalization says what each holds out). Writes ``generalization.md`` (one row per
controller, a column per cell; agents: mean ± 95 % CI over training seeds), ``episodes.csv`` and
``command.txt``; the jobs are cached under ``OUT/cache`` like the benchmark's.
"""

from __future__ import annotations

from pathlib import Path

from quad_env.bench.cli import add_shared, check_positive, command_line, parser
from quad_env.bench.evaluation import eval_seeds
from quad_env.bench.generalization import cells_table, design_specs, evaluate_cells, parse_cell, read_trained
from quad_env.bench.presets import CELLS, HELD_OUT
from quad_env.bench.reports import atomic_open, write_results
from quad_env.bench.training import agent_spec


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--results", dest="sources", nargs="+", required=True, metavar="DIR",
                    help="benchmark results directories (a later one's agent of a kind and seed wins)")  # fmt: skip
    ap.add_argument("--out", default="results/generalization", help="output directory")
    add_shared(ap, "--eval-seeds", "--jobs", "--backend")
    ap.add_argument("--cells", nargs="+", default=None, metavar="REF:SCENARIO",
                    help="only these cells (default: the held-out cells)")  # fmt: skip
    args = ap.parse_args(argv)
    check_positive(ap, eval_seeds=args.eval_seeds, jobs=args.jobs)
    try:  # every name and file checked before any job
        cells = [parse_cell(c) for c in args.cells] if args.cells else list(CELLS)
        trained = read_trained(args.sources)
    except ValueError as e:
        ap.error(str(e))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    specs = design_specs() + [agent_spec(t) for t in trained]
    records = evaluate_cells(specs, cells, tuple(eval_seeds(args.eval_seeds)), args.backend, args.jobs, out / "cache")
    write_results(records, out, plots=False)
    table = cells_table(records, cells, [t.kind for t in trained])
    with atomic_open(out / "generalization.md") as f:
        f.write(f"# Generalisation (agents from {', '.join(args.sources)})\n\n{HELD_OUT}\n\n{table}\n")
    with atomic_open(out / "command.txt") as f:
        f.write(command_line("generalization", argv) + "\n")
    print(table)


if __name__ == "__main__":
    main()
