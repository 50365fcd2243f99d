"""The benchmark's training step: the agents of each kind and seed, trained as parallel tasks and
cached, so a rerun trains only what is missing.

A run is ``agents.train.train`` on the kind's :class:`~agents.config.TrainConfig`; its cache key
(:func:`train_key`) is the resolved configuration, so any change of a kind's settings (or of a
residual's tuned base) trains anew.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quad_env.bench.cache import Cache, key
from quad_env.bench.jobs import PolicySpec, run_parallel


@dataclass(frozen=True)
class TrainTask:
    """One training run of the benchmark: ``kind`` (:data:`agents.registry.AGENTS`) with ``seed``
    for ``timesteps``, on ``scenario`` (None: the kind's own), its run folder under ``runs_dir``.
    A budget below a cloned kind's own (a smoke run) shrinks its cloning in proportion: as many
    cloning env steps as PPO timesteps, a teacher trained for as many (:meth:`imitation_sets`)."""

    kind: str
    seed: int
    timesteps: int
    scenario: str | None
    runs_dir: str
    eval_freq: int = 0  # timesteps between the run's evaluations for its learning curve (0: none)
    vehicle: str = "hummingbird"  # the vehicle it trains on (env.kwargs.vehicle; its base design's model)

    def config(self, run: Mapping[str, Any] | None = None) -> Any:
        """The run's :class:`~agents.config.TrainConfig` (``run``: bookkeeping keys of its run section)."""
        from agents.config import TrainConfig

        sets = {"run.seed": self.seed, "ppo.n_timesteps": self.timesteps, "run.eval_freq": self.eval_freq,
                **self.imitation_sets()}  # fmt: skip
        sets.update({f"run.{k}": v for k, v in (run or {}).items()})
        if self.scenario is not None:
            sets["env.scenario"] = self.scenario
        sets.update(self.vehicle_sets())
        return TrainConfig.of(self.kind, sets)

    def vehicle_sets(self) -> dict[str, str]:
        """The setting that trains on :attr:`vehicle` (none on the Hummingbird, every kind's default)."""
        return {} if self.vehicle == "hummingbird" else {"env.kwargs.vehicle": self.vehicle}

    def imitation_sets(self) -> dict[str, int]:
        """The cloning's settings of a smoke run (``timesteps`` below the kind's own budget), else none."""
        from agents.config import TrainConfig

        kind = TrainConfig.of(self.kind)
        i = kind.imitation
        if i is None or self.timesteps >= kind.total_timesteps:
            return {}
        out = {"imitation.steps": max(1, self.timesteps // (kind.n_envs * (i.rounds + 1)))}
        return {**out, "imitation.teacher_timesteps": self.timesteps} if kind.imitation_teacher else out

    def command(self) -> list[str]:
        """The ``quad-env train`` command that reruns this run alone."""
        return ["quad-env", "train", "--kind", self.kind, "--seed", str(self.seed), "--timesteps",
                str(self.timesteps), "--runs-dir", self.runs_dir, "--eval-freq", str(self.eval_freq),
                "--checkpoint-freq", "0",
                *(["--train-scenario", self.scenario] if self.scenario else []),
                *(x for k, v in {**self.imitation_sets(), **self.vehicle_sets()}.items()
                  for x in ("--set", f"{k}={v}"))]  # fmt: skip


@dataclass(frozen=True)
class Trained:
    """A finished training run: its kind, seed, model file and wall time [s] (NaN: not trained here)."""

    kind: str
    seed: int
    model: str
    wall_s: float


def agent_spec(run: Trained) -> PolicySpec:
    """The evaluation recipe of a trained agent, labelled ``ppo_<kind>/s<seed>``."""
    return PolicySpec(f"ppo_{run.kind}/s{run.seed}", "agents.policy:load_policy", (("path", run.model),))


def train_key(task: TrainTask) -> str:
    """The cache key of a training run: its configuration (the kind file's values included) without
    ``run.runs_dir``, with a residual's base at its tuned setting (``agents.bases.base_setting``:
    a re-tuned base is another run) and a student's teacher's configuration."""
    return key(_key_fields(task.config()))


def _key_fields(cfg: Any) -> dict:
    """A configuration's cache fields: its mapping, its base's tuned setting and, for a student,
    its teacher's own (a changed teacher is another student)."""
    from agents.bases import base_setting
    from agents.config import TrainConfig

    config = cfg.to_dict()
    config["run"].pop("runs_dir")
    if cfg.mode == "residual" and base_setting(cfg.base):
        config["base_kwargs"] = base_setting(cfg.base)
    if cfg.imitation_teacher:
        config["teacher"] = _key_fields(TrainConfig.of(cfg.imitation.expert))
    return config


def _train_one(task: TrainTask) -> Trained:
    """One training run (a process-pool or Ray task)."""
    os.environ["OMP_NUM_THREADS"] = "1"
    from agents.train import train

    cfg = task.config({"runs_dir": task.runs_dir, "progress_bar": True, "checkpoint_freq": 0})
    t0 = time.perf_counter()
    run_dir = train(cfg, command=task.command())
    wall = time.perf_counter() - t0
    if task.eval_freq:  # the training's own time: the learning curve's evaluations are not training
        import yaml

        from agents.curves import read_curve

        cloning = run_dir / "imitation.yaml"  # before PPO (and its curve's clock): a teacher, the cloning
        wall = float(read_curve(run_dir).wall_s[-1])
        wall += yaml.safe_load(cloning.read_text())["wall_s"] if cloning.is_file() else 0.0
    return Trained(task.kind, task.seed, str(run_dir / "final_model.zip"), wall)


def train_agents(kinds: Sequence[str], seeds: int, timesteps: Mapping[str, int], scenario: str | None,
                 runs_dir: str, workers: int, backend: str = "process",
                 cache_dir: str | Path | None = None, eval_freq: int = 0,
                 vehicle: str = "hummingbird") -> list[Trained]:  # fmt: skip
    """Train ``seeds`` x ``kinds`` agents as parallel tasks (local processes or Ray), the longest
    first; ``timesteps`` per kind; ``scenario`` None: each kind's own; on ``vehicle``. Each run
    prints its progress; with ``eval_freq`` it evaluates itself that many timesteps apart (its
    learning curve).

    With ``cache_dir`` a finished run is recorded there as it finishes (:func:`train_key`); a rerun
    reuses the runs whose model is still on disk and says so. Returns the runs by kind, then seed.
    """
    tasks = [TrainTask(kind, seed, timesteps[kind], scenario, runs_dir, eval_freq, vehicle) for seed in range(seeds)
             for kind in kinds]  # fmt: skip
    cache = Cache(cache_dir)
    keys = [train_key(t) for t in tasks] if cache_dir is not None else [""] * len(tasks)
    out: list[Trained | None] = []
    for k in keys:
        hit = cache.load("train", k) if k else None
        ok = isinstance(hit, Trained) and Path(hit.model).exists()
        out.append(hit if ok else None)
        if ok:
            print(f"reused training run {hit.kind} seed {hit.seed}: {hit.model}", flush=True)
    # the longest runs first: the short ones fill the other workers meanwhile
    todo = sorted((i for i, r in enumerate(out) if r is None),
                  key=lambda i: -(tasks[i].timesteps + tasks[i].config().cloning_steps))  # fmt: skip

    def done(k: int, result: Trained) -> None:
        print(f"trained {result.kind} seed {result.seed} in {result.wall_s:.0f} s -> {result.model}", flush=True)
        out[todo[k]] = result
        if keys[todo[k]]:
            cache.store("train", keys[todo[k]], result)

    if todo:
        run_parallel(_train_one, [tasks[i] for i in todo], backend, min(workers, len(todo)), on_done=done)
    return sorted((r for r in out if r is not None), key=lambda r: (r.kind, r.seed))
