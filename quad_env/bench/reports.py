"""Evaluation reports: markdown tables, CSV and NPZ files (each written atomically), plots."""

from __future__ import annotations

import contextlib
import csv
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from quad_env.bench.evaluation import EpisodeRecord
from quad_env.bench.stats import SummaryRow, summarize


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[Any]:
    """``open`` for writing whose file appears complete or not at all: written to a temporary file
    beside ``path`` and renamed over it on success (a killed run leaves no half-written result)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, mode, **kwargs) as f:
            yield f
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_results(records: Sequence[EpisodeRecord], out_dir: str | Path, plots: bool = True) -> list[SummaryRow]:
    """Write episodes.csv, summary.csv, summary.md, episodes.npz (and plots) into ``out_dir``
    (each file atomically)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = summarize(records)
    with atomic_open(out / "episodes.csv", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(records[0].scalars()))
        w.writeheader()
        for r in records:
            w.writerow(r.scalars())
    with atomic_open(out / "summary.csv", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(asdict(rows[0])))
        w.writeheader()
        for row in rows:
            w.writerow(asdict(row))
    with atomic_open(out / "summary.md") as f:
        f.write(rows.to_markdown())
    arrays = {}
    for i, r in enumerate(records):
        key = f"{i:04d}_{r.controller}_{r.scenario}_{r.seed}"
        arrays[f"{key}_time"], arrays[f"{key}_position"], arrays[f"{key}_reference"] = r.time, r.position, r.reference
    with atomic_open(out / "episodes.npz", "wb") as f:
        np.savez_compressed(f, **arrays)
    if plots:
        plot_all(records, rows, out)
    return rows


def read_records(path: str | Path) -> list[EpisodeRecord]:
    """Episode records (scalars only, no trajectories) back from an ``episodes.csv``."""
    out = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            out.append(EpisodeRecord(
                r["controller"], r["scenario"], int(r["seed"]), float(r["rmse"]), float(r["max_error"]),
                r["failed"] == "True", r["termination_reason"] or None, int(r["steps"]), float(r["saturation"]),
                float(r["effort"]), float(r["episode_return"])))  # fmt: skip
    return out


def plot_all(records: Sequence[EpisodeRecord], rows: Sequence[SummaryRow], out: Path) -> None:
    """trajectories_<scenario>.png (top and side views), errors_<scenario>.png, rmse_by_scenario.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(r.scenario for r in records))
    controllers = list(dict.fromkeys(r.controller for r in records))
    for scen in scenarios:
        first = {c: next(r for r in records if r.scenario == scen and r.controller == c) for c in controllers}
        fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
        ref = next(iter(first.values())).reference
        top.plot(ref[:, 0], ref[:, 1], "k--", lw=1, label="reference")
        side.plot(ref[:, 0], ref[:, 2], "k--", lw=1, label="reference")
        for c, r in first.items():
            top.plot(r.position[:, 0], r.position[:, 1], lw=1.2, label=c)
            side.plot(r.position[:, 0], r.position[:, 2], lw=1.2, label=c)
        top.set(xlabel="x [m]", ylabel="y [m]", title=f"top view, {scen} (seed {first[controllers[0]].seed})")
        side.set(xlabel="x [m]", ylabel="z [m]", title="side view")
        for ax in (top, side):
            ax.axis("equal")
            ax.grid(alpha=0.3)
        top.legend(fontsize=8)
        fig.tight_layout()
        save_figure(fig, out / f"trajectories_{scen}.png")
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for c, r in first.items():
            ax.semilogy(r.time, np.maximum(np.linalg.norm(r.position - r.reference, axis=1), 1e-6), label=c)
        ax.set(xlabel="t [s]", ylabel="||p - p_ref|| [m]", title=f"tracking error, {scen}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
        save_figure(fig, out / f"errors_{scen}.png")
        plt.close(fig)
    bars = {c: {r.scenario: (r.rmse, r.rmse_ci) for r in rows if r.controller == c} for c in controllers}
    plot_rmse_bars(bars, scenarios, out / "rmse_by_scenario.png")


#: The most series one plot shows; more are split over several files (:func:`series_groups`).
SERIES_PER_PLOT = 8
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def series_style(i: int) -> dict[str, Any]:
    """Colour and marker of the ``i``-th series of a plot (distinct within :data:`SERIES_PER_PLOT`)."""
    import matplotlib

    return {"color": matplotlib.colormaps["tab10"](i % 10), "marker": _MARKERS[i % len(_MARKERS)]}


def series_groups(names: Sequence[str], path: Path) -> list[tuple[list[str], Path]]:
    """``names`` in groups of at most :data:`SERIES_PER_PLOT`, each with its file: ``path`` for the
    first, ``<stem>_2<suffix>``, ``<stem>_3<suffix>``, ... for the others."""
    names = list(names)
    groups = [names[i : i + SERIES_PER_PLOT] for i in range(0, max(1, len(names)), SERIES_PER_PLOT)]
    return [(g, path if k == 0 else path.with_name(f"{path.stem}_{k + 1}{path.suffix}")) for k, g in enumerate(groups)]


def plot_rmse_bars(bars: dict[str, dict[str, tuple[float, float]]], scenarios: Sequence[str], path: Path,
                   title: str = "position RMSE after warm-up") -> list[Path]:  # fmt: skip
    """Grouped bars, log scale: ``bars[controller][scenario] = (rmse [m], ci95 half-width [m])``; at
    most :data:`SERIES_PER_PLOT` controllers a file (:func:`series_groups`), the legend beside the
    axes. Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for names, file in series_groups(list(bars), Path(path)):
        n = max(1, len(names))
        fig, ax = plt.subplots(figsize=(min(18.0, max(7.0, 0.3 * len(scenarios) * n + 2.5)), 4.5))
        width = 0.8 / n
        for j, c in enumerate(names):
            by_scen = bars[c]
            means = [by_scen[s][0] * 100 if s in by_scen else np.nan for s in scenarios]
            cis = [0.0 if s not in by_scen or math.isnan(by_scen[s][1]) else by_scen[s][1] * 100 for s in scenarios]
            ax.bar(np.arange(len(scenarios)) + j * width, means, width, yerr=cis, capsize=2, label=c,
                   color=series_style(j)["color"])  # fmt: skip
        ax.set_xticks(np.arange(len(scenarios)) + 0.4 - width / 2, scenarios, rotation=30, ha="right")
        ax.set(ylabel="RMSE [cm] (95 % CI)", yscale="log", title=title)
        ax.grid(alpha=0.3, axis="y", which="both")
        files.append(finish_plot(fig, ax, file))
    return files


def finish_plot(fig: Any, ax: Any, path: Path) -> Path:
    """The legend beside the axes (off the data), a tight layout, the figure saved
    (:func:`save_figure`) and closed; returns ``path``."""
    import matplotlib.pyplot as plt

    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def save_figure(fig: Any, path: Path) -> None:
    """Save a matplotlib figure atomically, in the format of the file name's suffix."""
    with atomic_open(path, "wb") as f:
        fig.savefig(f, dpi=110, format=path.suffix.lstrip("."))
