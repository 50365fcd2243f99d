"""Behaviour cloning of a hand design before PPO (bootstrapping RL with imitation).

A direct agent starts from nothing: PPO needs millions of steps before its linear actor flies the
figure-8 (docs/agents.md). Cloning a design first and fine-tuning it with PPO after (Xing et al.,
"Bootstrapping reinforcement learning with imitation for vision-based agile flight", 2024) gives
PPO a start that already flies. Three steps, each here:

1. :func:`rollouts` -- the expert design (a :class:`baselines.base.ResidualBase` of
   :data:`baselines.CONTROLLERS`, e.g. ``kalman``) flies the training envs themselves, through the
   agent's own I/O: each step its v goes in as the agent action v / v_max (which the direct map
   sends back to v exactly inside the Box; the env clips at the Box either way, which the design's
   estimator assumes), so the agent's observer and normalisation see the expert's trajectories as
   they would their own. It records the raw agent observations and the expert's actions a = v /
   v_max clipped to [-1, 1], the policy's action space.
2. :func:`clone` -- the policy's mean action regressed onto those actions (mean squared error in
   the policy's action space, Adam), on the observations normalised by the statistics the
   rollouts left.
3. :class:`CriticWarmup` -- the first PPO rollouts train the critic only (the actor's parameters
   frozen): an untrained critic's advantages would otherwise pull the cloned actor off its start.

Only a direct agent is cloned (a residual agent starts at its base already); the expert's env
arguments build the agent's envs (:meth:`agents.config.TrainConfig.flight_env_kwargs`), so the
expert flies the env its estimator models.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents.wrappers import base_design


@dataclass(frozen=True)
class Demonstrations:
    """What the expert's rollouts leave: raw agent observations (N, obs_dim) and the expert's
    actions in the policy's action space (N, 3)."""

    obs: np.ndarray
    actions: np.ndarray


def rollouts(venv: Any, expert: str, steps: int, learner: Any = None) -> Demonstrations:
    """``steps`` steps in every env of ``venv`` (a VecNormalize over a direct agent's training
    VecEnv, in training mode: its statistics follow the flown trajectories), labelled by
    ``expert``: flown by the expert (``learner`` None) or by ``learner``'s deterministic action
    (an SB3 model; DAgger's rounds), the expert's estimator told the v the plant got (through
    the expert's guards, which it assumes its own input passed).

    Raises:
        ValueError: ``expert`` is not a design a policy can clone (not a residual base), or its
            estimator assumes another action Box than the env's.
    """
    base = venv.venv if hasattr(venv, "venv") else venv
    io = base.io
    if io.mode != "direct":
        raise ValueError("behaviour cloning starts a direct agent (a residual agent starts at its base)")
    design = base_design(expert, io.ctrl_dt, io.vz_bandwidth)
    if design is None:
        raise ValueError("the expert is a design of baselines.CONTROLLERS, not the paper's law without its estimator")
    high = io.action_high.astype(np.float64)
    if not np.array_equal(design.input_box(), high[:3]):
        raise ValueError(f"expert {expert!r} models the action Box {tuple(design.input_box())}, the env has "
                         f"{tuple(high)}: build the envs with its env arguments")  # fmt: skip
    env_dim = int(base.venv.single_observation_space.shape[0])
    normalized = venv.reset()
    raw = venv.get_original_obs()
    design.reset()
    design.observe(raw[:, :env_dim].astype(np.float64))
    obs, actions = [], []
    for _ in range(int(steps)):
        env_obs = raw[:, :env_dim].astype(np.float64)
        label = np.clip(design.finish(design.command(env_obs), env_obs) / high, -1.0, 1.0).astype(np.float32)
        obs.append(raw.copy())
        actions.append(label)
        a = label if learner is None else learner.predict(normalized, deterministic=True)[0]
        normalized, _, dones, _ = venv.step(a)
        if learner is not None:  # the estimator follows the v the plant got, not its own
            design.finish(io.last_v.astype(np.float64), env_obs)
        raw = venv.get_original_obs()
        env_obs = raw[:, :env_dim].astype(np.float64)
        design.observe(env_obs)
        done = np.flatnonzero(dones)
        if len(done):  # the autoreset rows hold their new episodes' first observations
            design.restart(done, env_obs[done])
    return Demonstrations(np.concatenate(obs), np.concatenate(actions))


def dagger(model: Any, venv: Any, expert: str, steps: int, rounds: int, epochs: int, learning_rate: float,
           seed: int = 0) -> list[dict[str, float]]:  # fmt: skip
    """Behaviour cloning, then ``rounds`` rounds of DAgger (Ross et al. 2011): the expert flies
    ``steps`` steps per env and ``model`` is regressed onto its actions; each round ``model``
    flies ``steps`` more, the expert labels them, and ``model`` is regressed onto everything so
    far. Returns per round the env steps so far and the last epoch's mean squared error."""
    demos, out = None, []
    for r in range(int(rounds) + 1):
        new = rollouts(venv, expert, steps, None if r == 0 else model)
        demos = new if demos is None else Demonstrations(np.concatenate([demos.obs, new.obs]),
                                                         np.concatenate([demos.actions, new.actions]))  # fmt: skip
        losses = clone(model, venv, demos, epochs, learning_rate, seed=seed + r)
        out.append({"env_steps": len(demos.obs), "mse": losses[-1] if losses else float("nan")})
    return out


def mean_action(policy: Any, obs: Any) -> Any:
    """The policy's mean action (before clipping) for normalised observations (a torch tensor)."""
    return policy.get_distribution(obs).distribution.mean


def clone(model: Any, venv: Any, demos: Demonstrations, epochs: int, learning_rate: float,
          batch_size: int = 4096, seed: int = 0) -> list[float]:  # fmt: skip
    """Regress ``model``'s mean action onto the demonstrations (the observations normalised by
    ``venv``'s current statistics); returns the mean squared error of each epoch."""
    import torch

    obs = torch.as_tensor(venv.normalize_obs(demos.obs), dtype=torch.float32)
    target = torch.as_tensor(demos.actions, dtype=torch.float32)
    policy = model.policy
    optim = torch.optim.Adam(actor_parameters(policy), lr=learning_rate)
    gen = torch.Generator().manual_seed(int(seed))
    losses = []
    policy.set_training_mode(True)
    for _ in range(int(epochs)):
        total, order = 0.0, torch.randperm(len(obs), generator=gen)
        for i in range(0, len(obs), batch_size):
            idx = order[i : i + batch_size]
            loss = torch.mean((mean_action(policy, obs[idx]) - target[idx]) ** 2)
            optim.zero_grad()
            loss.backward()
            optim.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / len(obs))
    policy.set_training_mode(False)
    return losses


def actor_parameters(policy: Any) -> list[Any]:
    """The parameters that shape the actor's action distribution (everything but the critic's)."""
    return [p for name, p in policy.named_parameters() if not name.startswith(("value_net", "mlp_extractor.value"))]


class CriticWarmup(BaseCallback):
    """Freeze the actor for the first ``rollouts`` PPO updates (the critic learns the cloned
    actor's values), then release it."""

    def __init__(self, rollouts: int) -> None:
        super().__init__()
        self.rollouts, self._seen = int(rollouts), 0

    def _set(self, trainable: bool) -> None:
        for p in actor_parameters(self.model.policy):
            p.requires_grad_(trainable)

    def _on_training_start(self) -> None:
        self._set(self.rollouts == 0)

    def _on_rollout_end(self) -> None:  # before the update of this rollout
        self._seen += 1
        if self._seen > self.rollouts:
            self._set(True)

    def _on_training_end(self) -> None:
        self._set(True)

    def _on_step(self) -> bool:
        return True
