"""The training run's SB3 callbacks: per-rollout diagnostics (``track/``, ``diag/``,
``reward/``, ``train/`` tags), progress lines, periodic evaluation on the fixed evaluation seeds
(``eval/`` tags, ``best_model.zip``), the linear entropy schedule and checkpoints."""

from __future__ import annotations

import csv
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from agents.config import TrainConfig
from agents.policy import AgentPolicy
from agents.runs import embed
from quad_env.bench.evaluation import evaluate
from quad_env.bench.stats import summarize

#: Diagnostics logged per rollout; each works on one env's info and on the batch's info arrays.
INFO_TAGS = {
    "track/position_error": lambda i: np.linalg.norm(i["position"] - i["reference_position"], axis=-1),
    "diag/saturation": lambda i: i["saturation"],
    "diag/thrust": lambda i: i["thrust"],
    "diag/gamma": lambda i: i["gamma"],
    "diag/tilt_deg": lambda i: np.degrees(i["tilt"]),
    "diag/linearization_valid": lambda i: np.asarray(i["linearization_valid"], dtype=float),
}


def batched_env(venv: Any) -> Any:
    """The :class:`~agents.vec.QuadSB3VecEnv` under SB3's wrappers, or None."""
    from agents.vec import QuadSB3VecEnv

    while not isinstance(venv, QuadSB3VecEnv) and hasattr(venv, "venv"):
        venv = venv.venv
    return venv if isinstance(venv, QuadSB3VecEnv) else None


class InfoLogger(BaseCallback):
    """Per-rollout means of tracking error, reward terms and linearisation diagnostics; failure
    rate and termination reasons (read as arrays from the batched env, per dict otherwise)."""

    def _on_training_start(self) -> None:
        self.batched = batched_env(self.training_env)

    def _on_rollout_start(self) -> None:
        self.sums: dict[str, list[float]] = defaultdict(list)
        self.ends = {"terminated": 0, "episodes": 0}

    def _add(self, info: Any) -> None:
        for tag, fn in INFO_TAGS.items():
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

    def __init__(self, total: int, name: str, interval: float = 10.0) -> None:
        super().__init__()
        self.total, self.name, self.interval, self.last_eval = total, name, interval, None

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
        left = max(self.total - done, 0) / max(rate, 1e-9)
        ev = "" if self.last_eval is None else ", eval " + ", ".join(
            f"{r.scenario} {100 * r.rmse:.1f} cm" + (f" ({r.failure_rate:.0%} failed)" if r.failure_rate else "")
            for r in self.last_eval)  # fmt: skip
        print(f"[{self.name}] {self.num_timesteps:,} timesteps, {rate:,.0f}/s{ev}, ETA {left:.0f} s", flush=True)

    def _on_training_end(self) -> None:
        self.report(time.perf_counter())


class PeriodicEval(BaseCallback):
    """Evaluate the current policy through quad_env.bench.evaluation on fixed evaluation seeds at
    the start, every ``config.run.eval_freq`` timesteps and at the end; the best mean RMSE so far is saved as
    ``best_model.zip``, and every evaluation is a row of the run's ``eval.csv`` (:data:`CURVE_COLUMNS`:
    the learning curve, against timesteps and the training's wall time without the evaluations)."""

    def __init__(self, config: TrainConfig, run_dir: Path, meta: dict, vecnorm: Any,
                 progress: Progress | None) -> None:  # fmt: skip
        super().__init__()
        self.config, self.run_dir, self.meta, self.vecnorm, self.progress = config, run_dir, meta, vecnorm, progress
        self.next_eval, self.best = config.run.eval_freq, np.inf
        self._t0, self._eval_s, self._last = 0.0, 0.0, -1

    def _on_training_start(self) -> None:
        self._t0, self._eval_s = time.perf_counter(), 0.0
        if self.config.run.eval_freq:
            self.next_eval = self.num_timesteps + self.config.run.eval_freq
            self.evaluate_now()

    def _on_step(self) -> bool:
        if self.config.run.eval_freq and self.num_timesteps >= self.next_eval:
            self.next_eval += self.config.run.eval_freq
            self.evaluate_now()
        return True

    def _on_training_end(self) -> None:
        if self.config.run.eval_freq and self._last != self.num_timesteps:  # the final policy's point
            self.evaluate_now()

    def evaluate_now(self) -> None:
        c, vn = self.config, self.vecnorm
        t_start, self._last = time.perf_counter(), self.num_timesteps
        policy = AgentPolicy(self.model, self.meta, vn.obs_rms if vn else None, vn.clip_obs if vn else 10.0)
        rows = summarize(evaluate(policy, "agent", c.run.eval_scenarios, c.run.eval_episodes, c.env.id, c.env.kwargs))
        write_curve(self.run_dir / "eval.csv", self.num_timesteps, t_start - self._t0 - self._eval_s, rows)
        self._eval_s += time.perf_counter() - t_start
        for r in rows:
            self.logger.record(f"eval/rmse_{r.scenario}", r.rmse)
            self.logger.record(f"eval/failure_rate_{r.scenario}", r.failure_rate)
        mean = float(np.mean([r.rmse for r in rows]))
        self.logger.record("eval/rmse_mean", mean)
        if self.progress is not None:
            self.progress.last_eval = rows
        if mean < self.best:
            self.best = mean
            self.model.save(self.run_dir / "best_model.zip")
            stats = None
            if vn is not None:
                vn.save(str(self.run_dir / "best_vecnormalize.pkl"))
                stats = self.run_dir / "best_vecnormalize.pkl"
            embed(self.run_dir / "best_model.zip", self.meta, stats)


#: The columns of a run's ``eval.csv``: one row per evaluation and scenario.
CURVE_COLUMNS = ("timesteps", "train_wall_s", "scenario", "rmse", "failure_rate")


def write_curve(path: Path, timesteps: int, wall_s: float, rows: Any) -> None:
    """Append one evaluation's rows (:class:`~quad_env.bench.stats.SummaryRow`) to ``path``."""
    new = not path.exists()
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(CURVE_COLUMNS)
        for r in rows:
            w.writerow([timesteps, f"{wall_s:.2f}", r.scenario, f"{r.rmse:.6g}", f"{r.failure_rate:.6g}"])


class EntropySchedule(BaseCallback):
    """``ent_coef: lin_<value>``: the entropy bonus decays linearly to 0 over the run (SB3 takes
    only a constant), set before each rollout's update from the run's progress."""

    def __init__(self, start: float) -> None:
        super().__init__()
        self.start = start

    def _on_rollout_end(self) -> None:
        self.model.ent_coef = self.start * self.model._current_progress_remaining
        self.logger.record("train/ent_coef", self.model.ent_coef)

    def _on_step(self) -> bool:
        return True


def callbacks(config: TrainConfig, run_dir: Path, meta: dict, vecnorm: Any, resumed: bool = False) -> list:
    """The callbacks of one training run."""
    from agents.train import LinearSchedule, schedule

    progress = Progress(config.total_timesteps, run_dir.name) if config.run.progress_bar else None
    cbs: list = [InfoLogger(), PeriodicEval(config, run_dir, meta, vecnorm, progress)]
    cbs += [progress] if progress else []
    ent = schedule(config.ppo.get("ent_coef", 0.0))
    if isinstance(ent, LinearSchedule):
        cbs.append(EntropySchedule(ent.value))
    if config.imitation is not None and config.imitation.critic_warmup and not resumed:  # a resumed run's actor trains
        from agents.imitation import CriticWarmup

        cbs.append(CriticWarmup(config.imitation.critic_warmup))
    if config.run.checkpoint_freq:
        cbs.append(CheckpointCallback(max(1, config.run.checkpoint_freq // config.n_envs), str(run_dir / "checkpoints"),
                                      save_vecnormalize=True))  # fmt: skip
    return cbs
