"""The robustness envelope: one disturbance at a time, swept to where each controller breaks.

An :class:`Axis` maps a magnitude to what the env is built with on top of the nominal model (a
scenario, a reference or a start perturbation). :func:`sweep` evaluates controllers (any
:class:`~quad_env.bench.jobs.PolicySpec`: baselines, saved agents) on the axis's grid and then refines,
by bisection, the interval between the largest magnitude that every evaluation seed flies whole
and the first that one fails: the **breaking point** is the largest magnitude found at which every
seed flies the whole episode (all smaller grid magnitudes flying too). Each (controller, axis,
magnitude) is one job of :func:`quad_env.bench.jobs.run_jobs`, so a sweep runs on a process pool or Ray
and, with a cache directory, resumes after a kill.

Every axis starts on the reference (``Track-v2``): what breaks is the disturbance, not a start
transient. :data:`AXES` are the built-in axes; an axis's ``grid`` is ascending and starts at a
magnitude every reasonable controller flies.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from quad_env.bench.evaluation import FAILURE_ERROR, EpisodeRecord, eval_seeds
from quad_env.bench.jobs import Job, PolicySpec, run_jobs
from quad_env.references import Figure8
from quad_env.scenarios import ActionDelay, MotorLag, Nominal, ObservationNoise, ScaleModel, Wind


@dataclass(frozen=True)
class Axis:
    """One disturbance, by magnitude.

    Attributes:
        name: Key in :data:`AXES` and in the tables.
        label: What the magnitude is, with its unit (plots and tables).
        build: magnitude -> (scenario, extra env keyword arguments).
        grid: The magnitudes evaluated first (ascending).
        marks: Magnitudes at which the table reports each controller's RMSE.
        scale: The reference magnitude of the aggregate score (:func:`score`): the default grid's end.
        zero: The magnitude that scores 0 (the undisturbed one).
        integer: Magnitudes are whole numbers (bisection stops at neighbours).
    """

    name: str
    label: str
    build: Callable[[float], tuple[Any, dict[str, Any]]]
    grid: tuple[float, ...]
    marks: tuple[float, ...]
    scale: float
    zero: float = 0.0
    integer: bool = False

    def job(self, spec: PolicySpec, x: float, seeds: tuple[int, ...], env_id: str) -> Job:
        scenario, kwargs = self.build(x)
        return Job(spec, scenario, seeds, env_id, tuple(sorted(kwargs.items())))


def _speed(x: float) -> tuple[Any, dict[str, Any]]:
    return Nominal(), {"reference": Figure8(omega=float(x), speed=None)}  # at the vehicle's speed x omega


def _lag(x: float) -> tuple[Any, dict[str, Any]]:
    return (MotorLag(rise=float(x), fall=2.0 * float(x)) if x > 0 else Nominal()), {}


def _wind(x: float) -> tuple[Any, dict[str, Any]]:
    return Wind("constant", float(x)), {}


def _payload(x: float) -> tuple[Any, dict[str, Any]]:
    return (ScaleModel("mass", 1.0 + float(x)) if x > 0 else Nominal()), {}


def _offset(x: float) -> tuple[Any, dict[str, Any]]:
    return Nominal(), {"reset_noise_scale": float(x)}


def _noise(x: float) -> tuple[Any, dict[str, Any]]:
    return (ObservationNoise(float(x)) if x > 0 else Nominal()), {}


def _delay(x: float) -> tuple[Any, dict[str, Any]]:
    return (ActionDelay(int(x)) if x >= 1 else Nominal()), {}


#: The built-in axes (each on the nominal model, started on the reference).
AXES: dict[str, Axis] = {
    a.name: a
    for a in (
        Axis("speed", "figure-8 time scale (1 = the vehicle's default: 1.25 m at 1 rad/s on the Hummingbird)", _speed,
             (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0), (1.5, 2.0), 4.0, zero=1.0),
        Axis("rotor_lag", "rotor lag rise time constant [s] (fall 2x)", _lag,
             (0.0, 0.02, 0.04, 0.06, 0.08, 0.12, 0.16), (0.03, 0.05), 0.16),
        Axis("wind", "constant wind [m/s]", _wind, (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0), (8.5, 15.0),
             40.0),
        Axis("payload", "payload [fraction of the nominal mass]", _payload,
             (0.0, 0.25, 0.5, 0.75, 1.0, 1.5), (0.3, 0.6), 1.5),
        Axis("offset", "start perturbation (reset_noise_scale: x 0.3 m, 0.3 m/s, 0.15 rad, ...)", _offset,
             (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0), (1.0, 3.0), 7.0),
        Axis("noise", "observation noise (x the motion-capture level)", _noise,
             (0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0), (1.0, 4.0), 32.0),
        Axis("delay", "action delay [agent steps of 20 ms]", _delay, (0.0, 1.0, 2.0, 3.0, 4.0, 6.0), (1.0, 2.0), 6.0,
             integer=True),
    )
}  # fmt: skip


@dataclass(frozen=True)
class Point:
    """One evaluated magnitude of one controller on one axis."""

    controller: str
    axis: str
    magnitude: float
    rmse: float  # mean over the evaluation seeds [m] (failed episodes charged as in evaluation)
    failed: int  # evaluation seeds that did not fly the whole episode
    seeds: int

    @property
    def flies(self) -> bool:
        return self.failed == 0


@dataclass(frozen=True)
class Breaking:
    """A controller's breaking point on an axis: the largest magnitude flown (``below`` the first
    magnitude found to fail, None where none failed), and whether even the smallest failed."""

    controller: str
    axis: str
    flown: float | None
    fails_at: float | None

    def text(self) -> str:
        if self.flown is None:
            return f"< {_fmt(self.fails_at)}"
        return f"≥ {_fmt(self.flown)}" if self.fails_at is None else _fmt(self.flown)


def _fmt(x: float | None) -> str:
    return "–" if x is None else f"{x:.3g}"


def breaking_point(points: Sequence[Point]) -> Breaking:
    """The breaking point from one controller's points on one axis (any order)."""
    pts = sorted(points, key=lambda p: p.magnitude)
    flown, fails = None, None
    for p in pts:
        if not p.flies:
            fails = p.magnitude
            break
        flown = p.magnitude
    return Breaking(pts[0].controller, pts[0].axis, flown, fails)


def _points(records: Sequence[EpisodeRecord], controller: str, axis: str, x: float) -> Point:
    return Point(controller, axis, float(x), float(np.mean([r.rmse for r in records])),
                 int(sum(r.failed for r in records)), len(records))  # fmt: skip


def sweep(
    specs: Sequence[PolicySpec],
    axes: Sequence[str] = tuple(AXES),
    n_seeds: int = 5,
    refine: int = 3,
    env_id: str = "quad_env/Track-v2",
    backend: str = "process",
    workers: int | None = None,
    cache_dir: str | Path | None = None,
    grids: dict[str, Sequence[float]] | None = None,
    vehicle: str = "hummingbird",
) -> list[Point]:
    """Every controller on every axis: the grid, then ``refine`` bisection rounds on the interval
    where each breaks, and the table's marks. Returns all points evaluated.

    A magnitude the ``vehicle`` cannot fly at all (its scenario's ``check`` refuses it: a payload
    past what the Crazyflie's rotors lift) is a point every seed of which failed, not a job: no
    controller flies it, and the sweep's envelope ends there on every vehicle alike.

    Args:
        specs: The controllers (picklable recipes).
        axes: Names in :data:`AXES`.
        n_seeds: Evaluation seeds per magnitude (the fixed ones, ``eval_seeds``).
        refine: Bisection rounds.
        env_id: The env (its start: on the reference for ``Track-v2``).
        backend, workers: Where the jobs run (:func:`quad_env.bench.jobs.run_parallel`).
        cache_dir: Finished jobs are stored there and reused by a rerun.
        grids: Replacement grids per axis name (a coarse sweep).
        vehicle: The vehicle the specs fly (their env's; a name of ``quad_env.params.VEHICLES``).
    """
    from quad_env.params import vehicle_params
    from quad_env.tasks import Envelope

    seeds = tuple(eval_seeds(n_seeds))
    params = vehicle_params(vehicle)

    def beyond(a: Axis, x: float) -> bool:
        try:
            a.build(x)[0].check(params, Envelope().max_tilt)
        except ValueError:
            return True
        return False

    axis_of = {name: AXES[name] if not grids or name not in grids else replace(AXES[name], grid=tuple(grids[name]))
               for name in axes}  # fmt: skip
    done: dict[tuple[str, str, float], Point] = {}

    def evaluate(todo: list[tuple[PolicySpec, Axis, float]]) -> None:
        todo = [(s, a, x) for s, a, x in dict.fromkeys(todo) if (s.name, a.name, x) not in done]
        for s, a, x in [t for t in todo if beyond(t[1], t[2])]:
            done[s.name, a.name, x] = Point(s.name, a.name, x, FAILURE_ERROR, len(seeds), len(seeds))
        todo = [t for t in todo if (t[0].name, t[1].name, t[2]) not in done]
        if not todo:
            return
        jobs = [a.job(s, x, seeds, env_id) for s, a, x in todo]
        records = run_jobs(jobs, backend=backend, workers=workers, progress=False, cache_dir=cache_dir)
        for k, (s, a, x) in enumerate(todo):
            done[s.name, a.name, x] = _points(records[k * len(seeds) : (k + 1) * len(seeds)], s.name, a.name, x)

    evaluate([(s, a, float(x)) for s in specs for a in axis_of.values() for x in (*a.grid, *a.marks)])
    for _ in range(refine):
        todo = []
        for s in specs:
            for a in axis_of.values():
                b = breaking_point([p for (c, n, _), p in done.items() if c == s.name and n == a.name])
                if b.flown is None or b.fails_at is None:
                    continue
                mid = 0.5 * (b.flown + b.fails_at)
                if a.integer:
                    mid = math.floor(mid)
                    if mid <= b.flown:
                        continue
                todo.append((s, a, float(mid)))
        if not todo:
            break
        evaluate(todo)
    return sorted(done.values(), key=lambda p: (p.controller, p.axis, p.magnitude))


def axis_score(b: Breaking) -> float:
    """One axis' share of the aggregate score: the breaking point from the axis' ``zero`` to its
    reference ``scale``, capped to [0, 1] (nothing flown: 0; flown to the scale or beyond: 1)."""
    a = AXES[b.axis]
    if b.flown is None:
        return 0.0
    return float(min(1.0, max(0.0, (b.flown - a.zero) / (a.scale - a.zero))))


def score(points: Sequence[Point], controller: str, axes: Sequence[str]) -> float:
    """The aggregate envelope score of ``controller``: the mean of :func:`axis_score` over ``axes``
    (1: every breaking point at or past its axis' reference scale); nan where an axis is missing."""
    shares = []
    for a in axes:
        pts = [p for p in points if p.controller == controller and p.axis == a]
        if not pts:
            return math.nan
        shares.append(axis_score(breaking_point(pts)))
    return float(np.mean(shares))


def breaking_table(points: Sequence[Point], axes: Sequence[str]) -> str:
    """Markdown: a row per controller, a column per axis, the breaking point, and the aggregate
    :func:`score` (with every axis)."""
    controllers = list(dict.fromkeys(p.controller for p in points))
    lines = ["| controller | " + " | ".join(AXES[a].name for a in axes) + " | score |",
             "|---|" + "---:|" * (len(axes) + 1)]  # fmt: skip
    for c in controllers:
        cells = []
        for a in axes:
            pts = [p for p in points if p.controller == c and p.axis == a]
            cells.append(breaking_point(pts).text() if pts else "–")
        lines.append(f"| {c} | " + " | ".join(cells) + f" | {score(points, c, axes):.2f} |")
    return "\n".join(lines)


def marks_table(points: Sequence[Point], axes: Sequence[str]) -> str:
    """Markdown: each controller's RMSE [cm] at every axis's marks (the failed seeds beside it)."""
    controllers = list(dict.fromkeys(p.controller for p in points))
    cols = [(a, x) for a in axes for x in AXES[a].marks]
    lines = ["| controller | " + " | ".join(f"{a} {x:g}" for a, x in cols) + " |", "|---|" + "---:|" * len(cols)]
    at = {(p.controller, p.axis, p.magnitude): p for p in points}
    for c in controllers:
        cells = []
        for a, x in cols:
            p = at.get((c, a, float(x)))
            cells.append("–" if p is None else f"{100 * p.rmse:.1f}" + (f" ({p.failed}/{p.seeds})" if p.failed else ""))
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_axes(points: Sequence[Point], axes: Sequence[str], out_dir: str | Path) -> list[Path]:
    """One PNG per axis: RMSE [cm] against magnitude per controller, log scale; a magnitude where a
    seed failed is marked with a cross. Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quad_env.bench.reports import finish_plot, series_groups, series_style

    out, files = Path(out_dir), []
    controllers = list(dict.fromkeys(p.controller for p in points))
    for a in axes:
        for group, path in series_groups(controllers, out / f"envelope_{a}.png"):
            fig, ax = plt.subplots(figsize=(9.0, 4.2))
            for j, c in enumerate(group):
                pts = sorted((p for p in points if p.controller == c and p.axis == a), key=lambda p: p.magnitude)
                if not pts:
                    continue
                x = [p.magnitude for p in pts]
                y = [max(100 * p.rmse, 1e-3) for p in pts]
                style = series_style(j)
                ax.plot(x, y, "-", ms=4, lw=1.2, label=c, **style)
                bad = [(p.magnitude, max(100 * p.rmse, 1e-3)) for p in pts if not p.flies]
                if bad:
                    ax.plot(*zip(*bad, strict=True), "x", ms=9, mew=2, color=style["color"])
            ax.set(xlabel=AXES[a].label, ylabel="RMSE after 3 s [cm] (x: a seed failed)", yscale="log",
                   title=f"envelope: {a}")  # fmt: skip
            ax.grid(alpha=0.3, which="both")
            files.append(finish_plot(fig, ax, path))
    return files


def write_csv(points: Sequence[Point], path: str | Path) -> None:
    """Every evaluated point, one row each."""
    import csv

    from quad_env.bench.reports import atomic_open

    with atomic_open(path, newline="") as f:
        w = csv.writer(f)
        w.writerow(["controller", "axis", "magnitude", "rmse_m", "failed", "seeds"])
        for p in points:
            w.writerow([p.controller, p.axis, p.magnitude, f"{p.rmse:.6g}", p.failed, p.seeds])


def read_csv(path: str | Path) -> list[Point]:
    """The points of an ``envelope.csv`` (:func:`write_csv`)."""
    import csv

    with open(path, newline="") as f:
        return [Point(r["controller"], r["axis"], float(r["magnitude"]), float(r["rmse_m"]), int(r["failed"]),
                      int(r["seeds"])) for r in csv.DictReader(f)]  # fmt: skip


def compare(dirs: Sequence[str | Path], labels: Sequence[str], out_dir: str | Path, command: str | None = None) -> str:
    """Envelopes of several runs on one report (:func:`report`): each run's points (its
    ``envelope.csv``) with its controllers labelled ``<controller> (<label>)``, on the axes the runs
    share. The axes' magnitudes are relative to each vehicle (docs/vehicles.md), so the runs of
    two vehicles sit on one plot per axis."""
    if len(dirs) != len(labels) or len(dirs) < 2:
        raise ValueError(f"compare needs two or more results folders with a label each, got {dirs!r}, {labels!r}")
    runs = [read_csv(Path(d) / "envelope.csv") for d in dirs]
    axes = [a for a in AXES if all(any(p.axis == a for p in run) for run in runs)]
    points = [replace(p, controller=f"{p.controller} ({label})") for run, label in zip(runs, labels, strict=True)
              for p in run if p.axis in axes]  # fmt: skip
    seeds = max(p.seeds for p in points)
    return report(points, axes, out_dir, seeds, command)


def report(points: Sequence[Point], axes: Sequence[str], out_dir: str | Path, n_seeds: int,
           command: str | None = None) -> str:  # fmt: skip
    """Write ``envelope.md`` (the breaking points and the RMSE at the marks), ``envelope.csv`` and
    one plot per axis into ``out_dir``; returns the markdown."""
    from quad_env.bench.reports import atomic_open

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(points, out / "envelope.csv")
    plots = plot_axes(points, axes, out)
    md = ["# Robustness envelope", "",
          f"One disturbance at a time on the nominal model, started on the reference; {n_seeds} evaluation seeds per "
          "magnitude. Breaking point: the largest magnitude at which every seed flies the whole episode (every "
          "smaller grid magnitude too), from the grid refined by bisection; `≥ x`: nothing failed up to the grid's "
          "end; `< x`: the smallest magnitude failed.", "",
          *(f"- `{a}`: {AXES[a].label}" for a in axes), "", "## Breaking points", "", breaking_table(points, axes),
          "", "## RMSE after 3 s [cm] at fixed magnitudes (failed seeds of the evaluated ones)", "",
          marks_table(points, axes), "", "## Plots", "", *(f"![{p.stem}]({p.name})" for p in plots), ""]  # fmt: skip
    if command:
        md += ["Command:", "", f"    {command}", ""]
    text = "\n".join(md)
    with atomic_open(out / "envelope.md") as f:
        f.write(text)
    return text
