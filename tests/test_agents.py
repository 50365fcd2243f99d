"""Agents: the residual's zero point, save/load/resume/evaluate through the CLIs, SB3 and zoo clients."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import require, run

import quad_env  # noqa: F401
from agents.config import TrainConfig
from agents.curves import read_curve
from agents.legacy import FLAT_KEYS
from agents.policy import AgentPolicy, load_policy, make_eval_vec_env
from agents.wrappers import AgentEnv, AgentIO
from baselines import LinearErrorController
from baselines.guard import GUARD_TILT, SETPOINT_LIMITS, guard_tilt
from quad_env.bench.evaluation import evaluate
from quad_env.tasks import OBS


def _cfg(kind: str = "residual", ppo: dict | None = None, **flat) -> TrainConfig:
    """``TrainConfig.of`` with its keys named by their flat names (:data:`agents.legacy.FLAT_KEYS`),
    ``ppo`` a mapping of PPO arguments; None: the kind's value."""
    sets = {FLAT_KEYS[k]: list(v) if isinstance(v, tuple) else v for k, v in flat.items() if v is not None}
    sets.update({f"ppo.{k}": v for k, v in (ppo or {}).items()})
    return TrainConfig.of(kind, sets)


@pytest.mark.parametrize("scenario", ["nominal", "hard"])
def test_zero_residual_is_the_analytic_controller_bit_for_bit(scenario):
    ref_env, base = gym.make("quad_env/Track-v0", scenario=scenario), LinearErrorController()
    env = AgentEnv(
        gym.make("quad_env/Track-v0", scenario=scenario),
        AgentIO("residual", ref_env.action_space.high, 0.02, (576.0, 576.0, 8.0)),
    )
    o1, _ = ref_env.reset(seed=3)
    o2, _ = env.reset(seed=3)
    steps, done = 0, False
    while not done:
        o1, r1, t1, tr1, i1 = ref_env.step(base.predict(o1)[0])
        o2, r2, t2, tr2, i2 = env.step(np.zeros(3, np.float32))
        np.testing.assert_array_equal(o1, o2[:23])
        assert r1 == r2 and t1 == t2 and tr1 == tr2
        np.testing.assert_array_equal(i1["position"], i2["position"])
        steps, done = steps + 1, t1 or tr1
    assert steps == 500


@pytest.mark.slow
@pytest.mark.parametrize(
    "actor",
    ["disturbance", "all", "scheduled", "isotropic"],
)
def test_fresh_residual_agent_is_the_analytic_controller(tmp_path, actor):
    """A residual PPO before learning (zeroed mean head) evaluates exactly as the baseline -- for
    for SB3's MlpPolicy too, whose hidden layers (random weights, biases) see the whole observation. With the
    guards (the default) the baseline is the analytic controller with the guards, and on the
    nominal model it is the analytic controller itself."""
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model

    taus = (0.5, 1.5) if actor == "scheduled" else (1.5,)
    for guard, baseline, scenarios in ((False, LinearErrorController(), ["nominal", "hard"]),
                                       (True, _GuardedAnalytic(), ["hard"]),
                                       (True, LinearErrorController(), ["nominal"])):  # fmt: skip
        cfg = (_cfg(base="linear_error", estimate_differences=False,
                                  n_envs=1, runs_dir=str(tmp_path), actor=actor, observer_taus=taus,
                                  guard=guard))  # fmt: skip
        io, meta = make_io(cfg)
        model, venv = new_model(cfg, make_vec_env(cfg), meta)
        agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
        a = [r.scalars() for r in evaluate(agent, "x", scenarios, 2)]
        b = [r.scalars() for r in evaluate(baseline, "x", scenarios, 2)]
        assert a == b, (guard, scenarios)


class _GuardedAnalytic(LinearErrorController):
    """The analytic controller with both guards of baselines.guard (what an untrained guarded
    residual agent is)."""

    def __init__(self) -> None:
        super().__init__(limits=SETPOINT_LIMITS)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return guard_tilt(super().act(obs), obs, GUARD_TILT)


@pytest.mark.parametrize(
    "base, actor",
    [
        ("linear_error_observer_tuned", "isotropic"),
        ("linear_error_observer_tuned", "all"),
        ("kalman_adaptive", "isotropic"),
    ],
)
def test_fresh_residual_on_a_hand_design_is_that_design_bit_for_bit(tmp_path, base, actor):
    """base = a tuned design (the observer design, the Kalman bank): the untrained agent (the
    design's own estimator fed what the agent observes, its command, its guards on the final v, its
    env arguments) flies as the design itself, bit for bit, on the scenarios where its guards, Box
    and twist law act (hard) and where its estimator does (wind); a saved run's metadata rebuilds
    the same I/O."""
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model
    from baselines import make_controller

    cfg = (_cfg(n_envs=1, runs_dir=str(tmp_path), actor=actor, base=base,
                              history=4 if actor == "all" else None))  # fmt: skip
    io, meta = make_io(cfg)
    assert meta["env_kwargs"] == make_controller(base).env_kwargs() and meta["base"] == cfg.base
    assert AgentIO.from_meta(meta).design is not None
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    scenarios = ["hard", "wind_constant_8.5"]
    a = [r.scalars() for r in evaluate(agent, "x", scenarios, 2)]
    b = [r.scalars() for r in evaluate(make_controller(base), "x", scenarios, 2)]
    assert a == b


@pytest.mark.slow
def test_a_residual_on_the_crazyflie_rides_the_crazyflies_design_bit_for_bit(tmp_path):
    """``env.kwargs.vehicle``: the agent's base design assumes that vehicle (its guard too), the
    run's metadata records it and rebuilds it, and the untrained agent flies as the Crazyflie's
    ``kalman`` in ``hard``, bit for bit; an unknown vehicle is refused before anything is built."""
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model
    from baselines import make_controller

    cfg = TrainConfig.of("residual", {"env.kwargs": {"vehicle": "crazyflie"}, "ppo.n_envs": 1,
                                      "run.runs_dir": str(tmp_path)})  # fmt: skip
    io, meta = make_io(cfg)
    assert io.design.params.name == "crazyflie" and meta["vehicle"] == "crazyflie"
    assert meta["env_kwargs"] == make_controller("kalman", params="crazyflie").env_kwargs()
    assert AgentIO.from_meta(meta).design.params.name == "crazyflie"
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    a = [r.scalars() for r in evaluate(agent, "x", ["hard"], 2)]
    b = [r.scalars() for r in evaluate(make_controller("kalman", params="crazyflie"), "x", ["hard"], 2)]
    assert a == b
    with pytest.raises(ValueError, match=r"env\.kwargs\.vehicle must name a vehicle"):
        TrainConfig.of("residual", {"env.kwargs": {"vehicle": "blackbird"}})


def test_a_saved_agent_flown_on_another_vehicle_rides_that_vehicles_design(tmp_path):
    """``load_policy(path, vehicle=...)`` (``quad-env evaluate --transfer``): a residual saved on
    the Hummingbird, flown on the Crazyflie, has its env, base design and guard rebuilt for the
    Crazyflie (untrained, it is the Crazyflie's ``kalman`` bit for bit), its actor and statistics
    unchanged; the transfer row is labelled by the vehicle it trained on."""
    from agents.policy import load_policy, vehicle_of
    from agents.runs import embed, make_io, make_vec_env
    from agents.train import new_model
    from baselines import make_controller
    from quad_env.bench.jobs import named_specs

    cfg = TrainConfig.of("residual", {"ppo.n_envs": 1, "run.runs_dir": str(tmp_path)})
    _, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    path = tmp_path / "final_model.zip"
    model.save(path)
    venv.save(tmp_path / "vecnormalize.pkl")
    embed(path, meta, tmp_path / "vecnormalize.pkl")
    assert vehicle_of(path) == "hummingbird" and "vehicle" not in load_policy(path).env_kwargs()
    moved = load_policy(path, vehicle="crazyflie")
    assert moved.env_kwargs()["vehicle"] == "crazyflie" and set(moved.env_kwargs()) == set(
        make_controller("kalman", params="crazyflie").env_kwargs()
    )
    assert moved.io.design.params.name == "crazyflie"
    a = [r.scalars() for r in evaluate(moved, "x", ["hard"], 2)]
    b = [r.scalars() for r in evaluate(make_controller("kalman", params="crazyflie"), "x", ["hard"], 2)]
    assert a == b
    (spec,) = named_specs([], [str(path)], "crazyflie", transfer=True)
    assert spec.name.endswith("@hummingbird") and dict(spec.kwargs)["vehicle"] == "crazyflie"
    with pytest.raises(ValueError, match="vehicle must be one of"):
        load_policy(path, vehicle="blackbird")


@pytest.mark.parametrize("base", ["linear_error_observer_tuned", "kalman_adaptive"])
def test_a_base_restarted_in_some_rows_is_a_fresh_design_there(base):
    """ResidualBase.restart (a vector env's autoreset): a row restarted mid-batch flies from there
    as a fresh design started on that observation, the other rows as if nothing happened (to
    rounding: a batch of another size may sum the filter's products in another order)."""
    from baselines import make_controller

    env = gym.make("quad_env/Track-v2", scenario="hard", **make_controller(base).env_kwargs())
    obs = [env.reset(seed=s)[0] for s in range(3)]
    batch, alone, other = make_controller(base), make_controller(base), make_controller(base)
    o = np.array(obs[:2], dtype=np.float64)
    batch.act(o)
    other.act(o[:1])
    rng = np.random.default_rng(0)
    o = o + rng.normal(0.0, 0.01, o.shape)
    batch.act(o)
    other.act(o[:1])
    o[1] = obs[2]  # row 1 starts a new episode
    batch.restart(np.array([1]), o[1:2])
    alone.observe(o[1:2])
    for _ in range(4):
        v = batch.finish(batch.command(o), o)
        np.testing.assert_allclose(v[1:2], alone.finish(alone.command(o[1:2]), o[1:2]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(v[:1], other.finish(other.command(o[:1]), o[:1]), rtol=1e-12, atol=1e-12)
        o = o + rng.normal(0.0, 0.01, o.shape)
        batch.observe(o)
        alone.observe(o[1:2])
        other.observe(o[:1])


def test_a_base_needs_a_composable_design_its_box_and_a_residual_agent():
    with pytest.raises(ValueError, match="no residual section"):
        _cfg(kind="direct", base="linear_error_observer_wide")
    with pytest.raises(ValueError, match="a design a residual can ride on"):
        _cfg(base="pid")
    with pytest.raises(ValueError, match="unknown controller"):
        _cfg(base="no_such_design")
    with pytest.raises(ValueError, match="its own guards"):
        _cfg(base="linear_error_observer_wide", guard=False)
    with pytest.raises(ValueError, match="is one already"):
        _cfg(base="linear_error_observer_wide", actor_init="hand", observer_taus=(1.5,),
                    estimate_differences=False)  # fmt: skip
    with pytest.raises(ValueError, match="estimates as levels"):
        _cfg(base="linear_error", actor_init="hand", observer_taus=(0.4, 1.5), estimate_differences=True)
    with pytest.raises(ValueError, match="action Box"):  # an env built without the design's arguments
        AgentIO("residual", np.array([100.0, 100.0, 8.0]), 0.02, (100.0, 100.0, 8.0), observer_taus=(0.5, 1.5),
                base="linear_error_observer_wide")  # fmt: skip


@pytest.mark.parametrize("actor", ["disturbance", "scheduled", "isotropic"])
def test_hand_initialised_agent_is_the_hand_observer(tmp_path, actor):
    """actor_init="hand": before learning the agent flies as LinearErrorObserver (float32 rounding
    of the observation and the weights apart) where the estimate is large."""
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model
    from baselines import LinearErrorObserver

    cfg = (_cfg(base="linear_error", estimate_differences=False, residual_scale=(576.0, 576.0, 8.0),
                              n_envs=1, runs_dir=str(tmp_path), actor=actor, actor_init="hand",
                              observer_taus=(0.5, 1.5)))  # fmt: skip
    io, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    (a,) = evaluate(agent, "x", ["wind_constant_8.5"], 1)
    (b,) = evaluate(LinearErrorObserver(), "x", ["wind_constant_8.5"], 1)
    (c,) = evaluate(LinearErrorController(), "x", ["wind_constant_8.5"], 1)
    assert abs(a.rmse - b.rmse) < 1e-4 * b.rmse and c.rmse > 3 * b.rmse
    np.testing.assert_allclose(a.position, b.position, atol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("actor", ["disturbance", "isotropic"])
def test_split_hand_initialised_agent_is_the_split_observer(tmp_path, actor):
    """actor_init="hand_split": before learning the agent flies as SplitObserver (fast x/y, slow z)."""
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model
    from baselines import SplitObserver

    cfg = (_cfg(base="linear_error", estimate_differences=False, residual_scale=(576.0, 576.0, 8.0),
                              n_envs=1, runs_dir=str(tmp_path), actor=actor, actor_init="hand_split",
                              observer_taus=(0.5, 1.5)))  # fmt: skip
    io, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    for scenario in ("wind_constant_8.5", "payload"):
        (a,) = evaluate(agent, "x", [scenario], 1)
        (b,) = evaluate(SplitObserver(), "x", [scenario], 1)
        assert abs(a.rmse - b.rmse) < 1e-4 * b.rmse
        np.testing.assert_allclose(a.position, b.position, atol=1e-5)
    with pytest.raises(ValueError, match="hand_split"):
        _cfg(actor="isotropic", actor_init="hand_split", observer_taus=(1.5,), estimate_differences=False)


def test_history_holds_the_last_measurements_and_applied_inputs():
    """history = 2: columns after the estimates are d_raw (newest first), then v / v_max."""
    high = np.array([100.0, 100.0, 8.0])
    io = AgentIO("direct", high, 0.02, integral=False, observer_taus=(1.5,), history=2)
    env = gym.make("quad_env/Track-v1", scenario="wind_constant_8.5")
    obs, _ = env.reset(seed=0)
    o = io.reset(obs[None])
    assert o.shape == (1, io.obs_dim(23)) == (1, 23 + 3 + 12) and not o[0, 26:].any()
    raws, applied = [], []
    for k in range(3):
        a = np.array([[0.1 * (k + 1), -0.2, 2.0]])  # the last column is clipped to 1 in the box
        v = io.action(a)
        obs, *_ = env.step(v[0])
        o = io.observe(obs[None])
        raws.append(io.observer.d_raw[0].copy())
        applied.append(np.clip(v[0], -high, high) / high)
    np.testing.assert_allclose(o[0, 26:32], np.concatenate([raws[2], raws[1]]), rtol=1e-6)
    np.testing.assert_allclose(o[0, 32:38], np.concatenate([applied[2], applied[1]]), rtol=1e-6)
    assert np.abs(raws[2]).max() > 1.0  # the wind shows up in the measurement
    with pytest.raises(ValueError, match="observer"):
        AgentIO("direct", high, 0.02, history=2)


@pytest.mark.parametrize("actor", ["disturbance", "scheduled", "isotropic"])
def test_any_disturbance_residual_keeps_the_nominal_precision(tmp_path, actor):
    """Whatever its weights, an actor linear in the estimates (the disturbance actor; the scheduled
    one, whose gains an MLP of the whole observation sets) leaves the nominal model to the law."""
    import torch

    from agents.runs import make_io, make_vec_env
    from agents.train import new_model

    taus = (0.5, 1.5) if actor == "scheduled" else (1.5,)
    cfg = _cfg(
        base="linear_error",
        estimate_differences=False,
        n_envs=1,
        runs_dir=str(tmp_path),
        actor=actor,
        observer_taus=taus,
    )
    io, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    torch.manual_seed(0)
    with torch.no_grad():
        for p in [*model.policy.mlp_extractor.policy_net.parameters(), *model.policy.action_net.parameters()]:
            p.normal_()  # |a| ~ 1 for estimates ~ 2 m/s^2: a strong residual
        for p in getattr(model.policy.mlp_extractor, "general_net", torch.nn.Sequential()).parameters():
            p.normal_()
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    (a,) = evaluate(agent, "x", ["nominal"], 1)
    (b,) = evaluate(LinearErrorController(), "x", ["nominal"], 1)
    (c,) = evaluate(agent, "x", ["wind_constant_8.5"], 1)
    (d,) = evaluate(LinearErrorController(), "x", ["wind_constant_8.5"], 1)
    print(f"random-weight residual on nominal: relative RMSE change {abs(a.rmse - b.rmse) / b.rmse:.3g}")
    # the estimates are ~1e-6 m/s^2 on nominal (float32 observations); measured 3.7e-5 and 3.0e-4
    # (the scheduled actor's random gains are ~10x larger)
    assert abs(a.rmse - b.rmse) < (1e-3 if actor == "scheduled" else 1e-4) * b.rmse
    assert abs(c.rmse - d.rmse) > 0.05 * d.rmse  # the same weights do act where there is a disturbance


def test_direct_mode_rescales_to_the_box():
    io = AgentIO("direct", np.array([100.0, 100.0, 8.0]), 0.02, integral=False)
    io.reset(np.zeros(23, np.float32))
    np.testing.assert_allclose(
        io.action(np.array([[0.5, -1.0, 2.0], [0.0, 0.1, -3.0]])), [[50.0, -100.0, 8.0], [0.0, 10.0, -8.0]]
    )


def test_config_validation_and_yaml():
    """Every section's values are checked, the kinds' settings are their files', a typo is an error
    naming its section, and a config round-trips through its YAML mapping."""
    with pytest.raises(ValueError):
        _cfg(seed=2_000_000)  # evaluation seeds are reserved
    with pytest.raises(ValueError, match="unknown agent kind"):
        _cfg(kind="hybrid")
    with pytest.raises(ValueError):
        _cfg(actor="disturbance", observer_taus=())
    with pytest.raises(ValueError, match="unknown actor"):
        _cfg(actor="feedback_isotropic")  # an actor no longer in the registry: a clear error
    with pytest.raises(ValueError, match="unknown agent kind"):
        _cfg(kind="residual_guarded")
    with pytest.raises(ValueError, match="serves"):
        _cfg(kind="direct", actor="isotropic")  # an estimate actor cannot fly a direct agent
    res = _cfg()
    assert res.actor.name == "isotropic" and res.ppo["policy_kwargs"]["net_arch"]["pi"] == []  # linear actor
    with pytest.raises(ValueError, match=r"residual\.init"):
        _cfg(actor="isotropic", actor_init="hand", observer_taus=(0.5,), estimate_differences=False)  # hand: 1.5 s
    direct = _cfg(kind="direct")
    assert direct.actor.name == "odd_isotropic" and direct.env.vec_env == "quad" and direct.residual is None
    with pytest.raises(ValueError, match="privileged"):
        _cfg(kind="direct", actor="all", privileged_critic=True)  # that actor would read it
    assert direct.env.scenario == "nominal" and res.env.scenario == "randomized_sparse"  # per-kind values
    assert (direct.kind, direct.mode, res.mode) == ("direct", "direct", "residual")
    assert (direct.total_timesteps, res.total_timesteps) == (3_014_656, 2_007_040)  # whole rollouts of 3M, 2M
    with pytest.raises(TypeError, match=r"unknown keys \['env.n_env'\]"):
        TrainConfig.from_dict({"kind": "direct", "env": {"n_env": 4}})  # a typo in a config file is an error
    with pytest.raises(TypeError, match="unknown configuration keys"):
        TrainConfig.from_dict({"kind": "direct", "n_envs": 4})  # a flat key of a section
    with pytest.raises(ValueError, match=r"is not section\.key"):
        TrainConfig.of("direct", {"n_envs": 4})
    with pytest.raises(ValueError, match="no residual section"):
        _cfg(kind="direct", residual_scale=(1.0, 1.0, 1.0))  # a direct agent has nothing to scale
    with pytest.raises(ValueError, match=r"ppo\.policy: quad-env builds"):
        TrainConfig.of("direct", {"ppo.policy": "MlpPolicy"})  # a key one side would ignore
    with pytest.raises(ValueError, match=r"env\.guard must be true or false"):
        TrainConfig.of("direct", {"env.guard": "yes"})
    assert TrainConfig.from_dict(res.to_dict()) == res and TrainConfig.from_dict(direct.to_dict()) == direct


def test_a_new_kind_is_one_yaml_file(tmp_path):
    """A kind file anywhere trains by its path (``train --kind FILE``), and the registry is the files
    of agents/kinds/: each is a kind of the benchmark, read as it stands (no value beside it)."""
    from agents.registry import AGENTS, KINDS_DIR, agent_kind
    from quad_env.bench.presets import KINDS

    assert set(AGENTS) == {p.stem for p in KINDS_DIR.glob("*.yml")} == set(KINDS)
    text = (KINDS_DIR / "residual.yml").read_text().replace("history: 0", "history: 4")
    path = tmp_path / "residual_history.yml"
    path.write_text(text)
    kind = agent_kind(str(path))
    assert kind.name == "residual_history" and kind.mode == "residual"
    cfg = TrainConfig.of(str(path))
    assert cfg.actor.history == 4 and cfg.to_dict()["actor"] == {**_cfg().to_dict()["actor"], "history": 4}
    path.write_text(text.replace("summary:", "sumary:"))
    with pytest.raises(ValueError, match="unknown keys"):
        agent_kind(str(path))
    for broken, message in ((text.replace("  gamma: 0.98", "  gamma: 0.98\n  gamma: 0.5"), "given twice"),
                            (text.replace("[0.04, 0.12, 0.4]", "[0.04, 0.12"), "not valid YAML"),
                            ("- a\n- list\n", "a kind file is a mapping")):  # fmt: skip
        path.write_text(broken)
        with pytest.raises(ValueError, match=message):
            agent_kind(str(path))
    path.write_text(text.replace("learning_rate: 0.001", "learning_rate: 1e-3"))  # YAML 1.1's string: a number
    assert TrainConfig.of(str(path)).ppo["learning_rate"] == 0.001


def test_a_run_of_a_kind_file_stands_alone(tmp_path, monkeypatch):
    """A kind given by a relative path is recorded by its absolute path, and a run's whole
    config.yaml loads without the kind file (moved, or deleted) as the same configuration."""
    from agents.registry import KINDS_DIR

    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.yml").write_text((KINDS_DIR / "direct.yml").read_text())
    cfg = TrainConfig.of("mine.yml")
    assert cfg.kind == str(tmp_path / "mine.yml")
    saved = cfg.to_dict()
    (tmp_path / "mine.yml").unlink()
    assert TrainConfig.from_dict(saved) == cfg
    with pytest.raises(ValueError, match="no kind file"):
        TrainConfig.of(str(tmp_path / "mine.yml"))  # only a whole configuration stands alone


@pytest.mark.slow
def test_train_save_load_resume_evaluate_cli(tmp_path, vec_env="quad"):
    runs = tmp_path / "runs"
    run("scripts/train.py", "--timesteps", "2048", "--n-envs", "2", "--eval-freq", "1024", "--set",
        "run.eval_episodes=1", "--checkpoint-freq", "1024", "--runs-dir", str(runs), "--set", f"env.vec_env={vec_env}",
        "--no-progress")  # fmt: skip
    (run_dir,) = runs.iterdir()
    for name in ("config.yaml", "command.txt", "agent.yaml", "final_model.zip", "vecnormalize.pkl", "train_time.txt"):
        assert (run_dir / name).exists(), name
    assert list((run_dir / "tb").rglob("events.out.tfevents.*"))
    # the learning curve: evaluated at the start, every 1024 timesteps and at the end, training time only
    curve = read_curve(run_dir)
    total = int((run_dir / "train_time.txt").read_text().split()[0])
    assert curve.kind == "residual" and curve.timesteps[0] == 0 and curve.timesteps[-1] == total
    assert len(curve.timesteps) == 3 and set(curve.rmse) == {"nominal", "hard"}
    assert curve.wall_s[0] == 0.0 and np.all(np.diff(curve.wall_s) > 0)
    assert curve.wall_s[-1] < float((run_dir / "train_time.txt").read_text().split()[2])
    run("scripts/curves.py", str(run_dir), "--designs", "kalman", "--out", str(tmp_path / "curves"))
    rows = (tmp_path / "curves" / "curves.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 2 + 2 and (tmp_path / "curves" / "curves.png").stat().st_size > 10_000
    ckpt = sorted((run_dir / "checkpoints").glob("rl_model_*_steps.zip"))[-1]
    started_with = (run_dir / "config.yaml").read_text()
    run("scripts/train.py", "--resume", str(ckpt), "--timesteps", "1024", "--n-envs", "2", "--eval-freq", "0",
        "--runs-dir", str(runs), "--set", f"env.vec_env={vec_env}", "--no-progress")  # fmt: skip
    if vec_env == "quad":  # a run with no checkpoint inside it leaves no checkpoints/ folder
        run("scripts/train.py", "--timesteps", "1024", "--n-envs", "2", "--eval-freq", "0", "--checkpoint-freq",
            "100000", "--runs-dir", str(tmp_path / "short"), "--no-progress")  # fmt: skip
        (short,) = (tmp_path / "short").iterdir()
        assert (short / "final_model.zip").exists() and not (short / "checkpoints").exists()
    lines = (run_dir / "train_time.txt").read_text().splitlines()
    ckpt_steps, resumed = int(ckpt.stem.split("_")[-2]), int(lines[1].split()[0])
    assert resumed >= ckpt_steps + 1024  # continued from the checkpoint's count, not from zero
    assert len((run_dir / "command.txt").read_text().splitlines()) == 2
    assert (run_dir / "config.yaml").read_text() == started_with  # a resumed run keeps its configuration
    out = tmp_path / "eval"
    proc = run("scripts/evaluate.py", "--controllers", "linear_error", "--agents", str(run_dir / "final_model.zip"),
               "--scenarios", "nominal", "--eval-seeds", "1", "--out", str(out), "--no-plots")  # fmt: skip
    assert run_dir.name in proc.stdout
    policy = load_policy(run_dir / "final_model.zip")
    assert policy.io.mode == "residual" and policy.obs_rms is not None


@pytest.mark.slow
def test_sb3_evaluate_policy_on_a_saved_agent(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy

    from agents.train import train

    cfg = _cfg(total_timesteps=1024, n_envs=1, eval_freq=0, checkpoint_freq=0, progress_bar=False,
                      runs_dir=str(tmp_path), ppo={"n_steps": 512, "batch_size": 256})  # fmt: skip
    run_dir = train(cfg, command=["test"])
    venv = make_eval_vec_env(run_dir / "final_model.zip")
    mean, std = evaluate_policy(PPO.load(run_dir / "final_model.zip", device="cpu"), venv, n_eval_episodes=2)
    assert np.isfinite(mean) and np.isfinite(std)


@pytest.mark.slow
def test_rl_zoo_trains_by_id(tmp_path):
    require("rl_zoo3")
    run("-m", "rl_zoo3.train", "--algo", "ppo", "--env", "quad_env/Track-v2", "--gym-packages", "quad_env",
        "--conf-file", "agents/kinds/direct.yml", "-n", "1024", "--log-folder", str(tmp_path), "--eval-freq", "-1",
        "--hyperparams", "policy:'MlpPolicy'", "normalize:True", "n_envs:2", "n_steps:256",
        "batch_size:256")  # fmt: skip
    (saved,) = tmp_path.rglob("quad_env-Track-v2/config.yml")  # what the zoo read: the kind's PPO values
    read = dict(yaml.load(saved.read_text(), Loader=yaml.Loader))  # the zoo writes an OrderedDict
    assert read["gamma"] == 0.99 and read["ent_coef"] == 0.01 and read["n_timesteps"] == 3_000_000


def test_batched_adapter_answers_sb3s_vecenv_queries():
    """QuadSB3VecEnv's get_attr / set_attr / env_method reach the batch's own envs (SB3's callbacks
    and rl-zoo3 call them), all or by index."""
    from agents.vec import QuadSB3VecEnv
    from agents.wrappers import TrainingTerms
    from quad_env.vector import QuadVectorEnv

    vec = QuadSB3VecEnv(QuadVectorEnv(3), AgentIO("direct", np.array([100.0, 100.0, 8.0]), 0.02),
                        TrainingTerms(0.1, 0.0, 0.8))  # fmt: skip
    assert vec.get_attr("ctrl_dt") == [0.02] * 3 and vec.get_attr("ctrl_dt", 1) == [0.02]
    vec.set_attr("marker", 7, [0, 2])
    assert vec.get_attr("marker", [0, 2]) == [7, 7] and not hasattr(vec.venv.envs[1], "marker")
    assert vec.env_method("get_wrapper_attr", "ctrl_dt", indices=[1, 2]) == [0.02, 0.02]
    assert vec.env_is_wrapped(gym.Wrapper) == [False] * 3
    vec.close()


@pytest.mark.parametrize("base", ["linear_error", "kalman_adaptive"])
def test_batched_adapter_equals_single_agent_envs(base):
    """QuadSB3VecEnv's one batched AgentIO gives what N AgentEnv-wrapped envs give, resets included
    (on the Kalman bank: its rows restarted mid-batch, and the estimates as differences; to
    rounding there, where a batch of another size sums the filter's products in another order)."""
    from agents.bases import base_env_kwargs
    from agents.vec import QuadSB3VecEnv
    from agents.wrappers import TrainingTerms
    from quad_env.vector import QuadVectorEnv

    n, kw = 4, base_env_kwargs(base)
    high = gym.make("quad_env/Track-v0", **kw).action_space.high.astype(float)
    law = base == "linear_error"

    def io():
        return AgentIO("residual", high, 0.02, (576.0, 576.0, 8.0), observer_taus=(0.5, 1.5), history=3, base=base,
                       guard=not law, estimate_differences=not law)  # fmt: skip

    def same(a, b):
        if law:
            np.testing.assert_array_equal(a, b)
        else:
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)

    terms = TrainingTerms(residual_penalty=0.1, tilt_penalty=5.0, tilt_margin=0.0)  # both terms act every step
    vec = QuadSB3VecEnv(QuadVectorEnv(n, max_episode_steps=30, scenario="payload", **kw), io(), terms)
    vec.seed(5)
    singles = [AgentEnv(gym.wrappers.TimeLimit(gym.make("quad_env/Track-v0", scenario="payload", **kw).unwrapped, 30),
                        io(), terms) for _ in range(n)]  # fmt: skip
    obs = vec.reset()
    same(obs, np.stack([e.reset(seed=5 + i)[0] for i, e in enumerate(singles)]))
    rng, ends = np.random.default_rng(0), 0
    for _ in range(70):
        a = rng.uniform(-0.3, 0.3, (n, 3)).astype(np.float32)
        obs, rew, dones, infos = vec.step(a)
        for i, e in enumerate(singles):
            o, r, term, trunc, inf = e.step(a[i])
            assert rew[i] == pytest.approx(np.float32(r), rel=1e-6 if not law else 0) and dones[i] == (term or trunc)
            assert inf["reward_tilt"] == pytest.approx(-5.0 * inf["tilt"] ** 2, rel=1e-12)
            assert inf["reward_residual"] < 0
            if term or trunc:
                ends += 1
                same(infos[i]["terminal_observation"], o)
                assert infos[i]["termination_reason"] == inf["termination_reason"]
                o, _ = e.reset()
            same(obs[i], o)
    assert ends >= n  # truncation at 30 steps exercised the per-row resets
    vec.close()


def test_estimate_differences_are_each_faster_estimate_minus_the_slowest():
    """estimate_differences: 3 (k - 1) columns d_tau_i - d_tau_slowest (in the given order, the
    slowest left out wherever it stands), the history's measurements minus the slowest estimate;
    needs two estimates."""
    high = np.array([100.0, 100.0, 8.0])
    lv = AgentIO("residual", high, 0.02, (576.0, 576.0, 8.0), integral=False, observer_taus=(0.04, 1.5, 0.12))
    df = AgentIO(
        "residual",
        high,
        0.02,
        (576.0, 576.0, 8.0),
        integral=False,
        observer_taus=(0.04, 1.5, 0.12),
        estimate_differences=True,
    )
    assert df.obs_dim(23) == lv.obs_dim(23) - 3 == 23 + 6 and df.observer_slice(23) == (23, 29)
    assert AgentIO.from_meta(df.meta()).estimate_differences
    env = gym.make("quad_env/Track-v1", scenario="wind_sinusoidal_8.5")
    obs, _ = env.reset(seed=0)
    a, b = lv.reset(obs[None]), df.reset(obs[None])
    for _ in range(40):
        v = lv.action(np.zeros((1, 3)))
        df.action(np.zeros((1, 3)))
        obs, *_ = env.step(v[0])
        a, b = lv.observe(obs[None]), df.observe(obs[None])
    d = a[0, 23:]
    np.testing.assert_allclose(b[0, 23:], np.concatenate([d[0:3] - d[3:6], d[6:9] - d[3:6]]), rtol=1e-5, atol=1e-6)
    assert np.abs(b[0, 23:]).max() > 0.01
    h = AgentIO(
        "residual",
        high,
        0.02,
        (576.0, 576.0, 8.0),
        integral=False,
        observer_taus=(0.04, 1.5),
        history=2,
        estimate_differences=True,
    )
    c = h.reset(obs[None])
    for _ in range(3):
        obs, *_ = env.step(h.action(np.zeros((1, 3)))[0])
        c = h.observe(obs[None])
    slow, raw = h.observer.d_hat[0, 3:6], h.observer.d_raw[0]
    np.testing.assert_allclose(c[0, 26:29], raw - slow, rtol=1e-5, atol=1e-6)  # newest measurement, minus the slowest
    with pytest.raises(ValueError, match="two observer_taus"):
        AgentIO("residual", high, 0.02, (576.0, 576.0, 8.0), observer_taus=(0.4,), estimate_differences=True)
    with pytest.raises(ValueError, match="two observer_taus"):
        _cfg(observer_taus=(0.4,))


@pytest.mark.parametrize("actor", ["odd", "odd_isotropic"])
def test_direct_odd_actor_gives_zero_snap_for_zero_error(tmp_path, actor):
    """The direct actors are odd: zero observation -> exactly zero action, whatever the
    weights and the normalisation statistics; flipping the observation flips the action."""
    import torch

    from agents.runs import make_io, make_vec_env
    from agents.train import new_model

    cfg = _cfg(kind="direct", n_envs=4, runs_dir=str(tmp_path), actor=actor)
    io, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    venv.reset()
    for _ in range(20):  # some running statistics
        venv.step(np.random.default_rng(0).uniform(-1, 1, (4, 3)).astype(np.float32))
    with torch.no_grad():
        model.policy.action_net.weight.normal_()
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    zero = np.zeros(23, np.float32)
    np.testing.assert_array_equal(agent.predict(zero)[0], 0.0)
    obs = np.random.default_rng(1).normal(0, 0.1, 23).astype(np.float32)
    agent.reset()
    plus = agent.predict(obs)[0]
    agent.reset()
    np.testing.assert_allclose(agent.predict(-obs)[0], -plus, rtol=1e-6)
    assert np.abs(plus).max() > 0
    venv.close()


def test_isotropic_direct_actor_commutes_with_rotations_about_the_vertical(tmp_path):
    """The isotropic direct actor through its normalisation (x and y of a block share one RMS):
    rotating every (x, y) pair of the observation rotates the snap command's (x, y) the same way,
    and the yaw columns do not reach the action."""
    import torch

    from agents.registry import xyz_blocks
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model

    cfg = _cfg(kind="direct", n_envs=4, runs_dir=str(tmp_path), actor="odd_isotropic")
    io, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    venv.reset()
    for _ in range(20):  # running statistics with different x and y spreads
        venv.step(np.random.default_rng(0).uniform(-1, 1, (4, 3)).astype(np.float32))
    assert xyz_blocks(meta) == (OBS.e_p.start, OBS.e_v.start, OBS.e_a.start, OBS.e_j.start, OBS.ref_acc.start,
                                OBS.ref_jerk.start, OBS.ref_snap.start)  # fmt: skip
    with torch.no_grad():
        model.policy.action_net.weight.normal_()
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    obs = np.random.default_rng(1).normal(0, 0.1, 23)
    c, s = np.cos(0.7), np.sin(0.7)
    rot = obs.copy()
    for b in xyz_blocks(meta):
        rot[b], rot[b + 1] = c * obs[b] - s * obs[b + 1], s * obs[b] + c * obs[b + 1]
    rot[OBS.e_yaw] += 0.3  # yaw is not an input
    agent.reset()
    v = agent.predict(obs.astype(np.float32))[0].astype(float)
    agent.reset()
    v_rot = agent.predict(rot.astype(np.float32))[0].astype(float)
    np.testing.assert_allclose(v_rot, [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]], rtol=1e-4, atol=1e-4)
    assert np.abs(v).max() > 1.0
    venv.close()


@pytest.mark.slow
def test_entropy_bonus_schedule(tmp_path):
    """ppo.ent_coef = "lin_<value>": the bonus starts at value and decays linearly to 0."""
    from agents.train import train

    cfg = _cfg(kind="direct", n_envs=8, total_timesteps=1024, runs_dir=str(tmp_path), eval_freq=0,
                      checkpoint_freq=0, progress_bar=False, ppo={"ent_coef": "lin_0.01", "n_steps": 32,
                                                                  "batch_size": 128})  # fmt: skip
    run = train(cfg)
    from stable_baselines3 import PPO

    model = PPO.load(run / "final_model.zip", device="cpu")
    # 4 rollouts of 256: set before the last update from progress 1 - 768/1024 = 0.25
    assert model.ent_coef == pytest.approx(0.01 * 0.25)


def test_learning_rate_schedules():
    from agents.train import LinearSchedule, schedule

    assert schedule(3e-4) == 3e-4
    s = schedule("lin_1e-3")
    assert isinstance(s, LinearSchedule) and s(1.0) == 1e-3 and s(0.25) == 2.5e-4
    with pytest.raises(ValueError, match="lin_"):
        schedule("cos_1e-3")


@pytest.mark.slow
def test_batched_evaluation_of_an_agent_matches_episode_by_episode(tmp_path):
    """A torch policy on the batch: the same episodes as one at a time, up to the rounding of
    batched matrix products (measured: identical here; bound 1e-6 relative)."""
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model
    from quad_env.bench.evaluation import eval_seeds, make_env, run_episode, run_episodes

    cfg = (_cfg(base="linear_error", estimate_differences=False, residual_scale=(576.0, 576.0, 8.0),
                              n_envs=1, runs_dir=str(tmp_path), actor="scheduled", actor_init="hand",
                              observer_taus=(0.5, 1.5)))  # fmt: skip
    io, meta = make_io(cfg)
    model, venv = new_model(cfg, make_vec_env(cfg), meta)
    agent = AgentPolicy(model, meta, venv.obs_rms, venv.clip_obs)
    seeds = eval_seeds(3)
    batch = run_episodes(agent, "hard", seeds)
    env = make_env(agent, "hard", "quad_env/Track-v2", None)
    for rec, seed in zip(batch, seeds, strict=True):
        one = run_episode(agent, env, seed, 3.0, "", "hard")
        print("batched vs single rmse", rec.rmse, one.rmse, abs(rec.rmse - one.rmse))
        assert rec.failed == one.failed and abs(rec.rmse - one.rmse) <= 1e-6 * one.rmse


def test_isotropic_head_commutes_with_rotations_about_the_vertical():
    """Rotating the estimates' x/y by any angle rotates the residual's x/y by the same angle."""
    import torch

    from agents.residual_policy import IsotropicGainHead

    head = IsotropicGainHead(6, 3)
    with torch.no_grad():
        head.weight.copy_(torch.tensor([[0.3, -1.2], [0.7, 2.0]]))
    d = torch.tensor([[1.0, 2.0, 3.0, -0.5, 0.25, 4.0]])
    c, s = np.cos(0.7), np.sin(0.7)
    rot = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float32)
    d_rot = (d.reshape(2, 3) @ rot.T).reshape(1, 6)
    torch.testing.assert_close(head(d_rot), head(d) @ rot.T)
    np.testing.assert_allclose(head(d).detach().numpy(), [[0.3 * 1.0 - 1.2 * -0.5, 0.3 * 2.0 - 1.2 * 0.25,
                                                          0.7 * 3.0 + 2.0 * 4.0]], rtol=1e-6)  # fmt: skip


def test_privileged_critic_columns_carry_the_plant_and_reach_no_actor(tmp_path):
    """privileged_critic: the batched training env appends each episode's plant parameters (the
    new episode's after an autoreset), the single-env wrapper the same; the actor's action does
    not depend on those columns, and evaluation leaves them zero."""
    import torch

    from agents.runs import make_io, make_vec_env
    from agents.train import new_model
    from quad_env.plant import PRIVILEGED

    p = len(PRIVILEGED)
    cfg = (_cfg(base="linear_error", estimate_differences=False, n_envs=3, runs_dir=str(tmp_path),
                              actor="scheduled", observer_taus=(0.5, 1.5), privileged_critic=True))  # fmt: skip
    io, meta = make_io(cfg)
    vec = make_vec_env(cfg)
    obs = vec.reset()
    np.testing.assert_allclose(obs[:, -p:], vec.venv.privileged(), rtol=1e-6)
    assert len({tuple(np.round(r, 6)) for r in obs[:, -p:]}) == 3  # randomized: three different plants
    before = obs[:, -p:].copy()
    for _ in range(500):  # every episode ends by step 500 (truncation at the latest)
        obs, _, dones, infos = vec.step(np.zeros((3, 3), np.float32))
        if dones.any():
            i = int(np.flatnonzero(dones)[0])
            np.testing.assert_allclose(infos[i]["terminal_observation"][-p:], before[i], rtol=1e-6)
            np.testing.assert_allclose(obs[i, -p:], vec.venv.privileged([i])[0], rtol=1e-6)
            assert not np.allclose(obs[i, -p:], before[i])
            break
    else:
        raise AssertionError("no episode ended")
    single = AgentEnv(gym.make("quad_env/Track-v1", scenario="randomized"), make_io(cfg)[0])
    o1, _ = single.reset(seed=4)
    np.testing.assert_allclose(o1[-p:], single.unwrapped.fx.privileged(), rtol=1e-6)

    model, venv = new_model(cfg, vec, meta)
    with torch.no_grad():
        for prm in model.policy.parameters():
            prm.normal_()
    x = torch.as_tensor(venv.normalize_obs(obs))
    y = x.clone()
    y[:, -p:] += 5.0
    a = model.policy.get_distribution(x).distribution.mean
    b = model.policy.get_distribution(y).distribution.mean
    torch.testing.assert_close(a, b)  # the actor does not read the privileged block
    assert not torch.allclose(model.policy.predict_values(x), model.policy.predict_values(y))  # the critic does
    assert not io.reset(obs[:, :23]).astype(bool)[:, -p:].any()  # evaluation: nobody fills the block
    venv.close()


def test_the_training_reference_shapes_the_training_envs_not_the_agent():
    """residual_general trains on the 'training' reference distribution; its agent.yaml's env
    arguments (what an evaluation builds its envs with) are the base design's alone, so it is
    evaluated on the benchmark's references like every agent; a reference in env_kwargs raises."""
    from agents.runs import make_io
    from baselines import make_controller

    cfg = _cfg(kind="residual_general", n_envs=2)
    assert cfg.env.reference == "training" and cfg.all_env_kwargs()["reference"] == "training"
    _, meta = make_io(cfg)
    assert meta["env_kwargs"] == make_controller(cfg.base).env_kwargs() and "reference" not in meta["env_kwargs"]
    assert "reference" not in _cfg(kind="residual").all_env_kwargs()  # the figure-8: the env's default
    with pytest.raises(ValueError, match=r"env\.reference"):
        _cfg(env_kwargs={"reference": "circle"})
    with pytest.raises(ValueError, match="unknown reference"):
        _cfg(reference="spiral")


def test_a_saved_residual_refuses_a_base_at_another_tuned_setting_and_retired_kinds_load():
    """agent.yaml records the base's tuned setting; loading it onto another raises (a re-tuned
    baselines/tuned/ file would otherwise swap the base under the agent). A saved config of a
    retired kind loads as the live kind of its mode (a resolved config names every kind field)."""
    from agents.bases import base_env_kwargs, base_setting
    from agents.legacy import upgrade

    high = np.array(base_env_kwargs("kalman_adaptive")["layer_options"]["v_max"])
    io = AgentIO(
        "residual", high, 0.02, (576.0, 576.0, 8.0), observer_taus=(0.04, 0.4), base="kalman_adaptive", guard=True
    )
    meta = io.meta()
    assert meta["base_kwargs"] == base_setting("kalman_adaptive") and meta["base_kwargs"]["window"] > 0
    AgentIO.from_meta(meta)  # the shipped setting: loads
    with pytest.raises(ValueError, match="trained on 'kalman_adaptive' at"):
        AgentIO.from_meta({**meta, "base_kwargs": {**meta["base_kwargs"], "window": 2.0}})
    assert upgrade({"kind": "residual_mlp"})["kind"] == "residual"


def test_the_hand_starts_are_the_vehicles_designs():
    """residual.init hand / hand_split: the gains of the hand observers built for the agent's vehicle
    (the split design's x/y gain depends on D/m: 0.447 on the Hummingbird, 0.461 on the Crazyflie)."""
    from agents.residual_policy import hand_design
    from baselines import SplitObserver

    cf, hb = hand_design("hand_split", "crazyflie"), hand_design("hand_split")
    assert cf[0.5][0] == SplitObserver(params="crazyflie").gains[0] != hb[0.5][0]
    np.testing.assert_array_equal(hand_design("hand", "crazyflie")[1.5], hand_design("hand")[1.5])  # b2: no D/m
