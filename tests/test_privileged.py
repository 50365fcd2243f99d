"""The privileged bound: what it reads is the truth (the observation before the noise, the
disturbance of the last step, the delay), it flies only where it is bound to an env, and the
benchmark reports it as a bound (the gap table) and never as a design in the verdict."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import quad_env  # noqa: F401 - registers the ids
from baselines import make_controller
from quad_env.bench.evaluation import eval_seeds, run_seeds
from quad_env.bench.presets import BOUNDS, FAMILIES
from quad_env.bench.stats import SummaryRow
from quad_env.bench.verdict import best_designs, gap_table
from quad_env.tasks import OBS


def _flown(scenario: str, steps: int, **kwargs) -> tuple[object, gym.Env, list[np.ndarray]]:
    """The bound flown ``steps`` agent steps from seed 3; the disturbance it cancelled per step."""
    c = make_controller("privileged", **kwargs)
    env = gym.make("quad_env/Track-v2", scenario=scenario, **c.env_kwargs())
    obs, _ = env.reset(seed=3)
    c.bind(env)
    c.reset()
    seen = []
    for _ in range(steps):
        action, _ = c.predict(obs)
        obs, _, terminated, _, _ = env.step(action)
        assert not terminated
        seen.append(None if c.d_hat is None else c.d_hat.copy())
    return c, env, seen


def test_the_true_observation_is_the_observation_without_its_noise():
    env = gym.make("quad_env/Track-v2", scenario="noise")
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.true_observation()
    obs, _ = env.reset(seed=1)
    true = env.unwrapped.true_observation()
    assert not np.array_equal(obs, true.astype(np.float32))
    assert np.abs(obs - true).max() < 1.0  # the noise model's scale (0.2 m/s^3 at most per column)
    clean = gym.make("quad_env/Track-v2")
    obs, _ = clean.reset(seed=1)
    obs, *_ = clean.step(np.zeros(3, dtype=np.float32))
    np.testing.assert_array_equal(obs, clean.unwrapped.true_observation().astype(np.float32))


def test_the_disturbance_it_reads_is_zero_on_the_nominal_model_and_the_payload_push_under_payload():
    """The step mean of d from the true velocities (Hermite rule): zero to 1e-6 m/s^2 in x/y on the
    nominal model (1e-4 in z, where the layer's v_z filter makes e_a no polynomial); with +30 %
    mass the vertical push (1/1.3 - 1)(a_z + g) of the model's thrust to 1 %."""
    _, _, seen = _flown("nominal", 100)
    d = np.abs(np.array(seen[2:]))
    assert d[:, :2].max() < 1e-6 and d[:, 2].max() < 1e-4
    c, env, seen = _flown("payload", 200)
    y = env.unwrapped.true_observation()
    a_z = y[OBS.e_a][2] + y[OBS.ref_acc][2]
    push = (1.0 / 1.3 - 1.0) * (a_z + 9.81)
    assert seen[-1][2] == pytest.approx(push, rel=0.01)


def test_it_flies_only_bound_and_one_env_at_a_time():
    c = make_controller("privileged")
    env = gym.make("quad_env/Track-v2", **c.env_kwargs())
    obs, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="bind"):
        c.predict(obs)
    c.bind(env)
    with pytest.raises(ValueError, match="one env at a time"):
        c.predict(np.stack([obs, obs]))
    with pytest.raises(ValueError, match="rate_smoothing"):
        make_controller("privileged", fast={"rate_smoothing": 0.0})


def test_the_smith_predictor_removes_the_delay():
    """baselines/privileged.py: the bound flies ``delay`` at 0.00 cm with its prediction, 0.08 without."""
    seeds = eval_seeds(3)
    with_, without = (np.mean([r.rmse for r in run_seeds(make_controller("privileged", predict_delay=p), "delay",
                                                         seeds, "quad_env/Track-v2", None, 3.0, "b")])
                      for p in (True, False))  # fmt: skip
    assert with_ < 5e-5 and 0.0007 < without < 0.0009


def _row(controller: str, scenario: str, rmse: float) -> SummaryRow:
    return SummaryRow(controller, scenario, 10, rmse, 1e-4, rmse, 1e-4, rmse, 0.0, "-", 0.0, 0.0)


def test_the_bound_is_no_design_of_the_verdict_and_the_gap_table_measures_against_it():
    assert not set(BOUNDS) & set(FAMILIES)
    rows = [_row("kalman", "a", 0.08), _row("indi", "a", 0.10), _row("pid", "a", 0.20), _row("privileged", "a", 0.04),
            _row("kalman", "b", 0.010), _row("privileged", "b", 0.0098)]  # fmt: skip
    assert best_designs(rows)["a"].controller == "kalman"
    agents = {"residual": [{"scenario": "a", "rmse": 0.06}, {"scenario": "b", "rmse": 0.01}]}
    lines = gap_table(rows, agents, "privileged")
    text = "\n".join(lines)
    assert "| best hand design [cm] | `kalman` 8.00 | `kalman` 1.00 |" in text
    assert "| `privileged` [cm] | 4.00 | 0.98 |" in text
    # a: (8 - 6) / (8 - 4) = 50 %; indi (8 - 10) / 4 = -50 %; b: a 0.02 cm gap is below the floor
    assert "| `ppo_residual` | 50 % | – |" in text and "| `indi` | -50 % | – |" in text
    assert "| `kalman` | 0 % | – |" in text and "| `pid` | < -100 % | – |" in text
    assert gap_table(rows, agents, "nobody") == []
