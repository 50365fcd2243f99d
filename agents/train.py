"""PPO training (stable-baselines3, torch on CPU) of direct and residual agents.

A run lives in ``runs/{env}__{kind}__{seed}__{time}/``: ``config.yaml`` (the resolved
:class:`~agents.config.TrainConfig`), ``command.txt``, ``agent.yaml`` (what
:func:`agents.policy.load_policy` needs), ``tb/`` (TensorBoard: ``eval/``, ``reward/``,
``track/``, ``diag/`` tags), ``checkpoints/`` (model + VecNormalize), ``final_model.zip``,
``vecnormalize.pkl``, ``best_model.zip`` (best periodic evaluation) and ``train_time.txt``. The two
model zips carry ``agent.yaml`` and their VecNormalize statistics inside
(:func:`agents.runs.embed`), so each loads on its own; a checkpoint loads from its run directory.
``command.txt`` holds a command that reruns the run (into a new folder): the ``quad-env train``
command line that started it, or ``quad-env train --config <run>/config.yaml``.
"""

from __future__ import annotations

import shlex
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import quad_env  # noqa: F401
from agents.config import TrainConfig, policy_kwargs, resolve
from agents.policy import AgentPolicy
from agents.registry import actor
from agents.runs import embed, make_io, make_vec_env, matching_vecnormalize, run_dir_for, run_dir_of
from quad_env.bench.evaluation import evaluate
from quad_env.bench.stats import summarize

# Diagnostics logged per rollout; each works on one env's info and on the batch's info arrays.
_INFO_TAGS = {
    "track/position_error": lambda i: np.linalg.norm(i["position"] - i["reference_position"], axis=-1),
    "diag/saturation": lambda i: i["saturation"],
    "diag/thrust": lambda i: i["thrust"],
    "diag/gamma": lambda i: i["gamma"],
    "diag/tilt_deg": lambda i: np.degrees(i["tilt"]),
    "diag/linearization_valid": lambda i: np.asarray(i["linearization_valid"], dtype=float),
}


def _batched_env(venv: Any) -> Any:
    """The :class:`~agents.vec.QuadSB3VecEnv` under SB3's wrappers, or None."""
    from agents.vec import QuadSB3VecEnv

    while not isinstance(venv, QuadSB3VecEnv) and hasattr(venv, "venv"):
        venv = venv.venv
    return venv if isinstance(venv, QuadSB3VecEnv) else None


def _callbacks(config: TrainConfig, run_dir: Path, meta: dict, vecnorm: Any) -> list:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

    class InfoLogger(BaseCallback):
        """Per-rollout means of tracking error, reward terms and linearisation diagnostics; failure
        rate and termination reasons (read as arrays from the batched env, per dict otherwise)."""

        def _on_training_start(self) -> None:
            self.batched = _batched_env(self.training_env)

        def _on_rollout_start(self) -> None:
            self.sums: dict[str, list[float]] = defaultdict(list)
            self.ends = {"terminated": 0, "episodes": 0}

        def _add(self, info: Any) -> None:
            for tag, fn in _INFO_TAGS.items():
                self.sums[tag].append(float(np.mean(fn(info))))
            for k, v in info.items():
                if k.startswith("reward_"):
                    self.sums[f"reward/{k[7:]}"].append(float(np.mean(v)))

        def _on_step(self) -> bool:
            if self.batched is not None:
                self._add(self.batched.batch_info)
            for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
                if self.batched is None:
                    self._add(info)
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

    class Progress(BaseCallback):
        """One line per ``interval`` seconds: timesteps, rate, the latest evaluation's RMSE and failure
        rate per scenario, ETA (stdout, so the benchmark's parallel pool shows every run's progress)."""

        def __init__(self, interval: float = 10.0) -> None:
            super().__init__()
            self.interval, self.last_eval = interval, None

        def _on_training_start(self) -> None:
            self.t0 = self.t_last = time.perf_counter()
            self.start = self.num_timesteps

        def _on_step(self) -> bool:
            now = time.perf_counter()
            if now - self.t_last >= self.interval:
                self.t_last = now
                self.report(now)
            return True

        def report(self, now: float) -> None:
            done = self.num_timesteps - self.start
            rate = done / max(now - self.t0, 1e-9)
            left = max(config.total_timesteps - done, 0) / max(rate, 1e-9)
            ev = (
                ""
                if self.last_eval is None
                else ", eval "
                + ", ".join(
                    f"{r.scenario} {100 * r.rmse:.1f} cm"
                    + (f" ({r.failure_rate:.0%} failed)" if r.failure_rate else "")
                    for r in self.last_eval
                )
            )
            print(f"[{run_dir.name}] {self.num_timesteps:,} timesteps, {rate:,.0f}/s{ev}, ETA {left:.0f} s",
                  flush=True)  # fmt: skip

        def _on_training_end(self) -> None:
            self.report(time.perf_counter())

    class PeriodicEval(BaseCallback):
        """Evaluate the current policy through quad_env.bench.evaluation on fixed evaluation seeds."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval, self.best = config.eval_freq, np.inf

        def _on_step(self) -> bool:
            if config.eval_freq and self.num_timesteps >= self.next_eval:
                self.next_eval += config.eval_freq
                self.evaluate_now()
            return True

        def evaluate_now(self) -> None:
            policy = AgentPolicy(self.model, meta, vecnorm.obs_rms if vecnorm else None,
                                 vecnorm.clip_obs if vecnorm else 10.0)  # fmt: skip
            rows = summarize(evaluate(policy, "agent", config.eval_scenarios, config.eval_episodes, config.env_id,
                                      config.env_kwargs))  # fmt: skip
            for r in rows:
                self.logger.record(f"eval/rmse_{r.scenario}", r.rmse)
                self.logger.record(f"eval/failure_rate_{r.scenario}", r.failure_rate)
            mean = float(np.mean([r.rmse for r in rows]))
            self.logger.record("eval/rmse_mean", mean)
            if progress is not None:
                progress.last_eval = rows
            if mean < self.best:
                self.best = mean
                self.model.save(run_dir / "best_model.zip")
                stats = None
                if vecnorm is not None:
                    vecnorm.save(str(run_dir / "best_vecnormalize.pkl"))
                    stats = run_dir / "best_vecnormalize.pkl"
                embed(run_dir / "best_model.zip", meta, stats)

    class EntropySchedule(BaseCallback):
        """``ent_coef: lin_<value>``: the entropy bonus decays linearly to 0 over the run (SB3
        takes only a constant), set before each rollout's update from the run's progress."""

        def __init__(self, start: float) -> None:
            super().__init__()
            self.start = start

        def _on_rollout_end(self) -> None:
            self.model.ent_coef = self.start * self.model._current_progress_remaining
            self.logger.record("train/ent_coef", self.model.ent_coef)

        def _on_step(self) -> bool:
            return True

    progress = Progress() if config.progress_bar else None
    cbs: list = [InfoLogger(), PeriodicEval(), *([progress] if progress else [])]
    ent = schedule(config.ppo.get("ent_coef", 0.0))
    if isinstance(ent, LinearSchedule):
        cbs.append(EntropySchedule(ent.value))
    if config.checkpoint_freq:
        cbs.append(CheckpointCallback(max(1, config.checkpoint_freq // config.n_envs), str(run_dir / "checkpoints"),
                                      save_vecnormalize=True))  # fmt: skip
    return cbs


class LinearSchedule:
    """``value * progress_remaining``: from ``value`` at the start to 0 at the end (picklable)."""

    def __init__(self, value: float) -> None:
        self.value = float(value)

    def __call__(self, progress_remaining: float) -> float:
        return self.value * progress_remaining


def schedule(value: float | str) -> float | LinearSchedule:
    """A constant, or rl-zoo3's ``"lin_<value>"``: linear decay to 0 over the run."""
    if isinstance(value, str):
        if not value.startswith("lin_"):
            raise ValueError(f"a schedule is a number or 'lin_<number>', got {value!r}")
        return LinearSchedule(float(value[4:]))
    return float(value)


def new_model(config: TrainConfig, venv: Any, meta: dict, tensorboard_log: str | None = None) -> tuple[Any, Any]:
    """A fresh PPO model on ``venv`` wrapped in its observation normalisation; returns (model, venv).

    ``config`` must be resolved (:func:`agents.config.resolve`). Residual agents start with a zeroed
    mean head: before learning, the deterministic agent is its base (the law or a design).
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.residual_policy import PartialVecNormalize, hand_design, hand_weights

    ppo = dict(config.ppo)
    spec = actor(config.actor)
    cols = spec.raw_columns(meta)
    if cols is None:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True)
    else:
        venv = PartialVecNormalize(venv, cols, spec.raw_scale(), spec.raw_pool(meta), norm_obs=True, norm_reward=True)
    ppo["policy_kwargs"] = {**policy_kwargs(config), **spec.policy_kwargs(meta, meta["n_estimates"])}
    for key in ("learning_rate", "clip_range"):
        ppo[key] = schedule(ppo[key]) if key in ppo else ppo.get(key)
    if isinstance(ppo.get("ent_coef"), str):  # "lin_<value>": starts at value, EntropySchedule decays it
        ppo["ent_coef"] = schedule(ppo["ent_coef"]).value
    ppo = {k: v for k, v in ppo.items() if v is not None}
    model = PPO(
        spec.policy_class(), venv, seed=config.seed, device="cpu", tensorboard_log=tensorboard_log, verbose=0, **ppo
    )
    if config.mode == "residual":
        with torch.no_grad():
            model.policy.action_net.weight.zero_()
            if model.policy.action_net.bias is not None:
                model.policy.action_net.bias.zero_()
            if config.actor_init != "zero":
                w = hand_weights(model.policy, config.observer_taus, np.asarray(config.residual_scale),
                                 hand_design(config.actor_init), spec.raw_scale())  # fmt: skip
                model.policy.action_net.weight.copy_(torch.as_tensor(w))
    return model, venv


def train(config: TrainConfig, resume: str | Path | None = None, command: list[str] | None = None) -> Path:
    """Train (or resume) one agent; returns its run directory."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)  # the batched env's threads get the other cores
    config = resolve(config)
    if resume is not None:
        resume = Path(resume)
        run_dir = run_dir_of(resume)
    else:
        run_dir = base = run_dir_for(config)
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        for k in range(2, 1000):  # runs started in the same second (parallel jobs) get -2, -3, ...
            try:
                run_dir.mkdir()
                break
            except FileExistsError:
                run_dir = base.with_name(f"{base.name}-{k}")
    if resume is None:  # a resumed run keeps the config it was started with
        (run_dir / "config.yaml").write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    rerun = ["quad-env", "train", "--config", str(run_dir / "config.yaml")]
    cmd = shlex.join(command if command is not None else rerun)
    with open(run_dir / "command.txt", "a") as f:
        f.write(cmd + "\n")
    io, meta = make_io(config)
    (run_dir / "agent.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))

    venv = make_vec_env(config)
    if resume is not None:
        stats = matching_vecnormalize(resume, run_dir)
        venv = VecNormalize.load(str(stats), venv) if stats else VecNormalize(venv)
        model = PPO.load(resume, env=venv, device="cpu", tensorboard_log=str(run_dir / "tb"))
    else:
        model, venv = new_model(config, venv, meta, str(run_dir / "tb"))
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=config.total_timesteps,
        callback=_callbacks(config, run_dir, meta, venv),
        progress_bar=False,
        reset_num_timesteps=resume is None,
        tb_log_name="ppo",
    )
    wall = time.perf_counter() - t0
    checkpoints = run_dir / "checkpoints"
    if checkpoints.is_dir() and not any(checkpoints.iterdir()):
        checkpoints.rmdir()  # no checkpoint fell inside the run: no empty folder that says otherwise
    model.save(run_dir / "final_model.zip")
    venv.save(str(run_dir / "vecnormalize.pkl"))
    embed(run_dir / "final_model.zip", meta, run_dir / "vecnormalize.pkl")
    with open(run_dir / "train_time.txt", "a") as f:
        f.write(f"{model.num_timesteps} timesteps {wall:.1f} s {model.num_timesteps / wall:.0f} steps/s\n")
    venv.close()
    return run_dir
