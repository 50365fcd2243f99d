"""Generalisation: designs and trained agents on references and a wind no agent trained on.

A cell is (reference, scenario) (:data:`~quad_env.bench.presets.CELLS`): no agent trains on the
lemniscate or the circle; ``residual_general`` trains on random references (the ``training``
reference) drawn from training seeds, where these cells draw from evaluation seeds; every other
kind trains on the figure-8 only; ``randomized`` trains on 0-12.1 m/s wind, the figure-8 cell flies
15 m/s. The full benchmark evaluates the cells; ``quad-env generalization`` evaluates them for the
agents of finished benchmark runs.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Sequence
from pathlib import Path

from quad_env.bench.evaluation import EpisodeRecord
from quad_env.bench.jobs import Job, PolicySpec, controller_spec, run_jobs
from quad_env.bench.presets import CELL_DESIGNS
from quad_env.bench.tables import combined_table
from quad_env.bench.training import Trained


def parse_cell(text: str) -> tuple[str, str]:
    """``"REFERENCE:SCENARIO"`` -> (reference, scenario), each checked (a ValueError names the problem)."""
    from quad_env.references import make_reference
    from quad_env.scenarios import make_scenario

    ref, sep, scenario = text.partition(":")
    if not sep or not ref or not scenario:
        raise ValueError(f"a cell is REFERENCE:SCENARIO, got {text!r}")
    make_reference(ref)
    make_scenario(scenario)
    return ref, scenario


def cell_jobs(specs: Sequence[PolicySpec], cells: Sequence[tuple[str, str]], seeds: tuple[int, ...]) -> list[Job]:
    """One job per (policy, cell): the cell's scenario on its reference (an env argument)."""
    return [Job(spec, sc, seeds, env_kwargs=(("reference", ref),)) for spec in specs for ref, sc in cells]


def by_cell(records: Sequence[EpisodeRecord], jobs: Sequence[Job]) -> list[EpisodeRecord]:
    """The records of ``run_jobs(jobs)`` (in job order, one per seed) with the cell
    ``"<reference>: <scenario>"`` as their scenario, the column the tables group by."""
    cell_of = [f"{dict(job.env_kwargs)['reference']}: {job.scenario}" for job in jobs for _ in job.seeds]
    return [dataclasses.replace(r, scenario=cell) for r, cell in zip(records, cell_of, strict=True)]


def read_trained(sources: Sequence[str | Path]) -> list[Trained]:
    """The agents of benchmark results folders (``DIR/training.csv``); a later folder's agent of the
    same kind and seed replaces an earlier one's. A folder without the file is a ValueError."""
    by_kind_seed: dict[tuple[str, int], Trained] = {}
    for source in sources:
        path = Path(source) / "training.csv"
        if not path.is_file():
            raise ValueError(f"{source} has no training.csv (a benchmark's results directory has one)")
        with open(path) as f:
            for row in csv.DictReader(f):
                # (a results folder written before the kind column was named holds the kinds under "mode")
                kind, seed = row.get("kind", row.get("mode")), int(row["seed"])
                wall = float(row["wall_s"]) if row.get("wall_s") else float("nan")
                by_kind_seed[kind, seed] = Trained(kind, seed, row["model"], wall)
    return list(by_kind_seed.values())


def evaluate_cells(specs: Sequence[PolicySpec], cells: Sequence[tuple[str, str]], seeds: tuple[int, ...],
                   backend: str, workers: int | None, cache_dir: Path | None) -> list[EpisodeRecord]:  # fmt: skip
    """Every policy on every cell over ``seeds``, labelled by cell (:func:`by_cell`), cached."""
    jobs = cell_jobs(specs, cells, seeds)
    return by_cell(run_jobs(jobs, backend=backend, workers=workers, cache_dir=cache_dir), jobs)


def cells_table(records: Sequence[EpisodeRecord], cells: Sequence[tuple[str, str]], kinds: Sequence[str],
                designs: Sequence[str] = CELL_DESIGNS) -> str:  # fmt: skip
    """The generalisation table: a row per design and agent kind, a column per cell."""
    return combined_table(records, [f"{r}: {sc}" for r, sc in cells],
                          (*designs, *dict.fromkeys(f"ppo_{k}" for k in kinds)))  # fmt: skip


def design_specs(designs: Sequence[str] = CELL_DESIGNS) -> list[PolicySpec]:
    """The cells' hand designs as evaluation recipes."""
    return [controller_spec(name) for name in designs]
