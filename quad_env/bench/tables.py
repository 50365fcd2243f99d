"""Every table the benchmark writes, from episode records: the per-policy summary, the main
table (a row per design family and agent kind, a column per scenario), Neural-Fly's conditions,
the budgets, the crash table; and the summary bar plot drawn from the same rows.

Agents are labelled ``ppo_<kind>/s<seed>`` in the records and summarised per training seed first
(mean RMSE over that seed's episodes), their CIs over training seeds; designs are deterministic
given the seed, so their CIs are over evaluation episodes.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from quad_env.bench.evaluation import EpisodeRecord
from quad_env.bench.presets import SUITES, TABLE_ROWS
from quad_env.bench.stats import SummaryRow, mean_ci95, summarize

#: Neural-Fly's real-flight numbers with this benchmark's statistic.
FLIGHT_FILE = Path(__file__).with_name("neural_fly_flight.csv")
#: The flight log's condition names -> this benchmark's scenarios.
FLIGHT_CONDITIONS = {"wind 8.5 + 2.4 sin(t)": "wind_sinusoidal_8.5_2.4"}


def _pm(mean: float, ci: float, scale: float, digits: int = 1) -> str:
    if math.isnan(ci):
        return f"{mean * scale:.{digits}f}"
    return f"{mean * scale:.{digits}f} ± {ci * scale:.{digits}f}"


def summary_table(rows: Sequence[SummaryRow]) -> str:
    """Markdown: a row per (policy, scenario): RMSE and max error in cm (mean ± 95 % CI over its
    episodes), CVaR, failures, saturation, effort."""
    lines = [
        "| controller | scenario | episodes | RMSE [cm] | max error [cm] | CVaR20 RMSE [cm] | failed | "
        "saturation | effort |",
        "|---|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        failed = f"{r.failure_rate:.0%}" + (f" ({r.failures})" if r.failure_rate else "")
        lines.append(
            f"| {r.controller} | {r.scenario} | {r.episodes} | {_pm(r.rmse, r.rmse_ci, 100, 2)} | "
            f"{_pm(r.max_error, r.max_error_ci, 100, 2)} | {r.cvar20_rmse * 100:.2f} | {failed} | "
            f"{r.saturation:.3f} | {r.effort:.3g} |"
        )
    return "\n".join(lines) + "\n"


def agent_rows(records: Sequence[EpisodeRecord], label: str, scenarios: Sequence[str]) -> list[dict]:
    """Per-seed means, then mean and 95 % CI over training seeds, for agents named ``label/s<k>``."""
    rows = []
    for scen in scenarios:
        per_seed: dict[str, list[EpisodeRecord]] = {}
        for r in records:
            if r.controller.startswith(label + "/") and r.scenario == scen:
                per_seed.setdefault(r.controller, []).append(r)
        if not per_seed:
            continue
        rmse = [np.mean([r.rmse for r in rs]) for rs in per_seed.values()]
        fail = [np.mean([r.failed for r in rs]) for rs in per_seed.values()]
        m, ci = mean_ci95(rmse)
        rows.append({"controller": label, "scenario": scen, "seeds": len(rmse), "rmse": m, "rmse_ci": ci,
                     "failure_rate": float(np.mean(fail))})  # fmt: skip
    return rows


def agent_table(agents: dict[str, list[dict]]) -> list[str]:
    """Markdown lines: each agent kind's rows of :func:`agent_rows` (mean and CI over training seeds)."""
    lines = ["| agent | scenario | seeds | RMSE [cm] | failure rate |", "|---|---|---:|---:|---:|"]
    for rows in agents.values():
        for r in rows:
            ci = "" if np.isnan(r["rmse_ci"]) else f" ± {r['rmse_ci'] * 100:.2f}"
            lines.append(f"| {r['controller']} | {r['scenario']} | {r['seeds']} | {r['rmse'] * 100:.2f}{ci} | "
                         f"{r['failure_rate']:.0%} |")  # fmt: skip
    return lines


def cell(c: tuple[float, float, float] | None) -> str:
    """One cell of the main table: RMSE ± CI in cm (2 digits below 10 cm, else 1), failures if any."""
    if c is None:
        return "–"
    m, ci, fail = c
    digits = 2 if m < 0.1 else 1
    text = f"{100 * m:.{digits}f}" + ("" if np.isnan(ci) else f" ± {100 * ci:.{digits}f}")
    return text + (f" ({fail:.0%} failed)" if fail > 0 else "")


def combined_table(records: Sequence[EpisodeRecord], scenarios: Sequence[str],
                   rows: Sequence[str] = TABLE_ROWS) -> str:  # fmt: skip
    """Markdown: a row per controller id (agents: ``ppo_<kind>``, its training seeds beside it), a
    column per scenario, RMSE [cm] mean ± 95 % CI (agents: over training seeds; controllers: over
    evaluation seeds) and the failure rate where not 0; ids without records are left out."""
    base = {(r.controller, r.scenario): r for r in summarize([r for r in records if "/" not in r.controller])}
    lines = ["| controller | " + " | ".join(scenarios) + " |", "|---|" + "---:|" * len(scenarios)]
    for name in rows:
        label = f"`{name}`"
        if name.startswith("ppo_"):
            agent = {x["scenario"]: x for x in agent_rows(records, name, scenarios)}
            if not agent:
                continue
            seeds = max(x["seeds"] for x in agent.values())
            cells = [(agent[s]["rmse"], agent[s]["rmse_ci"], agent[s]["failure_rate"]) if s in agent else None
                     for s in scenarios]  # fmt: skip
            label = f"{label} ({seeds} seeds)"
        else:
            cells = [(base[name, s].rmse, base[name, s].rmse_ci, base[name, s].failure_rate)
                     if (name, s) in base else None for s in scenarios]  # fmt: skip
            if all(c is None for c in cells):
                continue
        lines.append(f"| {label} | " + " | ".join(cell(c) for c in cells) + " |")
    return "\n".join(lines)


def flight_rows() -> dict[str, dict[str, float]]:
    """Neural-Fly's flights: method -> scenario -> position RMSE after 3 s [m]."""
    out: dict[str, dict[str, float]] = {}
    with open(FLIGHT_FILE) as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            scen = FLIGHT_CONDITIONS.get(row["condition"], row["condition"])
            out.setdefault(row["method"], {})[scen] = float(row["rmse_cm"]) / 100
    return out


def neural_fly_table(records: Sequence[EpisodeRecord], rows: Sequence[str] = TABLE_ROWS) -> list[str]:
    """Markdown lines: the ``neural_fly`` suite's table (every evaluated design and agent), then
    Neural-Fly's own flights on the same figure-8 and tunnel winds as a scale reference."""
    scenarios = [s for s in SUITES["neural_fly"] if any(r.scenario == s for r in records)]
    if not scenarios:
        return []
    lines = [combined_table(records, scenarios, rows), "",
             "Neural-Fly's real flights (O'Connell et al., Science Robotics 2022: their released logs on this "
             "figure-8 in their wind tunnel, with this benchmark's statistic) -- **another vehicle in real air**, a "
             "scale reference, not a like-for-like comparison:", "",
             "| flight (Neural-Fly's logs) | " + " | ".join(scenarios) + " |",
             "|---|" + "---:|" * len(scenarios)]  # fmt: skip
    for method, by_scen in flight_rows().items():
        lines.append(f"| {method} | " + " | ".join(f"{100 * by_scen[s]:.1f}" if s in by_scen else "–"
                                                    for s in scenarios) + " |")  # fmt: skip
    return lines


def budget_table(trained: Sequence, timesteps: dict[str, int] | None, vehicle: str = "hummingbird") -> list[str]:
    """Markdown lines: each tuned design's study budget on ``vehicle`` (``baselines/tuned/``) beside
    each agent kind's training budget (``trained``: :class:`quad_env.bench.training.Trained` runs),
    in env steps and wall time; ``timesteps`` None: saved agents, budgets unknown here."""
    from baselines.tuning import SPACES, load

    lines = ["| design or agent | how | env steps | wall time [s] |", "|---|---|---:|---:|"]
    for name in SPACES:
        b = load(name, vehicle=vehicle)["budget"]
        lines.append(f"| `{name}` | TPE, {b['trials']} trials x {b['episodes_per_trial']} episodes, {b['workers']} "
                     f"workers | {b['env_steps']:,} | {b['wall_s']:.0f} |")  # fmt: skip
    from agents.config import TrainConfig

    for kind in dict.fromkeys(t.kind for t in trained):
        walls = [t.wall_s for t in trained if t.kind == kind]
        config = None if timesteps is None else TrainConfig.of(kind)  # saved agents: budgets unknown here
        how = "PPO" if config is None or config.imitation is None else f"cloning `{config.imitation.expert}`, PPO"
        steps = "–" if config is None else f"{timesteps[kind] + config.cloning_steps:,}"
        wall = "–" if all(np.isnan(walls)) else f"{np.nanmean(walls):.0f}"
        lines.append(f"| `ppo_{kind}` | {how}, {len(walls)} seed(s) | {steps} each | {wall} each |")
    return lines


def crash_table(records: Sequence[EpisodeRecord], n: int) -> list[str]:
    """Markdown rows: per controller (agents: per kind, each training seed's rate listed) the failed
    episodes of ``n`` seeds of one scenario and the RMSE [cm] of the episodes that flew."""
    lines = ["| controller | failed | failure rate | RMSE of the survivors [cm] |", "|---|---:|---:|---:|"]
    groups: dict[str, dict[str, list[EpisodeRecord]]] = {}
    for r in records:
        kind, _, seed = r.controller.partition("/")
        groups.setdefault(kind, {}).setdefault(seed, []).append(r)
    for kind, by_seed in groups.items():
        eps = [r for rs in by_seed.values() for r in rs]
        failed = sum(r.failed for r in eps)
        flew = [r.rmse for r in eps if not r.failed]
        rmse = f"{100 * np.mean(flew):.1f}" if flew else "–"
        if len(by_seed) > 1:
            per = ", ".join(f"{100 * np.mean([r.failed for r in rs]):.0f}" for _, rs in sorted(by_seed.items()))
            lines.append(f"| {kind} ({len(by_seed)} seeds × {n}) | {failed} of {len(eps)} | "
                         f"{failed / len(eps):.1%} (per seed: {per} %) | {rmse} |")  # fmt: skip
        else:
            lines.append(f"| {kind} | {failed} of {len(eps)} | {failed / len(eps):.0%} | {rmse} |")
    return lines


def summary_plot(records: Sequence[EpisodeRecord], scenarios: Sequence[str], path: Path) -> None:
    """Bars per design and per agent kind (agents: mean and 95 % CI over training seeds)."""
    from quad_env.bench.reports import plot_rmse_bars

    bars: dict[str, dict[str, tuple[float, float]]] = {}
    for r in summarize([r for r in records if "/" not in r.controller]):
        bars.setdefault(r.controller, {})[r.scenario] = (r.rmse, r.rmse_ci)
    for label in dict.fromkeys(r.controller.split("/")[0] for r in records if "/" in r.controller):
        rows = agent_rows(records, label, scenarios)
        seeds = max((x["seeds"] for x in rows), default=0)
        bars[f"{label} ({seeds} seeds)"] = {x["scenario"]: (x["rmse"], x["rmse_ci"]) for x in rows}
    plot_rmse_bars(bars, scenarios, path, "position RMSE after 3 s (agents: mean and 95 % CI over training seeds)")
