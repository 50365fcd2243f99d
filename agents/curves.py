"""Learning curves: each training run's periodic evaluations (its ``eval.csv``, written by
:class:`agents.callbacks.PeriodicEval` on the fixed evaluation seeds) against training timesteps
and the training's wall time, per agent kind, with hand designs flown on the same seeds as
horizontal lines -- how far learning gets, how fast, against what a design gives for free."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

#: The designs drawn beside the curves by default: the residual agents' base and the best designs
#: of ``hard`` and of the winds (docs/results.md).
CURVE_DESIGNS = ("kalman", "kalman_adaptive", "indi")


@dataclass(frozen=True)
class Curve:
    """One run's evaluations: ``rmse[scenario]`` [m] at ``timesteps`` (the wall time of the
    training at each, without the evaluations, in ``wall_s``)."""

    kind: str
    run: str
    timesteps: np.ndarray
    wall_s: np.ndarray
    rmse: Mapping[str, np.ndarray]


def read_curve(run_dir: str | Path) -> Curve:
    """The learning curve of the training run in ``run_dir`` (its ``config.yaml`` and ``eval.csv``)."""
    run_dir = Path(run_dir)
    path = run_dir / "eval.csv"
    if not run_dir.is_dir():
        raise FileNotFoundError(f"no such run folder {run_dir}")
    if not path.exists() and any(p.is_dir() and (p / "eval.csv").exists() for p in run_dir.iterdir()):
        raise FileNotFoundError(f"{run_dir} holds run folders, it is none: give them ({run_dir}/*)")
    if not path.exists():
        raise FileNotFoundError(f"{path}: the run has no periodic evaluations (run.eval_freq 0?)")
    kind = yaml.safe_load((run_dir / "config.yaml").read_text())["kind"]
    by_step: dict[int, dict[str, float]] = {}
    wall: dict[int, float] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            step = int(row["timesteps"])
            by_step.setdefault(step, {})[row["scenario"]] = float(row["rmse"])
            wall[step] = float(row["train_wall_s"])
    steps = sorted(by_step)
    scenarios = sorted({s for v in by_step.values() for s in v})
    rmse = {s: np.array([by_step[k].get(s, np.nan) for k in steps]) for s in scenarios}
    return Curve(kind, run_dir.name, np.array(steps), np.array([wall[k] for k in steps]), rmse)


def design_lines(designs: Sequence[str], curves: Sequence[Curve], episodes: int,
                 env_id: str = "quad_env/Track-v2") -> dict[str, dict[str, float]]:  # fmt: skip
    """design -> scenario -> mean RMSE [m] on the first ``episodes`` evaluation seeds (those of the
    runs' periodic evaluations) in every scenario the curves have."""
    from baselines import make_controller
    from quad_env.bench.evaluation import evaluate

    scenarios = sorted({s for c in curves for s in c.rmse})
    out: dict[str, dict[str, float]] = {}
    for name in designs:
        records = evaluate(make_controller(name), name, scenarios, episodes, env_id)
        out[name] = {s: float(np.mean([r.rmse for r in records if r.scenario == s])) for s in scenarios}
    return out


def plot_curves(curves: Sequence[Curve], lines: Mapping[str, Mapping[str, float]], path: str | Path) -> Path:
    """One row per scenario, RMSE [cm, log] against timesteps (left) and training wall time
    (right): each run thin, each kind's mean over its runs bold (its runs' evaluations share their
    timesteps), each design of ``lines`` a horizontal line. Written to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    from quad_env.bench.reports import save_figure, series_style

    scenarios = sorted({s for c in curves for s in c.rmse})
    kinds = list(dict.fromkeys(c.kind for c in curves))
    fig, axes = plt.subplots(len(scenarios), 2, figsize=(11, 3.2 * len(scenarios)), squeeze=False)
    for row, scen in enumerate(scenarios):
        for col, x_of in enumerate((lambda c: c.timesteps, lambda c: c.wall_s)):
            ax = axes[row, col]
            for i, kind in enumerate(kinds):
                style = series_style(i)
                runs = [c for c in curves if c.kind == kind and scen in c.rmse]
                for c in runs:
                    ax.plot(x_of(c), 100 * c.rmse[scen], color=style["color"], alpha=0.3, lw=0.8)
                n = min(len(c.timesteps) for c in runs)
                mean_x = np.mean([x_of(c)[:n] for c in runs], axis=0)
                mean_y = np.nanmean([100 * c.rmse[scen][:n] for c in runs], axis=0)
                runs_text = "1 run" if len(runs) == 1 else f"{len(runs)} runs"
                ax.plot(mean_x, mean_y, lw=2, label=f"ppo_{kind} ({runs_text})", **style)
            for j, (name, by) in enumerate(sorted(lines.items())):  # a design's colour by its name's rank
                if scen in by:
                    ax.axhline(100 * by[scen], ls="--", lw=1, color=f"C{(j + len(kinds)) % 10}", label=name)
            ax.set_yscale("log")
            ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))  # plain centimetres, not 10^k
            ax.yaxis.set_minor_formatter(FuncFormatter(lambda y, _: f"{y:g}" if f"{y:.1g}"[0] in "25" else ""))
            ax.set_xlabel("training timesteps" if col == 0 else "training wall time [s] (evaluations excluded)")
            ax.set_ylabel(f"{scen}: RMSE [cm]")
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    path = Path(path)
    save_figure(fig, path)
    plt.close(fig)
    return path


def write_curves_csv(curves: Sequence[Curve], lines: Mapping[str, Mapping[str, float]], path: str | Path) -> None:
    """Every run's evaluations in one table (kind, run, timesteps, wall time, scenario, RMSE [m]),
    then the designs' lines (kind ``design``, run its name, no timesteps)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["kind", "run", "timesteps", "train_wall_s", "scenario", "rmse_m"])
        for c in curves:
            for s, values in c.rmse.items():
                for k, v in enumerate(values):
                    w.writerow([c.kind, c.run, int(c.timesteps[k]), f"{c.wall_s[k]:.2f}", s, f"{v:.6g}"])
        for name, by in lines.items():
            for s, v in by.items():
                w.writerow(["design", name, "", "", s, f"{v:.6g}"])
