"""Statistics of evaluation records: means with Student-t confidence intervals, CVaR, summary rows.

Baselines are deterministic given the seed, so their intervals are over evaluation episodes;
agents are summarised per training seed first and their intervals are over training seeds
(``scripts/benchmark.py``).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from quad_env.bench.evaluation import EpisodeRecord

# Two-sided 95 % Student-t quantiles t_{0.975, df} for df = 1..30 (beyond: an expansion).
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
         2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
         2.052, 2.048, 2.045, 2.042)  # fmt: skip


def mean_ci95(x: Sequence[float]) -> tuple[float, float]:
    """Mean and half-width of its 95 % Student-t confidence interval (nan half-width for n < 2)."""
    a = np.asarray(x, dtype=float)
    if len(a) == 0:
        return math.nan, math.nan
    if len(a) < 2:
        return float(a.mean()), math.nan
    df = len(a) - 1
    if df <= len(_T975):
        t = _T975[df - 1]
    else:  # Cornish-Fisher expansion of the t quantile around the normal's 1.959964
        z = 1.959964
        t = z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)
    return float(a.mean()), float(t * a.std(ddof=1) / math.sqrt(len(a)))


def cvar(x: Sequence[float], alpha: float = 0.2) -> float:
    """Mean of the worst ``alpha`` fraction (at least one) of the values."""
    a = np.sort(np.asarray(x, dtype=float))[::-1]
    k = max(1, math.ceil(alpha * len(a)))
    return float(a[:k].mean())


@dataclass
class SummaryRow:
    controller: str
    scenario: str
    episodes: int
    rmse: float
    rmse_ci: float
    max_error: float
    max_error_ci: float
    cvar20_rmse: float
    failure_rate: float
    failures: str
    saturation: float
    effort: float


class Summary(list):
    """The rows of :func:`summarize` (a list of :class:`SummaryRow`, in metres and fractions), which
    prints as the CLI's table in cm (:func:`quad_env.bench.tables.summary_table`)."""

    def to_markdown(self) -> str:
        """The markdown table (RMSE and max error in cm, mean ± 95 % CI, CVaR, failures)."""
        from quad_env.bench.tables import summary_table

        return summary_table(self)

    def __str__(self) -> str:
        return self.to_markdown()


def summarize(records: Sequence[EpisodeRecord]) -> Summary:
    """One row per (controller, scenario), in first-seen order; ``print`` shows them as a table in cm,
    the rows keep SI units (``row.rmse`` [m])."""
    groups: dict[tuple[str, str], list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault((r.controller, r.scenario), []).append(r)
    rows = Summary()
    for (ctrl, scen), rs in groups.items():
        rm, rci = mean_ci95([r.rmse for r in rs])
        mm, mci = mean_ci95([r.max_error for r in rs])
        reasons = Counter(r.termination_reason for r in rs if r.failed)
        rows.append(
            SummaryRow(
                controller=ctrl,
                scenario=scen,
                episodes=len(rs),
                rmse=rm,
                rmse_ci=rci,
                max_error=mm,
                max_error_ci=mci,
                cvar20_rmse=cvar([r.rmse for r in rs]),
                failure_rate=sum(r.failed for r in rs) / len(rs),
                failures=", ".join(f"{k}: {v}" for k, v in sorted(reasons.items())) or "-",
                saturation=float(np.mean([r.saturation for r in rs])),
                effort=float(np.mean([r.effort for r in rs])),
            )
        )
    return rows
