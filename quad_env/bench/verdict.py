"""The benchmark's verdict: each agent kind against the best tuned hand design of each scenario and
against the design it rides on, better, level or worse by one stated rule (:data:`MIN_DIFFERENCE`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from quad_env.bench.presets import FAMILIES, PHYSICS_RATE
from quad_env.bench.stats import SummaryRow

#: The smallest difference the verdict calls better or worse: a relative and an absolute floor
#: [m] (the larger applies); below it two designs are "level" however narrow their CIs.
MIN_DIFFERENCE = (0.02, 0.0005)


def rule() -> str:
    """The verdict's rule in one sentence, for the report."""
    rel, floor = MIN_DIFFERENCE
    return (f"Better or worse: 95 % CIs apart and a difference of at least {rel:.0%} of the design's RMSE and "
            f"{100 * floor:.2f} cm; otherwise level.")  # fmt: skip


def compare(rows: Sequence[dict], ref: Mapping[str, Any]) -> tuple[list[str], list[str], list[str], list[str]]:
    """(cells, better, level, worse): each agent row against the design row ``ref[scenario]``,
    better or worse where the 95 % CIs are apart *and* the means differ by at least
    :data:`MIN_DIFFERENCE` (2 % of the design's mean, at least 0.05 cm)."""
    rel, floor = MIN_DIFFERENCE
    cells, better, level, worse = [], [], [], []
    for x in rows:
        b = ref[x["scenario"]]
        cells.append(f"{x['scenario']} {100 * x['rmse']:.2f} vs {b.controller} {100 * b.rmse:.2f} cm"
                     + (f" ({x['failure_rate']:.0%} failed)" if x["failure_rate"] else ""))  # fmt: skip
        if np.isnan(x["rmse_ci"]):
            continue
        lo, hi = x["rmse"] - x["rmse_ci"], x["rmse"] + x["rmse_ci"]
        meaningful = abs(x["rmse"] - b.rmse) >= max(rel * b.rmse, floor)
        if meaningful and hi < b.rmse - b.rmse_ci:
            better.append(x["scenario"])
        elif meaningful and lo > b.rmse + b.rmse_ci:
            worse.append(x["scenario"])
        else:
            level.append(x["scenario"])
    return cells, better, level, worse


def best_designs(design_rows: Sequence[SummaryRow]) -> dict[str, SummaryRow]:
    """Scenario -> the best tuned hand design's row there: the lowest mean RMSE after 3 s among
    :data:`~quad_env.bench.presets.FAMILIES` but the physics-rate bounds, failures counted in it."""
    best: dict[str, SummaryRow] = {}
    for r in design_rows:
        eligible = r.controller in FAMILIES and r.controller not in PHYSICS_RATE
        if eligible and (r.scenario not in best or r.rmse < best[r.scenario].rmse):
            best[r.scenario] = r
    return best


def verdict(design_rows: Sequence[SummaryRow], agents: Mapping[str, list[dict]],
            bases: Mapping[str, str | None] | None = None) -> list[str]:  # fmt: skip
    """Markdown lines: each agent kind (``agents``: kind -> its rows of
    :func:`quad_env.bench.tables.agent_rows`) against :func:`best_designs` and, where ``bases``
    names one for its kind, against the hand design it rides on. With one training seed an agent's
    CI is undefined, and the lines say so instead of counting scenarios."""
    best = best_designs(design_rows)
    lines = []
    for kind, rows in agents.items():
        rows = [x for x in rows if x["scenario"] in best]
        if not rows:
            continue
        failing = [x["scenario"] for x in rows if x["failure_rate"] > 0]
        fail_text = f"; failed episodes in {', '.join(failing)}" if failing else "; no failed episode"
        refs: list[tuple[str, Mapping[str, Any]]] = [("the best tuned hand design of each scenario", best)]
        base = (bases or {}).get(kind)
        if base is not None and base != "linear_error":
            own = {r.scenario: r for r in design_rows if r.controller == base}
            if all(x["scenario"] in own for x in rows):
                refs.append((f"its base `{base}`", own))
        for what, ref in refs:
            cells, better, level, worse = compare(rows, ref)
            if any(np.isnan(x["rmse_ci"]) for x in rows):
                lines.append(f"- {kind} against {what}: fewer than 2 training seeds, so its CI is undefined and no "
                             f"scenario is called better or worse{fail_text}. " + "; ".join(cells))  # fmt: skip
            else:
                lines.append(f"- {kind} against {what}: better (CIs apart) in {', '.join(better) or 'none'}, "
                             f"level in {', '.join(level) or 'none'}, worse in {', '.join(worse) or 'none'} "
                             f"of {len(rows)}{fail_text}. " + "; ".join(cells))  # fmt: skip
    return lines


def gap_table(design_rows: Sequence[SummaryRow], agents: Mapping[str, list[dict]], bound: str) -> list[str]:
    """Markdown lines: per scenario the best tuned hand design (:func:`best_designs`), the
    privileged bound ``bound``'s RMSE, and the share of the gap between the two that each family
    and agent kind closes, 100 (best - x) / (best - bound) % (0: as the best design, 100: at the
    bound, negative: worse than the best design; below -100 % written "< -100 %", worse than the best
    design by more than the whole gap); "–" where the gap is below the verdict's floor
    (:data:`MIN_DIFFERENCE`), so there is nothing to close. [] without the bound's rows."""
    best = best_designs(design_rows)
    ref = {r.scenario: r for r in design_rows if r.controller == bound}
    scenarios = [s for s in best if s in ref]
    if not scenarios:
        return []
    rel, floor = MIN_DIFFERENCE
    gap = {s: best[s].rmse - ref[s].rmse for s in scenarios}
    failed = {s: f" ({ref[s].failure_rate:.0%} failed)" if ref[s].failure_rate else "" for s in scenarios}
    lines = ["| | " + " | ".join(scenarios) + " |", "|---|" + "---:|" * len(scenarios),
             "| best hand design [cm] | " + " | ".join(f"`{best[s].controller}` {100 * best[s].rmse:.2f}"
                                                   for s in scenarios) + " |",
             f"| `{bound}` [cm] | " + " | ".join(f"{100 * ref[s].rmse:.2f}{failed[s]}"
                                                for s in scenarios) + " |"]  # fmt: skip
    rows = {r.controller: {x.scenario: x.rmse for x in design_rows if x.controller == r.controller}
            for r in design_rows if r.controller in FAMILIES and r.controller not in PHYSICS_RATE}  # fmt: skip
    rows.update({f"ppo_{kind}": {x["scenario"]: x["rmse"] for x in xs} for kind, xs in agents.items() if xs})
    for name, rmse in rows.items():
        share = {s: 100 * (best[s].rmse - rmse[s]) / gap[s] for s in scenarios if s in rmse}
        cells = ["–" if s not in rmse or gap[s] < max(rel * best[s].rmse, floor)
                 else "< -100 %" if share[s] < -100 else f"{round(share[s])} %" for s in scenarios]  # fmt: skip
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return lines
