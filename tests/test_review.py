"""The floor an expert's review of the hand designs found, held as a property of the code.

The review read each design against its paper and changed a few lines through the public classes: a
tilt limit on INDI's commanded force, the known drag fed forward in INDI (INDI on the unknown part
only) and in L1's baseline, a bias-rate state and the dynamic cancellation in the Kalman designs, a
bank of the low noise scales for the adaptive one (whose delay hypotheses are a switch too). Each of
those is now a structural feature of every design it applies to, with a switch
(``baselines.SWITCHES``); a design is done only if none of its few-line variants beats it by the
rule the designs are tuned by (``quad_env.bench.tuning``: fewer failed screen points first): a
variant that fails no more screen points than the shipped design must not have a lower RMSE, on the
fixed evaluation seeds, in nominal and the sinusoidal 8.5 m/s wind (10 seeds) and ``hard`` (100),
with a 2 % margin (the variants are deterministic, so a real loss is no rounding); and every family
flies ``hard`` with 0 of 100 failed (a family that does not yet is an expected failure,
:data:`SHORT`, strict: it fails the run once it holds). The measured figures: docs/review.md.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from baselines import make_controller
from quad_env.bench.evaluation import eval_seeds, run_episodes

#: Per family: the shipped design and its few-line variants (controller ids, or (id, kwargs items)).
VARIANTS = {
    "indi": ["indi_no_guard", "indi_no_drag_feedforward"],
    "l1": ["l1_no_guard", "l1_no_drag_feedforward"],
    "se3": ["se3_no_guard", "se3_no_drag_feedforward"],
    "pid": ["pid_no_guard", "pid_no_drag_feedforward"],
    "kalman": ["kalman_no_rate"],
    "kalman_adaptive": [
        "kalman_adaptive_no_rate",
        "kalman_adaptive_no_delay",
        "kalman_adaptive_no_delay_prediction",
        ("kalman_adaptive", (("noise_scales", (0.05, 0.25, 1.0)),)),
    ],
    "linear_error_observer_tuned": [],
}
#: (scenario, evaluation seeds) of the comparison.
CASES = (("nominal", 10), ("wind_sinusoidal_8.5", 10), ("hard", 100))


@functools.cache
def _scores(spec: str | tuple[str, tuple]) -> dict[str, tuple[float, int]]:
    """(mean RMSE [m], failures) per case of the design ``spec``."""
    name, kwargs = (spec, {}) if isinstance(spec, str) else (spec[0], dict(spec[1]))
    out = {}
    for scenario, n in CASES:
        ctrl = make_controller(name, **kwargs)
        records = run_episodes(ctrl, scenario, eval_seeds(n), name=name)
        out[scenario] = (float(np.mean([r.rmse for r in records])), sum(r.failed for r in records))
    return out


@functools.cache
def _screen_failed(spec: str | tuple[str, tuple]) -> int:
    """How many of the tuning's robustness-screen points the design ``spec`` fails."""
    from quad_env.bench import tuning

    name, kwargs = (spec, ()) if isinstance(spec, str) else spec
    trial = tuning.Trial(name, tuple(kwargs), (tuning.TUNE_SEED_BASE,))
    return len(tuning.run_trial(trial).stress_failed)


#: The families that do not yet hold the floor, and what they miss (docs/review.md).
SHORT: dict[str, str] = {}
#: The families a few-line variant still beats, and where.
BEATEN = {"kalman_adaptive": "its no-rate variant flies hard at 7.34 cm against 8.43 (both predict through the delay)"}


def _family(family: str, expected: dict[str, str]) -> pytest.param:
    """The family as a parameter: in its own xdist group (both tests of a family run on one worker,
    so :func:`_scores`' cache evaluates its design once; ``--dist loadgroup``), an expected failure
    where ``expected`` names it."""
    marks = [pytest.mark.xdist_group(family)]
    if family in expected:
        marks.append(pytest.mark.xfail(strict=True, reason=expected[family]))
    return pytest.param(family, marks=marks)


@pytest.mark.slow
@pytest.mark.parametrize("family", [_family(f, SHORT) for f in VARIANTS])
def test_every_family_flies_hard_without_a_failure(family):
    failures = _scores(family)["hard"][1]
    assert failures == 0, f"{family} fails {failures} of 100 hard episodes"


@pytest.mark.slow
@pytest.mark.parametrize("family", [_family(f, BEATEN) for f in VARIANTS])
def test_no_family_is_beaten_by_its_own_few_line_variant(family):
    shipped, screen = _scores(family), _screen_failed(family)
    for variant in VARIANTS[family]:
        if _screen_failed(variant) > screen:
            continue  # the rule ranks it below the shipped design whatever its RMSE
        other = _scores(variant)
        for scenario, (rmse, _) in shipped.items():
            assert rmse <= 1.02 * other[scenario][0], (
                f"{family} {100 * rmse:.2f} cm > {variant} {100 * other[scenario][0]:.2f} cm in {scenario}"
            )
