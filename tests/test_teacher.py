"""The privileged teacher and its student (:mod:`agents.imitation`, ``actor.privileged_actor``):
the vector env's observations without noise, the teacher's block (zero on the nominal plant, the
error of its base's estimate elsewhere), a zero teacher that is its base and flies only where it reads the
truth, followers in lockstep with the agent's I/O, and a student that reads no privileged input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml
from conftest import run

import quad_env  # noqa: F401
from agents.config import TrainConfig
from agents.policy import AgentPolicy, load_policy
from agents.runs import make_io, make_vec_env
from agents.train import new_model
from agents.wrappers import AgentEnv
from baselines import make_controller
from quad_env.bench.evaluation import evaluate
from quad_env.plant import PRIVILEGED, PRIVILEGED_NOMINAL
from quad_env.vector import QuadVectorEnv


def test_the_vector_env_gives_its_observations_without_noise():
    """``true_obs`` is each env's observation before its noise (a single env's
    ``true_observation`` on the same seed), ``final_true_obs`` a finished episode's last one."""
    venv = QuadVectorEnv(2, max_episode_steps=3, **{**gym.spec("quad_env/Track-v2").kwargs, "scenario": "noise"})
    single = gym.make("quad_env/Track-v2", scenario="noise")
    obs, _ = venv.reset(seed=[7, 8])
    single.reset(seed=7)
    np.testing.assert_allclose(venv.true_obs[0], single.unwrapped.true_observation(), rtol=1e-6, atol=1e-7)
    assert np.abs(obs[0] - venv.true_obs[0]).max() > 1e-3
    for _ in range(2):
        venv.step(np.zeros((2, 3), dtype=np.float32))
        single.step(np.zeros(3, dtype=np.float32))
        np.testing.assert_allclose(venv.true_obs[0], single.unwrapped.true_observation(), rtol=1e-5, atol=1e-6)
    venv.step(np.zeros((2, 3), dtype=np.float32))  # the third step ends both episodes
    single.step(np.zeros(3, dtype=np.float32))
    np.testing.assert_allclose(venv.final_true_obs[0], single.unwrapped.true_observation(), rtol=1e-5, atol=1e-6)


def _teacher_env(scenario: str) -> AgentEnv:
    cfg = TrainConfig.of("teacher")
    io, meta = make_io(cfg)
    return AgentEnv(gym.make(cfg.env.id, scenario=scenario, **cfg.flight_env_kwargs()), io), meta


def test_the_teacher_reads_the_plant_and_the_error_of_its_base():
    """The block after the estimates: the plant's parameters minus the nominal plant's, then the true
    disturbance of the last step minus what the base cancels (its estimate d_hat) -- zero on the
    nominal model (to 1e-5 m/s^2); with a payload its mass, and an error that vanishes as the base's filter
    converges on the steady push (0.014 m/s^2 of 3.6 after 2 s, the push 0.3 g at the loaded
    hover) but not where the observation is noisy (the base's estimate then scatters)."""
    n = len(PRIVILEGED)
    for scenario in ("nominal", "payload", "payload+noise"):
        env, meta = _teacher_env(scenario)
        obs, _ = env.reset(seed=0)
        for _ in range(100):
            obs, *_ = env.step(np.zeros(3, dtype=np.float32))
        block, io = obs[-(n + 3) :], env.io
        assert meta["obs_dim"] == len(obs) and meta["estimate_columns"][1] == len(obs) - n - 3
        np.testing.assert_allclose(block[n:], io.true_observer.d_raw[0] - io.design.d_hat[0], rtol=1e-5, atol=1e-6)
        if scenario == "nominal":  # the base's estimate there: 2.8e-6 m/s^2
            assert np.abs(block).max() < 1e-5
            continue
        assert block[PRIVILEGED.index("mass_scale")] == pytest.approx(0.3)
        assert io.true_observer.d_raw[0, 2] < -2.0
        if scenario == "payload":
            assert np.abs(block[n:]).max() < 0.05
        else:
            assert np.abs(block[n:]).max() > 0.1


def test_a_zero_teacher_is_its_base_and_flies_only_bound(tmp_path):
    """Untrained (zero output layer) the teacher is `kalman` bit for bit; with weights its block
    moves it where the plant is not nominal and not on the nominal plant; it refuses to fly an env
    it does not read (no bind) or a batch."""
    cfg = TrainConfig.of("teacher", {"ppo.n_envs": 2, "run.runs_dir": str(tmp_path)})
    _, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    assert agent.privileged and not agent.batched
    for scenario in ("nominal", "hard"):
        (a,) = evaluate(agent, "t", [scenario], 1)
        (b,) = evaluate(make_controller("kalman"), "k", [scenario], 1)
        assert a.rmse == b.rmse
    torch.manual_seed(0)
    with torch.no_grad():
        model.policy.action_net.weight.normal_(0.0, 1.0)
    (a,) = evaluate(agent, "t", ["nominal"], 1)
    (k,) = evaluate(make_controller("kalman"), "k", ["nominal"], 1)
    assert abs(a.rmse - k.rmse) < 1e-3 * k.rmse
    (c,) = evaluate(agent, "t", ["hard"], 1)
    assert abs(c.rmse - b.rmse) > 0.05 * b.rmse
    agent.reset()
    with pytest.raises(ValueError, match="one observation at a time"):  # bound, but given a batch
        agent.predict(np.zeros((2, meta["env_dim"]), dtype=np.float32))
    fresh = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    with pytest.raises(ValueError, match="call bind"):
        fresh.predict(np.zeros(meta["env_dim"], dtype=np.float32))


def test_a_follower_steps_in_lockstep_with_the_agent(tmp_path):
    """A follower I/O sees the same flight as the agent's: a copy of the agent's own I/O gives its
    observations bit for bit through autoresets; the teacher's, the privileged block of the same
    envs; both their bases command the agent's v, step for step."""
    cfg = TrainConfig.of("student", {"ppo.n_envs": 3, "env.scenario": "hard"})
    vec = make_vec_env(cfg)
    teacher_io, _ = make_io(TrainConfig.of("teacher"))
    vec.followers = [make_io(cfg)[0], teacher_io]
    vec.venv.max_episode_steps = 7
    obs = vec.reset()
    rng = np.random.default_rng(0)
    for _ in range(16):
        np.testing.assert_array_equal(vec.follower_obs[0], obs)
        priv = vec.follower_obs[1][:, -(len(PRIVILEGED) + 3) : -3]
        np.testing.assert_allclose(priv + np.array(PRIVILEGED_NOMINAL), vec.venv.privileged(), atol=1e-6)
        obs, _, dones, _ = vec.step(rng.uniform(-0.3, 0.3, (3, 3)).astype(np.float32))
        for f in vec.followers:  # their own bases commanded the v the plant got
            np.testing.assert_array_equal(f.last_v, vec.io.last_v)
    np.testing.assert_array_equal(vec.follower_obs[0], obs)


def test_the_student_reads_no_privileged_input():
    """The student's observation and env arguments carry nothing privileged; its teacher must be a
    residual on its base, and it cannot itself read a privileged block."""
    cfg = TrainConfig.of("student")
    io, meta = make_io(cfg)
    assert not io.privileged and not io.privileged_actor and not meta["privileged"]
    assert cfg.flight_env_kwargs() == make_controller("kalman").env_kwargs()
    assert cfg.imitation_teacher and cfg.imitation.expert == "teacher"
    for sets, message in (({"imitation.expert": "direct"}, "distilled into a residual student"),
                          ({"residual.scale": [50.0, 50.0, 8.0]}, "distilled into a residual student"),
                          ({"actor.privileged_actor": True, "actor.history": 0}, "reads no privileged block"),
                          ({"imitation.expert": "student"}, "its own teacher"),
                          ({"env.vec_env": "dummy"}, "batched env"),
                          ({"actor.name": "recurrent"}, "memoryless")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            TrainConfig.of("student", sets)
    for sets, message in (({"actor.history": 2}, "history 0"), ({"actor.name": "isotropic"}, "reads it"),
                          ({"residual.base": "linear_error_observer_tuned"}, "d_hat")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            TrainConfig.of("teacher", sets)


def test_a_smoke_budget_shrinks_the_cloning_and_the_teacher():
    """The benchmark's budget below a cloned kind's own (``--timesteps`` for a smoke run) gives its
    cloning as many env steps and its teacher as many timesteps; its own budget changes nothing."""
    from quad_env.bench.training import TrainTask

    small = TrainTask("student", 0, 2048, None, "runs").config()
    assert (small.imitation.steps, small.imitation.teacher_timesteps) == (2, 2048)
    assert small.cloning_steps == 2 * 4 * 256 + 2048
    assert TrainTask("direct_bootstrapped", 0, 2048, None, "runs").config().imitation.teacher_timesteps == 0
    full = TrainTask("student", 0, 8192, None, "runs").config()
    assert full.imitation == TrainConfig.of("student").imitation and full.cloning_steps == 4 * 200 * 256 + 1_007_616


@pytest.mark.slow
def test_the_student_trains_its_teacher_then_learns_from_it(tmp_path):
    """``train --kind student`` trains its teacher first (a small teacher kind here), distils it,
    records both, and the student loads as an ordinary batched controller."""
    teacher = tmp_path / "teacher_tiny.yml"
    from agents.registry import KINDS_DIR

    text = (KINDS_DIR / "teacher.yml").read_text()
    teacher.write_text(text.replace("n_timesteps: 1000000", "n_timesteps: 256").replace("n_envs: 256", "n_envs: 4")
                       .replace("batch_size: 2048", "batch_size: 64"))  # fmt: skip
    runs = tmp_path / "runs"
    run("scripts/train.py", "--kind", "student", "--n-envs", "4", "--timesteps", "128", "--set", "imitation.steps=20",
        "--set", "imitation.rounds=1", "--set", f"imitation.expert={teacher}", "--eval-freq", "0",
        "--checkpoint-freq", "0", "--runs-dir", str(runs), "--no-progress")  # fmt: skip
    (student_dir,) = runs.glob("*__student__*")
    (teacher_dir,) = runs.glob("*__teacher_tiny__*")
    cloned = yaml.safe_load((student_dir / "imitation.yaml").read_text())
    assert cloned["teacher"] == str(teacher_dir) and [r["env_steps"] for r in cloned["rounds"]] == [80, 160]
    student = load_policy(student_dir / "final_model.zip")
    assert student.batched and not student.privileged and not student.io.privileged
    assert load_policy(teacher_dir / "final_model.zip").privileged
