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
