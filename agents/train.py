"""PPO training (stable-baselines3, torch on CPU) of direct and residual agents.

A run lives in ``runs/{env}__{mode}__{seed}__{time}/``: ``config.yaml`` (the resolved
:class:`~agents.config.TrainConfig`), ``command.txt``, ``agent.yaml`` (what
:func:`agents.policy.load_policy` needs), ``tb/`` (TensorBoard: ``eval/``, ``reward/``,
``track/``, ``diag/`` tags), ``checkpoints/`` (model + VecNormalize), ``final_model.zip``,
``vecnormalize.pkl``, ``best_model.zip`` (best periodic evaluation) and ``train_time.txt``.
"""

from __future__ import annotations

import shlex
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import quad_env  # noqa: F401
from agents.config import TrainConfig, resolve
from agents.policy import AgentPolicy
from agents.runs import make_io, make_vec_env, matching_vecnormalize, raw_columns, run_dir_for, run_dir_of
from agents.wrappers import AgentIO
from quad_env.evaluation import evaluate, summarize

_INFO_TAGS = {
    "track/position_error": lambda i: float(np.linalg.norm(i["position"] - i["reference_position"])),
    "diag/saturation": lambda i: i["saturation"],
    "diag/thrust": lambda i: i["thrust"],
    "diag/gamma": lambda i: i["gamma"],
    "diag/tilt_deg": lambda i: float(np.degrees(i["tilt"])),
    "diag/linearization_valid": lambda i: float(i["linearization_valid"]),
}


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


def train(config: TrainConfig, resume: str | Path | None = None, command: list[str] | None = None) -> Path:
    """Train (or resume) one agent; returns its run directory."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(config.torch_threads)
    config = resolve(config)
    if resume is not None:
        resume = Path(resume)
        run_dir = run_dir_of(resume)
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
        stats = matching_vecnormalize(resume, run_dir)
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
