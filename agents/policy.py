"""A trained agent behind the shared controller interface (``predict`` / ``reset`` / ``env_kwargs``).

:func:`load_policy` restores a run's model, its observation-normalisation statistics and its
:class:`~agents.wrappers.AgentIO` (mode, residual scale, integral), so that
``quad_env.bench.evaluation`` runs it on the raw env exactly like the baselines.
"""

from __future__ import annotations

import pickle
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.registry import actor_of
from agents.runs import config_from_run, embedded, make_vec_env, matching_vecnormalize, run_dir_of
from agents.wrappers import AgentIO


class AgentPolicy:
    """SB3 model + observation normalisation + agent I/O as one controller.

    Args:
        model: The SB3 model (its ``predict`` maps normalised observations to a in [-1, 1]^3).
        meta: The run's ``agent.yaml`` (:func:`agents.runs.make_io`): the agent I/O, the env
            arguments and the actor, whose registry entry says which columns are only scaled.
        obs_rms: The training run's observation statistics (None: no normalisation).
        clip_obs: Their clip bound.
        name: Controller name in evaluation records.
    """

    #: ``predict`` takes a batch (the agent I/O is batched), as the baselines' does.
    batched = True

    def __init__(self, model: Any, meta: dict, obs_rms: Any | None, clip_obs: float = 10.0, name: str = "agent",
                 epsilon: float = 1e-8) -> None:  # fmt: skip
        spec = actor_of(meta)
        self.model, self.io, self.obs_rms = model, AgentIO.from_meta(meta), obs_rms
        self.raw_columns, self.raw_scale, self.raw_pool = spec.raw_columns(meta), spec.raw_scale(), spec.raw_pool(meta)
        self.clip_obs, self.epsilon, self.name = clip_obs, epsilon, name
        self._env_kwargs = dict(meta.get("env_kwargs") or {})
        self._fresh = True
        #: A recurrent actor's LSTM state (None: zero, an episode's start).
        self.recurrent, self._state = spec.recurrent, None
        #: A privileged actor (a teacher) reads its env's truth: it flies one env it is bound to
        #: (:meth:`bind`, which the evaluation calls), and never a batch.
        self.privileged = self.io.privileged_actor
        self.batched = not self.privileged
        self._env: Any = None

    def bind(self, env: Any) -> None:
        """The env a privileged actor flies (its plant parameters and noise-free observations);
        nothing for any other agent."""
        self._env = env.unwrapped if self.privileged else None

    def env_kwargs(self) -> dict:
        return dict(self._env_kwargs)

    def reset(self) -> None:
        self._fresh, self._state = True, None

    def _normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        from agents.residual_policy import normalize

        return normalize(obs, self.obs_rms.mean, self.obs_rms.var, self.clip_obs, self.epsilon, self.raw_columns,
                         self.raw_scale, self.raw_pool)  # fmt: skip

    def predict(self, observation: np.ndarray, state: object = None, episode_start: object = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:  # fmt: skip
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        fresh, self._fresh = self._fresh, False
        truth = None
        if self.privileged:
            if self._env is None or len(batch) != 1:
                raise ValueError("a privileged actor flies one env it reads the truth of: call bind(env) with it "
                                 "(quad_env.bench.evaluate does) and give one observation at a time")  # fmt: skip
            truth = self._env.true_observation()[None]
        aug = self.io.reset(batch, true_obs=truth) if fresh else self.io.observe(batch, truth)
        if fresh and self.privileged:
            aug = self.io.set_privileged(aug, self._env.fx.privileged())
        if self.recurrent:  # its memory from the episode's start (an SB3 model's predict carries it)
            starts = np.full(len(batch), fresh)
            a, self._state = self.model.predict(self._normalize(aug), state=self._state, episode_start=starts,
                                                deterministic=deterministic)  # fmt: skip
        else:
            a, _ = self.model.predict(self._normalize(aug), deterministic=deterministic)
        v = self.io.action(a).astype(np.float32)
        return (v[0] if single else v), None


def load_policy(path: str | Path, name: str | None = None, vehicle: str | None = None) -> AgentPolicy:
    """Load a saved agent: ``final_model.zip`` or ``best_model.zip`` on its own (they carry their
    agent I/O and observation statistics, :func:`agents.runs.embed`), or a checkpoint (or a zip of
    an older version) from its run directory (``agent.yaml``, the matching VecNormalize file).
    ``name``: the controller's name in records (default: the run folder's name). ``vehicle``: fly
    it on another vehicle than it was trained on (the transfer table): its env is built for that
    vehicle and its base design and guard assume it (:func:`agents.bases.base_design`), while
    its actor and observation statistics stay the trained ones."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no saved agent at {path}")
    run_dir = run_dir_of(path)
    inside = embedded(path)
    if inside is not None:
        meta, pickled = inside
        vn = None if pickled is None else pickle.loads(pickled)
    else:
        if not (run_dir / "agent.yaml").exists():
            raise FileNotFoundError(f"{path} carries no agent.yaml and its folder has none: not a quad_env run's model")
        meta = yaml.safe_load((run_dir / "agent.yaml").read_text())
        stats = matching_vecnormalize(path, run_dir)
        vn = None
        if stats is not None:
            with open(stats, "rb") as f:
                vn = pickle.load(f)
    if vehicle is not None:
        from quad_env.params import VEHICLES

        if vehicle not in VEHICLES:
            raise ValueError(f"vehicle must be one of {sorted(VEHICLES)}, got {vehicle!r}")
        env = {k: v for k, v in (meta.get("env_kwargs") or {}).items() if k != "vehicle"}
        meta = {
            **meta,
            "vehicle": vehicle,
            "env_kwargs": env if vehicle == "hummingbird" else {**env, "vehicle": vehicle},
        }
    import torch

    torch.set_num_threads(1)
    model = actor_of(meta).algorithm().load(path, device="cpu")
    obs_rms, clip_obs = (None, 10.0) if vn is None else (vn.obs_rms, vn.clip_obs)
    default = run_dir.name if (run_dir / "config.yaml").exists() else path.stem
    return AgentPolicy(model, meta, obs_rms, clip_obs, name or default)


def kind_of(path: str | Path) -> str:
    """The agent kind of a saved model (what the benchmark labels it with): from the zip
    (:func:`agents.runs.embedded`), else from its run's ``config.yaml``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no saved agent at {path}")
    inside = embedded(path)
    if inside is not None and "kind" in inside[0]:
        return str(inside[0]["kind"])
    run_dir = run_dir_of(path)
    if not (run_dir / "config.yaml").exists():
        raise FileNotFoundError(f"{path} carries no agent kind and its folder has no config.yaml")
    return config_from_run(run_dir).kind


def identity(path: str | Path) -> tuple[str, int | None]:
    """(kind, training seed) of a saved agent: the kind as :func:`kind_of`, the seed from its run's
    ``config.yaml`` (None where the zip is not in its run folder). Raises FileNotFoundError, with
    what is missing, for a file that is not a quad_env agent (an rl-zoo3 zip, say)."""
    kind = kind_of(path)
    run_dir = run_dir_of(Path(path))
    seed = config_from_run(run_dir).run.seed if (run_dir / "config.yaml").exists() else None
    return kind, seed


def vehicle_of(path: str | Path) -> str:
    """The vehicle a saved agent was trained on (and flies): from the zip's I/O record, else from
    its run's ``config.yaml`` (:func:`agents.wrappers.meta_vehicle`)."""
    from agents.wrappers import meta_vehicle

    inside = embedded(path)
    if inside is not None:
        return meta_vehicle(inside[0])
    return str(config_from_run(run_dir_of(Path(path))).env.kwargs.get("vehicle", "hummingbird"))


def make_eval_vec_env(path: str | Path, scenario: str = "nominal", n_envs: int = 1) -> Any:
    """A VecEnv on which SB3's ``evaluate_policy(PPO.load(path), venv)`` runs a saved agent.

    The run's AgentEnv wrapper and its frozen observation normalisation (no reward
    normalisation), on ``scenario`` and the figure-8 (whatever reference the run trained on).
    """
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    run_dir = run_dir_of(path)
    saved = config_from_run(run_dir)
    residual = None if saved.residual is None else replace(saved.residual, penalty=0.0)
    config = replace(saved, env=replace(saved.env, scenario=scenario, vec_env="dummy", reference="figure8"),
                     residual=residual, ppo={**saved.ppo, "n_envs": n_envs})  # fmt: skip
    venv = make_vec_env(config)
    stats = matching_vecnormalize(path, run_dir)
    if stats is None:
        return venv
    venv = VecNormalize.load(str(stats), venv)
    venv.training, venv.norm_reward = False, False
    return venv
