"""Bootstrapping a direct agent by cloning a design (:mod:`agents.imitation`): the expert flies the
agent's own envs as it flies alone, the clone of the nominal flight is exact, DAgger's rounds
label the clone's own flights, the critic's warm-up leaves the actor as cloned, and the kind
trains, saves and loads."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import run

import quad_env  # noqa: F401
from agents.config import TrainConfig
from agents.imitation import CriticWarmup, DesignExpert, actor_parameters, clone, dagger, rollouts
from agents.policy import AgentPolicy, load_policy
from agents.runs import make_io, make_vec_env
from agents.train import new_model
from baselines import make_controller
from quad_env.bench.evaluation import evaluate

KIND = "direct_bootstrapped"


def _model(tmp_path, scenario: str = "nominal", n_envs: int = 4, **sets):
    cfg = TrainConfig.of(KIND, {"ppo.n_envs": n_envs, "env.scenario": scenario, "run.runs_dir": str(tmp_path),
                                **sets})  # fmt: skip
    _, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    return cfg, model, venv, meta


def test_the_config_clones_a_design_into_a_direct_agent_only():
    """The section is checked like every other; the envs fly with the expert's env arguments."""
    cfg = TrainConfig.of(KIND)
    assert cfg.mode == "direct" and cfg.imitation.expert == "kalman"
    assert cfg.flight_env_kwargs() == make_controller("kalman").env_kwargs()
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    assert "imitation" not in TrainConfig.of("direct").to_dict()  # the other kinds' keys are as they were
    for sets, message in (({"imitation.expert": "linear_error"}, "own estimator"),
                          ({"imitation.expert": "se3"}, "a residual can ride on"),
                          ({"imitation.rounds": -1}, "rounds >= 0"),
                          ({"imitation.stepz": 3}, "unknown keys")):  # fmt: skip
        with pytest.raises((ValueError, TypeError), match=message):
            TrainConfig.of(KIND, sets)
    with pytest.raises(ValueError, match="residual agent starts at its base already"):
        TrainConfig.from_dict({"kind": "residual", "imitation": TrainConfig.of(KIND).to_dict()["imitation"]})


def test_the_expert_flies_the_agent_envs_as_it_flies_alone(tmp_path):
    """Through the agent's direct action map the expert's labels are its own actions on the
    observations it met: a fresh design fed the recorded observations commands the same v."""
    cfg, model, venv, meta = _model(tmp_path, scenario="hard")
    demos = rollouts(venv, DesignExpert("kalman", venv), 60)
    expert = make_controller("kalman")
    env_dim, high = meta["env_dim"], np.asarray(meta["action_high"])
    obs = demos.obs.reshape(60, 4, -1)[:, :, :env_dim].astype(np.float64)
    labels = demos.actions.reshape(60, 4, 3)
    expert.reset()
    for t in range(60):
        np.testing.assert_allclose(labels[t], np.clip(expert.act(obs[t]) / high, -1, 1), rtol=1e-6, atol=1e-7)


def test_the_clone_of_the_nominal_flight_is_exact(tmp_path):
    """On the nominal model the design is a linear law of the errors (its estimates zero), which
    the linear actor represents: the regression's error vanishes and the clone flies as the
    design (measured 0.007 against 0.006 cm)."""
    cfg, model, venv, meta = _model(tmp_path, n_envs=16, **{"actor.history": 0})
    demos = rollouts(venv, DesignExpert("kalman", venv), 150)
    losses = clone(model, venv, demos, epochs=300, learning_rate=3e-3, batch_size=600)
    assert losses[-1] < 1e-6 * losses[0]
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    (a,) = evaluate(agent, "a", ["nominal"], 1, env_kwargs=meta["env_kwargs"])
    (b,) = evaluate(make_controller("kalman"), "b", ["nominal"], 1)
    assert a.rmse < 2e-4 and abs(a.rmse - b.rmse) < 1e-4


def test_dagger_labels_the_clones_own_flights(tmp_path):
    """A round flown by the clone is labelled by the expert's v on the clone's trajectory, its
    estimator told the v the plant got (here a zero actor's: v = 0, so the trajectory is not the
    expert's); each round adds as many steps, continuing the episodes."""
    cfg, model, venv, meta = _model(tmp_path, scenario="hard")
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
    flown = rollouts(venv, DesignExpert("kalman", venv), 40, learner=model)
    env_dim, high = meta["env_dim"], np.asarray(meta["action_high"])
    obs = flown.obs.reshape(40, 4, -1)[:, :, :env_dim].astype(np.float64)
    labels = flown.actions.reshape(40, 4, 3)
    expert = make_controller("kalman")
    expert.reset()
    for t in range(40):
        np.testing.assert_allclose(labels[t], np.clip(expert.act(obs[t]) / high, -1, 1), rtol=1e-6, atol=1e-7)
        expert.finish(np.zeros((4, 3)), obs[t])  # what the plant got
    assert np.abs(obs[-1, :, :3]).max() > 0.05  # the zero actor's flight left the reference
    rounds = dagger(model, venv, DesignExpert("kalman", venv), 20, 2, 2, 1e-3)
    assert [r["env_steps"] for r in rounds] == [80, 160, 240]
    assert (venv.venv.venv._steps == 60).all()  # the rounds continued the episodes: one reset, 3 x 20 steps


def test_the_critic_warmup_freezes_the_actor(tmp_path):
    """The first PPO updates change the critic and leave every actor parameter as cloned (and so
    the deterministic actions on a fixed batch, whatever the list of parameters says); the updates
    after change the actor too."""
    cfg, model, venv, meta = _model(tmp_path)
    model.learn(total_timesteps=2 * 128, callback=CriticWarmup(2))
    batch = np.random.default_rng(0).normal(size=(8, model.observation_space.shape[0])).astype(np.float32)
    acted = model.predict(batch, deterministic=True)[0]
    before = [p.detach().clone() for p in actor_parameters(model.policy)]
    assert all(p.requires_grad for p in actor_parameters(model.policy))  # released at the end
    value = model.policy.value_net.weight.detach().clone()
    model.learn(total_timesteps=2 * 128, callback=CriticWarmup(2), reset_num_timesteps=True)
    assert all(torch.equal(a, b) for a, b in zip(before, actor_parameters(model.policy), strict=True))
    np.testing.assert_array_equal(model.predict(batch, deterministic=True)[0], acted)
    assert not torch.equal(value, model.policy.value_net.weight)
    model.learn(total_timesteps=128, callback=CriticWarmup(0))
    assert not all(torch.equal(a, b) for a, b in zip(before, actor_parameters(model.policy), strict=True))
    assert not np.array_equal(model.predict(batch, deterministic=True)[0], acted)


@pytest.mark.slow
def test_the_bootstrapped_kind_trains_saves_and_loads(tmp_path):
    """``train --kind direct_bootstrapped`` clones, records the cloning and loads as a controller
    flying with the expert's env arguments."""
    runs = tmp_path / "runs"
    run("scripts/train.py", "--kind", KIND, "--n-envs", "4", "--set", "imitation.steps=20", "--set",
        "imitation.rounds=1", "--eval-freq", "0", "--checkpoint-freq", "0", "--runs-dir", str(runs),
        "--no-progress")  # fmt: skip
    (run_dir,) = runs.iterdir()
    import yaml

    cloned = yaml.safe_load((run_dir / "imitation.yaml").read_text())
    assert cloned["expert"] == "kalman" and [r["env_steps"] for r in cloned["rounds"]] == [80, 160]
    assert "cloning kalman: 160 env steps" in (run_dir / "train_time.txt").read_text()
    agent = load_policy(run_dir / "final_model.zip")
    import json

    assert agent.env_kwargs() == json.loads(json.dumps(TrainConfig.of(KIND).flight_env_kwargs()))
