"""The agent registry: every actor architecture and every default agent kind is one object here.

Two tables, looked up by name by :mod:`agents.config` (validation, defaults), :mod:`agents.train`
(the policy and its normalisation) and :mod:`agents.policy` (loading a saved run):

* :data:`ACTORS` -- what the policy's mean action is a function of, and how those columns are
  normalised. An :class:`Actor` names its SB3 policy class, the columns it reads, the scale of
  those columns and the keyword arguments its policy class needs. Nothing outside this module
  branches on an actor's name.
* :data:`AGENTS` -- the default agents the benchmark trains, each an :class:`AgentKind`: its mode,
  every :class:`~agents.config.TrainConfig` setting that is not a run's own, written out, and its
  default training budget; ``train --kind NAME`` trains one. Any other configuration is a config
  file (the recorded ones: ``experiments/agents/*.yaml`` in the repository) that ``train --config
  FILE`` runs.

Observation layout the column rules refer to (:class:`agents.wrappers.AgentIO`): the env
observation, the position-error integral (3, if on), the observer's estimates (3 per time
constant, 3 fewer as differences), the history (3 h raw measurements, 3 h applied inputs), the
privileged block (critic only).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: Fixed scale of the disturbance-estimate columns in the normalised observation [m/s^2].
ESTIMATE_SCALE = 2.0
#: The env observation's (x, y, z) blocks, in :data:`quad_env.tasks.OBS` names.
XYZ_BLOCKS = ("e_p", "e_v", "e_a", "e_j", "ref_acc", "ref_jerk", "ref_snap", "ref_vel")
#: What an actor's columns can be (see :class:`Actor`).
READS = ("estimates", "observation", "everything")


@dataclass(frozen=True)
class Actor:
    """A policy architecture.

    Attributes:
        name: Registry key; saved runs name it in ``agent.yaml``.
        policy: ``"module:Class"`` of the SB3 policy, or ``"MlpPolicy"`` (SB3's own).
        reads: Which columns reach the actor, and how they are normalised:
            ``"estimates"`` -- the observer's estimates and raw-measurement history (zero on the
            nominal model), divided by :data:`ESTIMATE_SCALE` (never centred, so a zero
            estimate stays zero); ``"observation"`` -- every column but the privileged block,
            divided by its running RMS without centering (zero error and zero reference give
            zero action); ``"everything"`` -- SB3's ``VecNormalize`` on the whole observation
            (SB3's ``MlpPolicy`` reads it all, the critic's privileged block included, so it
            cannot be combined with ``privileged_critic``).
        isotropic_blocks: The actor has one x/y gain and one z gain per (x, y, z) block of the
            observation (:class:`agents.residual_policy.BlockIsotropicHead`); the x and y
            columns of a block share one RMS, so the shared gain is shared in physical units too.
        modes: The agent modes it can serve ("residual", "direct").
        schedules: The policy takes ``gain_columns`` (the estimate columns its scheduled gains
            multiply; the history after them reaches it only through its MLP).
        hand_start: A linear map on the estimates reaches the output layer unchanged, so the
            residual can start at a hand design (``TrainConfig.actor_init``).
        needs_observer: The actor is useless without the observer's estimates.
    """

    name: str
    policy: str
    reads: str
    isotropic_blocks: bool = False
    modes: tuple[str, ...] = ("residual", "direct")
    schedules: bool = False
    hand_start: bool = False
    needs_observer: bool = False

    def __post_init__(self) -> None:
        if self.reads not in READS:
            raise ValueError(f"reads must be one of {READS}, got {self.reads!r}")

    def policy_class(self) -> Any:
        """The SB3 policy (a class, or the string ``"MlpPolicy"``)."""
        if ":" not in self.policy:
            return self.policy
        module, _, name = self.policy.partition(":")
        return getattr(importlib.import_module(module), name)

    def raw_columns(self, meta: Mapping[str, Any]) -> tuple[int, int] | None:
        """Columns ``[start, stop)`` of the agent observation the normalisation only scales, or
        None (``"everything"``: SB3's normalisation of every column)."""
        if self.reads == "estimates":
            return tuple(meta["estimate_columns"])
        if self.reads == "observation":
            return (0, int(meta["obs_dim"]) - n_privileged(meta))
        return None

    def raw_scale(self) -> float:
        """Fixed scale of the raw columns, or 0: their running RMS."""
        return ESTIMATE_SCALE if self.reads == "estimates" else 0.0

    def raw_pool(self, meta: Mapping[str, Any]) -> tuple[tuple[int, int], ...]:
        """Column pairs (x, y) that share one RMS in the normalisation."""
        return tuple((s, s + 1) for s in xyz_blocks(meta)) if self.isotropic_blocks else ()

    def policy_kwargs(self, meta: Mapping[str, Any], n_estimates: int) -> dict[str, Any]:
        """The keyword arguments this actor's policy class takes beyond SB3's."""
        if self.reads == "everything":
            return {}
        out: dict[str, Any] = {"actor_columns": self.raw_columns(meta), "critic_only": n_privileged(meta)}
        if self.isotropic_blocks:
            out["blocks"] = xyz_blocks(meta)
        if self.schedules:
            out["gain_columns"] = n_estimates
        return out


@dataclass(frozen=True)
class AgentKind:
    """A default agent: its mode, every setting of :class:`~agents.config.TrainConfig` that is not a
    run's own (seed, budget, logging), and its training budget.

    Attributes:
        name: Registry key; ``train --kind NAME``, the benchmark's label ``ppo_<name>``, the run
            folder's ``{env}__{kind}__{seed}__{time}``, the ``kind`` column of ``training.csv``.
        mode: "residual" (v = v_base + scale a) or "direct" (v = v_max a).
        summary: One line for tables and ``--help``.
        settings: The kind's value of every field in :data:`KIND_FIELDS` (``ppo``: PPO arguments
            over the mode's YAML in ``agents/hyperparams``, the one home of PPO's defaults).
        timesteps: Default PPO timesteps (what ``train`` and the full benchmark run).
    """

    name: str
    mode: str
    summary: str
    settings: Mapping[str, Any]
    timesteps: int

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if set(self.settings) != set(KIND_FIELDS):
            raise ValueError(f"kind {self.name!r} must set exactly {sorted(KIND_FIELDS)}; "
                             f"missing {sorted(set(KIND_FIELDS) - set(self.settings))}, "
                             f"unknown {sorted(set(self.settings) - set(KIND_FIELDS))}")  # fmt: skip


def _actors(*actors: Actor) -> dict[str, Actor]:
    return {a.name: a for a in actors}


#: Actor architectures by name (see :class:`Actor`).
ACTORS: dict[str, Actor] = _actors(
    # the default residual actor: one x/y gain and one z gain per estimate, no cross-axis terms
    Actor("isotropic", "agents.residual_policy:IsotropicResidualPolicy", "estimates", modes=("residual",),
          hand_start=True, needs_observer=True),
    # a linear map on the estimates (and history), any gain matrix
    Actor("disturbance", "agents.residual_policy:DisturbanceResidualPolicy", "estimates", modes=("residual",),
          hand_start=True, needs_observer=True),
    # gains on the estimates scheduled by a tanh MLP of the whole observation and a 4-step history
    Actor("scheduled", "agents.residual_policy:ScheduledResidualPolicy", "estimates", modes=("residual",),
          schedules=True, hand_start=True, needs_observer=True),
    # the default direct actor: bias-free, one x/y gain and one z gain per observation block
    Actor("odd_isotropic", "agents.residual_policy:IsotropicDirectPolicy", "observation", isotropic_blocks=True),
    # bias-free linear map of the RMS-scaled observation
    Actor("odd", "agents.residual_policy:DisturbanceResidualPolicy", "observation"),
    # SB3's MlpPolicy on the whole normalised observation
    Actor("all", "MlpPolicy", "everything"),
)  # fmt: skip

#: Agent modes: a residual on a base design, or the whole command.
MODES = ("residual", "direct")
#: The TrainConfig fields a kind sets (all of them; the rest say how one run is made).
KIND_FIELDS = ("scenario", "reference", "n_envs", "vec_env", "env_threads", "actor", "actor_net", "history",
               "observer_taus", "estimate_differences", "integral", "residual_scale", "residual_penalty", "actor_init",
               "base", "guard", "privileged_critic", "log_std_init", "ppo")  # fmt: skip

#: The residual kinds' base: the best tuned design (the adaptive Kalman bank, baselines/tuned/).
RESIDUAL_BASE = "kalman_adaptive"
#: The residual kinds' estimate time constants [s]: they read the two faster estimates minus the
#: slowest (``estimate_differences``), which settles within the 3 s warm-up (a 1.5 s estimate
#: does not: its lag makes a steady wind look like a changing one for seconds).
RESIDUAL_TAUS = (0.04, 0.12, 0.4)


#: The default agents (the benchmark's kinds), each setting written out. ``docs/agents.md`` says
#: why each won.
AGENTS: dict[str, AgentKind] = {
    k.name: k
    for k in (
        AgentKind("residual", "residual",
                  "residual PPO on the adaptive Kalman bank: isotropic linear actor on the differences of "
                  "three estimates, gSDE",
                  {"scenario": "randomized_sparse", "reference": "figure8", "n_envs": 256, "vec_env": "quad",
                   "env_threads": 2, "actor": "isotropic", "actor_net": (), "history": 0,
                   "observer_taus": RESIDUAL_TAUS, "estimate_differences": True, "integral": True,
                   "residual_scale": (100.0, 100.0, 8.0), "residual_penalty": 1.0, "actor_init": "zero",
                   "base": RESIDUAL_BASE, "guard": True, "privileged_critic": False, "log_std_init": -2.0,
                   "ppo": {}},
                  2_000_000),
        AgentKind("residual_general", "residual",
                  "residual PPO on the adaptive Kalman bank: a bias-free tanh MLP (64 x 64) of its estimate "
                  "differences and a 4-step measurement history, trained on the figure-8 at 0.6-1.2 rad/s and "
                  "random references",
                  {"scenario": "randomized_sparse", "reference": "training", "n_envs": 256, "vec_env": "quad",
                   "env_threads": 2, "actor": "disturbance", "actor_net": (64, 64), "history": 4,
                   "observer_taus": RESIDUAL_TAUS, "estimate_differences": True, "integral": True,
                   "residual_scale": (100.0, 100.0, 8.0), "residual_penalty": 1.0, "actor_init": "zero",
                   "base": RESIDUAL_BASE, "guard": True, "privileged_critic": False, "log_std_init": -2.0,
                   "ppo": {}},
                  2_000_000),
        AgentKind("direct", "direct", "direct PPO: isotropic linear actor, trained on the nominal model",
                  {"scenario": "nominal", "reference": "figure8", "n_envs": 512, "vec_env": "quad", "env_threads": 2,
                   "actor": "odd_isotropic", "actor_net": (), "history": 0, "observer_taus": (),
                   "estimate_differences": False, "integral": False, "residual_scale": (576.0, 576.0, 8.0),
                   "residual_penalty": 0.1,
                   "actor_init": "zero", "base": "linear_error", "guard": False, "privileged_critic": False,
                   "log_std_init": -1.5, "ppo": {}},
                  3_000_000),
        AgentKind("direct_randomized", "direct",
                  "direct PPO: isotropic linear actor with the 1.5 s estimate and a 4-step history, trained on "
                  "domain randomisation",
                  {"scenario": "randomized", "reference": "figure8", "n_envs": 512, "vec_env": "quad", "env_threads": 2,
                   "actor": "odd_isotropic", "actor_net": (), "history": 4, "observer_taus": (1.5,),
                   "estimate_differences": False, "integral": False, "residual_scale": (576.0, 576.0, 8.0),
                   "residual_penalty": 0.1,
                   "actor_init": "zero", "base": "linear_error", "guard": False, "privileged_critic": False,
                   "log_std_init": -1.5, "ppo": {}},
                  3_000_000),
    )
}  # fmt: skip


def actor(name: str) -> Actor:
    """The actor ``name`` (a clear error for a name not, or no longer, in the registry)."""
    if name not in ACTORS:
        raise ValueError(f"unknown actor {name!r}; the registry has {tuple(ACTORS)}")
    return ACTORS[name]


def agent_kind(name: str) -> AgentKind:
    """The default agent ``name``."""
    if name not in AGENTS:
        raise ValueError(f"unknown agent kind {name!r}; the registry has {tuple(AGENTS)}")
    return AGENTS[name]


def actor_of(meta: Mapping[str, Any]) -> Actor:
    """The actor of a saved run's ``agent.yaml`` (older runs call the key ``actor_inputs``)."""
    return actor(meta.get("actor", meta.get("actor_inputs")))


def n_privileged(meta: Mapping[str, Any]) -> int:
    """Trailing observation columns only the critic reads (the privileged block, if any)."""
    from quad_env.plant import PRIVILEGED

    return len(PRIVILEGED) if meta.get("privileged") else 0


def xyz_blocks(meta: Mapping[str, Any]) -> tuple[int, ...]:
    """First columns of the agent observation's (x, y, z) blocks: the env's (:data:`XYZ_BLOCKS`
    present in its layout) and every block the agent I/O appends (integral, estimates, history)."""
    from quad_env.tasks import OBS

    env_dim = int(meta["env_dim"])
    starts = [getattr(OBS, name).start for name in XYZ_BLOCKS if getattr(OBS, name).stop <= env_dim]
    return (*sorted(starts), *range(env_dim, int(meta["obs_dim"]) - n_privileged(meta), 3))
