"""PPO training (stable-baselines3, torch on CPU) of direct and residual agents.

A run lives in ``runs/{env}__{mode}__{seed}__{time}/``: ``config.yaml`` (the resolved
:class:`~agents.config.TrainConfig`), ``command.txt``, ``agent.yaml`` (what
:func:`agents.policy.load_policy` needs), ``tb/`` (TensorBoard: ``eval/``, ``reward/``,
``track/``, ``diag/`` tags), ``checkpoints/`` (model + VecNormalize), ``final_model.zip``,
``vecnormalize.pkl``, ``best_model.zip`` (best periodic evaluation) and ``train_time.txt``.
"""

from __future__ import annotations

import contextlib
import shlex
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import quad_env  # noqa: F401
from agents.config import TrainConfig, resolve
from agents.policy import AgentPolicy
from agents.wrappers import AgentEnv, AgentIO
from quad_env.evaluation import evaluate, summarize

_INFO_TAGS = {
    "track/position_error": lambda i: float(np.linalg.norm(i["position"] - i["reference_position"])),
    "diag/saturation": lambda i: i["saturation"],
    "diag/thrust": lambda i: i["thrust"],
    "diag/gamma": lambda i: i["gamma"],
    "diag/tilt_deg": lambda i: float(np.degrees(i["tilt"])),
    "diag/linearization_valid": lambda i: float(i["linearization_valid"]),
}


def make_io(config: TrainConfig) -> tuple[AgentIO, dict[str, Any]]:
    """The agent I/O for this config and the metadata that restores it (``agent.yaml``)."""
    probe = gym.make(config.env_id, **config.env_kwargs)
    high = probe.action_space.high.astype(float)
    ctrl_dt = probe.unwrapped.ctrl_dt
    vz_bandwidth = float(getattr(probe.unwrapped.layer, "vz_bandwidth", 20.0))
    env_dim = probe.observation_space.shape[0]
    probe.close()
    io = AgentIO(config.mode, high, ctrl_dt, config.residual_scale, config.integral,
                 observer_taus=config.observer_taus, vz_bandwidth=vz_bandwidth)  # fmt: skip
    meta = {**io.meta(), "env_id": config.env_id, "env_kwargs": config.env_kwargs,
            "actor_inputs": config.actor_inputs, "estimate_columns": list(io.observer_slice(env_dim))}  # fmt: skip
    return io, meta


def make_vec_env(config: TrainConfig, scenario: str | None = None):
    """The training VecEnv (no VecNormalize): AgentEnv-wrapped envs with Monitor in a Dummy- or
    SubprocVecEnv, or ``vec_env="quad"``: the batched QuadVectorEnv behind QuadSB3VecEnv."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if config.vec_env == "quad":
        from agents.vec import QuadSB3VecEnv
        from quad_env.vector import QuadVectorEnv

        task = gym.spec(config.env_id).kwargs.get("task", "track")
        venv = QuadVectorEnv(config.n_envs, threads=1, task=task, **{**config.env_kwargs, "scenario": scenario or
                             config.scenario})  # fmt: skip
        vec = QuadSB3VecEnv(venv, lambda: make_io(config)[0], config.residual_penalty)
        vec.seed(config.seed)
        return vec

    def wrap(env: gym.Env) -> gym.Env:
        return AgentEnv(env, make_io(config)[0], config.residual_penalty)

    return sb3_make_vec_env(
        config.env_id,
        n_envs=config.n_envs,
        seed=config.seed,
        env_kwargs={**config.env_kwargs, "scenario": scenario or config.scenario},
        wrapper_class=wrap,
        vec_env_cls=DummyVecEnv if config.vec_env == "dummy" else SubprocVecEnv,
    )


def _callbacks(config: TrainConfig, run_dir: Path, meta: dict, vecnorm: Any) -> list:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

    class InfoLogger(BaseCallback):
        """Per-rollout means of tracking error and linearisation diagnostics; failure rate."""

        def _on_rollout_start(self) -> None:
            self.sums: dict[str, list[float]] = defaultdict(list)
            self.ends = {"terminated": 0, "episodes": 0}

        def _on_step(self) -> bool:
            for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
                for tag, fn in _INFO_TAGS.items():
                    with contextlib.suppress(KeyError):  # an info without that diagnostic
                        self.sums[tag].append(fn(info))
                for k, v in info.items():
                    if k.startswith("reward_"):
                        self.sums[f"reward/{k[7:]}"].append(v)
                if done:
                    self.ends["episodes"] += 1
                    if info.get("termination_reason"):
                        self.ends["terminated"] += 1
                        self.sums[f"train/terminated_{info['termination_reason']}"].append(1.0)
            return True

        def _on_rollout_end(self) -> None:
            for tag, values in self.sums.items():
                self.logger.record(tag, float(np.mean(values)) if not tag.startswith("train/terminated_")
                                   else float(len(values)))  # fmt: skip
            if self.ends["episodes"]:
                self.logger.record("train/failure_rate", self.ends["terminated"] / self.ends["episodes"])

    class PeriodicEval(BaseCallback):
        """Evaluate the current policy through quad_env.evaluation on fixed evaluation seeds."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval, self.best = config.eval_freq, np.inf

        def _on_step(self) -> bool:
            if config.eval_freq and self.num_timesteps >= self.next_eval:
                self.next_eval += config.eval_freq
                self.evaluate_now()
            return True

        def evaluate_now(self) -> None:
            policy = AgentPolicy(self.model, AgentIO.from_meta(meta), vecnorm.obs_rms if vecnorm else None,
                                 vecnorm.clip_obs if vecnorm else 10.0, config.env_kwargs,
                                 raw_columns=raw_columns(meta))  # fmt: skip
            rows = summarize(evaluate(policy, "agent", config.eval_scenarios, config.eval_episodes, config.env_id,
                                      config.env_kwargs))  # fmt: skip
            for r in rows:
                self.logger.record(f"eval/rmse_{r.scenario}", r.rmse)
                self.logger.record(f"eval/failure_rate_{r.scenario}", r.failure_rate)
            mean = float(np.mean([r.rmse for r in rows]))
            self.logger.record("eval/rmse_mean", mean)
            if mean < self.best:
                self.best = mean
                self.model.save(run_dir / "best_model.zip")
                if vecnorm is not None:
                    vecnorm.save(str(run_dir / "best_vecnormalize.pkl"))

    cbs: list = [InfoLogger(), PeriodicEval()]
    if config.checkpoint_freq:
        cbs.append(CheckpointCallback(max(1, config.checkpoint_freq // config.n_envs), str(run_dir / "checkpoints"),
                                      save_vecnormalize=True))  # fmt: skip
    return cbs


def raw_columns(meta: dict) -> tuple[int, int] | None:
    """The observation columns the normalisation only scales (the disturbance-residual actor's)."""
    return tuple(meta["estimate_columns"]) if meta.get("actor_inputs") == "disturbance" else None


def new_model(config: TrainConfig, venv: Any, meta: dict, tensorboard_log: str | None = None) -> tuple[Any, Any]:
    """A fresh PPO model on ``venv`` wrapped in its observation normalisation; returns (model, venv).

    ``config`` must be resolved (:func:`agents.config.resolve`). Residual agents start with a zeroed
    mean head: before learning, the deterministic agent is the analytic controller.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.residual_policy import DisturbanceResidualPolicy, PartialVecNormalize

    ppo = dict(config.ppo)
    cols = raw_columns(meta)
    if cols is not None:
        venv = PartialVecNormalize(venv, cols, norm_obs=True, norm_reward=config.normalize_reward)
        policy: Any = DisturbanceResidualPolicy
        ppo["policy_kwargs"] = {**ppo["policy_kwargs"], "actor_columns": cols}
    else:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=config.normalize_reward)
        policy = "MlpPolicy"
    model = PPO(policy, venv, seed=config.seed, device="cpu", tensorboard_log=tensorboard_log, verbose=0, **ppo)
    if config.mode == "residual":
        with torch.no_grad():
            model.policy.action_net.weight.zero_()
            if model.policy.action_net.bias is not None:
                model.policy.action_net.bias.zero_()
    return model, venv


def run_dir_for(config: TrainConfig) -> Path:
    slug = config.env_id.replace("/", "_")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path(config.runs_dir) / f"{slug}__{config.mode}__{config.seed}__{stamp}"


def train(config: TrainConfig, resume: str | Path | None = None, command: list[str] | None = None) -> Path:
    """Train (or resume) one agent; returns its run directory."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(config.torch_threads)
    config = resolve(config)
    if resume is not None:
        resume = Path(resume)
        run_dir = resume.parent.parent if resume.parent.name == "checkpoints" else resume.parent
    else:
        run_dir = run_dir_for(config)
        run_dir.mkdir(parents=True, exist_ok=False)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    cmd = shlex.join(command if command is not None else [sys.executable, *sys.argv])
    with open(run_dir / "command.txt", "a") as f:
        f.write(cmd + "\n")
    io, meta = make_io(config)
    (run_dir / "agent.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))

    venv = make_vec_env(config)
    if resume is not None:
        from agents.policy import _matching_vecnormalize

        stats = _matching_vecnormalize(resume, run_dir)
        venv = VecNormalize.load(str(stats), venv) if stats else VecNormalize(venv, norm_reward=config.normalize_reward)
        model = PPO.load(resume, env=venv, device="cpu", tensorboard_log=str(run_dir / "tb"))
    else:
        model, venv = new_model(config, venv, meta, str(run_dir / "tb"))
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=config.total_timesteps,
        callback=_callbacks(config, run_dir, meta, venv),
        progress_bar=config.progress_bar,
        reset_num_timesteps=resume is None,
        tb_log_name="ppo",
    )
    wall = time.perf_counter() - t0
    model.save(run_dir / "final_model.zip")
    venv.save(str(run_dir / "vecnormalize.pkl"))
    with open(run_dir / "train_time.txt", "a") as f:
        f.write(f"{model.num_timesteps} timesteps {wall:.1f} s {model.num_timesteps / wall:.0f} steps/s\n")
    venv.close()
    return run_dir
