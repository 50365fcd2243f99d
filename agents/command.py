"""What ``quad-env train`` and ``quad-env experiments`` do with their arguments: a configuration
from a kind, a file or a saved run, with the flags and ``--set`` overrides applied, checked in full
before anything is built (so a wrong kind, key or scenario leaves no run folder)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.checks import check
from agents.config import TrainConfig, apply_override, file_fields

#: The convenience flags of ``quad-env train`` and the configuration key each sets.
FLAG_KEYS = {"env_id": "env.id", "timesteps": "ppo.n_timesteps", "seed": "run.seed",
             "train_scenario": "env.scenario", "n_envs": "ppo.n_envs", "eval_freq": "run.eval_freq",
             "checkpoint_freq": "run.checkpoint_freq", "runs_dir": "run.runs_dir"}  # fmt: skip


def configure(kind: str | None = None, config: str | None = None, resume: str | None = None,
              flags: Mapping[str, Any] | None = None, sets: Sequence[str] = ()) -> TrainConfig:  # fmt: skip
    """The configuration of a run: the kind (``kind``, a name or a kind file), a configuration file
    (``config``) or the run of a saved model (``resume``), then ``flags`` (:data:`FLAG_KEYS` names,
    None: not given) and ``sets`` (``section.key=value``). Raises ValueError/TypeError for anything
    a run would fail on (:func:`agents.checks.check`)."""
    if sum(x is not None for x in (kind, config, resume)) > 1:
        raise ValueError("give one of --kind, --config and --resume")
    if resume is not None:
        from agents.runs import run_dir_of

        if not Path(resume).is_file():
            raise ValueError(f"no saved model at {resume}")
        config = str(run_dir_of(resume) / "config.yaml")
    if config is not None and not Path(config).is_file():
        raise ValueError(f"no configuration file {config}")
    fields: dict[str, Any] = file_fields(config) if config is not None else {"kind": kind or "residual"}
    for name, value in (flags or {}).items():
        if value is not None:
            apply_override(fields, f"{FLAG_KEYS[name]}={value}")
    for assignment in sets:
        apply_override(fields, assignment)
    result = TrainConfig.from_dict(fields)
    check(result)
    return result


def rounding_note(asked: int | None, config: TrainConfig) -> str | None:
    """The line that says PPO trains whole rollouts, where ``asked`` timesteps were rounded up."""
    if asked is None or asked == config.total_timesteps:
        return None
    return (f"--timesteps {asked:,}: PPO trains whole rollouts of {config.ppo['n_steps']} steps x {config.n_envs} "
            f"envs, so this run trains {config.total_timesteps:,} timesteps (config.yaml says so)")  # fmt: skip
