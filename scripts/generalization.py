r"""Generalisation: trained agents on references and a wind speed they never trained on.

    quad-env generalization --results results/benchmark_full --out results/generalization

Reads the agents of benchmark runs (``DIR/training.csv``: kind, seed, model) and evaluates them
with the hand-designed baselines on the fixed evaluation seeds in these held-out cells: the
figure-8 in 15 m/s constant wind (``randomized`` trains on 0-12.1 m/s), and the ``lemniscate``,
``circle`` and a seeded ``random`` reference in nominal, 8.5 m/s constant wind and ``hard``: no
agent trains on the lemniscate or the circle; ``residual_general`` trains on random references
(the ``training`` reference), drawn from training seeds, where these cells draw from evaluation
seeds; every other kind trains on the figure-8 only. Writes ``generalization.md`` (one row per
controller, a column per cell; agents: mean ± 95 % CI over training seeds), ``episodes.csv`` and
``command.txt``; the evaluation jobs are cached under ``OUT/cache`` like the benchmark's.
"""

from __future__ import annotations

import csv
import dataclasses
import os
from pathlib import Path

from quad_env.bench.cli import check_scenarios, command_line, parser
from quad_env.bench.evaluation import eval_seeds
from quad_env.bench.jobs import Job, PolicySpec, controller_spec, run_jobs
from quad_env.bench.reports import atomic_open, write_results
from quad_env.references import make_reference
from quad_env_scripts.benchmark import combined_table

#: Held-out cells: (reference, scenario).
CELLS = (
    ("figure8", "wind_constant_15.0"),
    *((ref, sc) for ref in ("lemniscate", "circle", "random") for sc in ("nominal", "wind_constant_8.5", "hard")),
)
#: What the cells hold out, for the tables.
HELD_OUT = ("Held out: the lemniscate and the circle, random references drawn from evaluation seeds (only "
            "`residual_general` trains on random ones, from training seeds), wind above 12.1 m/s. "
            "Position RMSE [cm] after 3 s; agents: mean ± 95 % CI over training seeds.")  # fmt: skip
#: The designs of the linearised layer's family (the ones a residual agent composes with).
BASELINES = ("linear_error", "linear_error_observer_tuned", "kalman", "kalman_adaptive", "linear_error_observer_wide")


def cell_jobs(specs: list[PolicySpec], cells: list[tuple[str, str]], seeds: tuple[int, ...]) -> list[Job]:
    """One job per (policy, cell): the cell's scenario on its reference (an env argument)."""
    return [Job(spec, sc, seeds, env_kwargs=(("reference", ref),)) for spec in specs for ref, sc in cells]


def by_cell(records: list, jobs: list[Job]) -> list:
    """The records of ``run_jobs(jobs)`` (in job order, one per seed) with the cell
    ``"<reference>: <scenario>"`` as their scenario, the column the tables group by."""
    cell_of = [f"{dict(job.env_kwargs)['reference']}: {job.scenario}" for job in jobs for _ in job.seeds]
    return [dataclasses.replace(r, scenario=cell) for r, cell in zip(records, cell_of, strict=True)]


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--results", dest="sources", nargs="+", required=True, metavar="DIR",
                    help="benchmark results directories (a later one's agent of a kind and seed wins)")  # fmt: skip
    ap.add_argument("--out", default="results/generalization", help="output directory")
    ap.add_argument("--eval-seeds", type=int, default=10, help="evaluation seeds per cell")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2, help="parallel jobs")
    ap.add_argument("--backend", choices=["process", "serial", "ray"], default="process", help="where the jobs run")
    ap.add_argument("--cells", nargs="+", default=None, metavar="REF:SCENARIO",
                    help="only these cells (default: the held-out cells above)")  # fmt: skip
    args = ap.parse_args(argv)
    cells_run = [tuple(c.split(":", 1)) for c in args.cells] if args.cells else list(CELLS)
    for cell in cells_run:  # every name and file checked before any job
        if len(cell) != 2:
            ap.error(f"a cell is REFERENCE:SCENARIO, got {':'.join(cell)!r}")
        try:
            make_reference(cell[0])
        except ValueError as e:
            ap.error(str(e))
        check_scenarios(ap, [cell[1]])
    for source in args.sources:
        if not (Path(source) / "training.csv").is_file():
            ap.error(f"{source} has no training.csv (a benchmark's results directory has one)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    by_kind_seed: dict[tuple[str, str], str] = {}  # a later source's agent replaces an earlier one's
    for source in args.sources:
        with open(Path(source) / "training.csv") as f:
            # (a results folder written before the kind column was named holds the kinds under "mode")
            rows = list(csv.DictReader(f))
            by_kind_seed.update({(row.get("kind", row.get("mode")), row["seed"]): row["model"] for row in rows})
    trained = [(kind, path, seed) for (kind, seed), path in by_kind_seed.items()]
    specs = [controller_spec(name) for name in BASELINES]
    specs += [PolicySpec(f"ppo_{kind}/s{seed}", "agents.policy:load_policy", (("path", path),))
              for kind, path, seed in trained]  # fmt: skip
    seeds = tuple(eval_seeds(args.eval_seeds))
    jobs = cell_jobs(specs, cells_run, seeds)
    labelled = by_cell(run_jobs(jobs, backend=args.backend, workers=args.jobs, cache_dir=out / "cache"), jobs)
    write_results(labelled, out, plots=False)
    cells = [f"{ref}: {sc}" for ref, sc in cells_run]
    table = combined_table(labelled, cells, (*BASELINES, *dict.fromkeys(f"ppo_{kind}" for kind, _, _ in trained)))
    with atomic_open(out / "generalization.md") as f:
        f.write(f"# Generalisation (agents from {', '.join(args.sources)})\n\n{HELD_OUT}\n\n{table}\n")
    with atomic_open(out / "command.txt") as f:
        f.write(command_line("generalization", argv) + "\n")
    print(table)


if __name__ == "__main__":
    main()
