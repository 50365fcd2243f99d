"""The recurrent residual (sb3-contrib's RecurrentPPO, :mod:`agents.recurrent_policy`): exactly
zero for zero estimates whatever its weights, its memory carried and reset by the controller
interface, and a run that trains, saves and loads as the memoryless kinds do."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import run

import quad_env  # noqa: F401
from agents.config import TrainConfig
from agents.policy import AgentPolicy, load_policy
from agents.runs import make_io, make_vec_env
from agents.train import new_model
from baselines import make_controller
from quad_env.bench.evaluation import eval_seeds, evaluate, run_episode, run_episodes

EXPERIMENT = "experiments/agents/residual-recurrent.yaml"


def _model(tmp_path, scale: float | None = None):
    """A fresh recurrent residual on ``kalman`` (one env); ``scale``: its LSTM and head weights
    drawn N(0, scale^2) (None: as built)."""
    cfg = TrainConfig.of("residual", {"actor.name": "recurrent", "ppo.n_envs": 1, "run.runs_dir": str(tmp_path),
                                      "ppo.policy_kwargs.lstm_hidden_size": 16})  # fmt: skip
    io, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    if scale is not None:
        torch.manual_seed(0)
        with torch.no_grad():
            for p in [*model.policy.lstm_actor.parameters(), *model.policy.action_net.parameters()]:
                p.normal_(0.0, scale)
    return model, venv, meta


def test_zero_estimates_give_a_zero_residual_whatever_the_weights(tmp_path):
    """Bias-free LSTM and head: zero input from the zero state stays exactly zero over a whole
    sequence (every gate 1/2, the cell input 0), for weights far from any training's; a nonzero
    estimate does act."""
    model, _, meta = _model(tmp_path, scale=3.0)
    policy = model.policy
    assert policy.lstm_actor.bias is False and policy.action_net.bias is None
    (start, stop) = policy.actor_columns
    obs = np.zeros((4, policy.observation_space.shape[0]), dtype=np.float32)
    obs[:, :start] = np.random.default_rng(0).normal(size=(4, start))  # what only the critic reads
    state, starts = None, np.ones(4, dtype=bool)
    for _ in range(50):
        a, state = model.predict(obs, state=state, episode_start=starts, deterministic=True)
        starts[:] = False
        assert np.all(a == 0.0) and np.all(state[0] == 0.0) and np.all(state[1] == 0.0)
    obs[:, start] = 0.5
    a, _ = model.predict(obs, state=state, episode_start=starts, deterministic=True)
    assert np.abs(a).min() > 1e-3


def test_a_recurrent_residual_keeps_the_nominal_precision_and_acts_in_wind(tmp_path):
    """At the default initialisation's scale (U(-1/4, 1/4) for width 16) and random weights of that
    size, the nominal figure-8 is its base's to 1e-5 relative (measured 3.8e-6: the estimates are
    ~1e-8 m/s^2 there, float32, as for the memoryless residuals' 3.7e-5); a constant wind moves it."""
    model, venv, meta = _model(tmp_path, scale=0.25)
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    assert agent.recurrent
    (a,) = evaluate(agent, "x", ["nominal"], 1)
    (b,) = evaluate(make_controller("kalman"), "x", ["nominal"], 1)
    assert abs(a.rmse - b.rmse) < 1e-5 * b.rmse
    with torch.no_grad():
        model.policy.action_net.weight.normal_(0.0, 3.0)
    (c,) = evaluate(agent, "x", ["wind_constant_8.5"], 1)
    (d,) = evaluate(make_controller("kalman"), "x", ["wind_constant_8.5"], 1)
    assert abs(c.rmse - d.rmse) > 0.05 * d.rmse


@pytest.mark.slow
def test_the_recurrent_experiment_trains_saves_and_loads(tmp_path):
    """The recorded configuration trains (RecurrentPPO), its zip loads as a recurrent controller,
    and its memory is the episode's: batched evaluation equals episode by episode, and a reset
    controller flies the same episode again."""
    runs = tmp_path / "runs"
    run("scripts/train.py", "--config", EXPERIMENT, "--timesteps", "2048", "--n-envs", "2", "--eval-freq", "0",
        "--checkpoint-freq", "0", "--runs-dir", str(runs), "--no-progress")  # fmt: skip
    (run_dir,) = runs.iterdir()
    agent = load_policy(run_dir / "final_model.zip")
    assert type(agent.model).__name__ == "RecurrentPPO" and agent.recurrent
    seeds = eval_seeds(2)
    batched = run_episodes(agent, "hard", seeds, env_kwargs=None, name="r")
    import gymnasium as gym

    env = gym.make("quad_env/Track-v2", scenario="hard", **agent.env_kwargs())
    single = [run_episode(agent, env, s) for s in seeds]
    again = run_episode(agent, env, seeds[0])
    np.testing.assert_allclose([r.rmse for r in batched], [r.rmse for r in single], rtol=1e-5)
    assert again.rmse == single[0].rmse
