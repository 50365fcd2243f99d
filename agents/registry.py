"""The agent registry: every actor architecture is one object here, every agent kind one YAML file.

Two tables, looked up by name by :mod:`agents.config` (validation, defaults), :mod:`agents.train`
(the policy and its normalisation) and :mod:`agents.policy` (loading a saved run):

* :data:`ACTORS` -- what the policy's mean action is a function of, and how those columns are
  normalised. An :class:`Actor` names its SB3 policy class, the columns it reads, the scale of
  those columns and the keyword arguments its policy class needs. Nothing outside this module
  branches on an actor's name.
* :data:`AGENTS` -- the agent kinds the benchmark trains, one file each in ``agents/kinds/``
  (:class:`AgentKind`): every key of the configuration's env, actor and residual sections and
  the PPO part, its training budget included; ``train --kind NAME`` trains one, and a new file
  there is a new kind (``train --kind path/to/file.yml`` trains a kind file kept elsewhere). Any
  other configuration is a config file over a kind (the recorded ones:
  ``experiments/agents/*.yaml`` in the repository) that ``train --config FILE`` runs.

Observation layout the column rules refer to (:class:`agents.wrappers.AgentIO`): the env
observation, the position-error integral (3, if on), the observer's estimates (3 per time
constant, 3 fewer as differences), the history (3 h raw measurements, 3 h applied inputs), the
privileged block (the critic's, or a privileged actor's).
"""

from __future__ import annotations

import copy
import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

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
            residual can start at a hand design (``residual.init``).
        needs_observer: The actor is useless without the observer's estimates.
        recurrent: The policy carries an LSTM state (sb3-contrib's ``RecurrentPPO`` trains it).
        reads_privileged: The actor can read a privileged block after its estimates (any gain
            matrix on the columns: ``actor.privileged_actor``).
    """

    name: str
    policy: str
    reads: str
    isotropic_blocks: bool = False
    modes: tuple[str, ...] = ("residual", "direct")
    schedules: bool = False
    hand_start: bool = False
    needs_observer: bool = False
    recurrent: bool = False
    reads_privileged: bool = False

    def __post_init__(self) -> None:
        if self.reads not in READS:
            raise ValueError(f"reads must be one of {READS}, got {self.reads!r}")

    def algorithm(self) -> Any:
        """The SB3 algorithm class that trains and loads this actor's policy."""
        if self.recurrent:
            from sb3_contrib import RecurrentPPO

            return RecurrentPPO
        from stable_baselines3 import PPO

        return PPO

    def policy_class(self) -> Any:
        """The SB3 policy (a class, or the string ``"MlpPolicy"``)."""
        if ":" not in self.policy:
            return self.policy
        module, _, name = self.policy.partition(":")
        return getattr(importlib.import_module(module), name)

    def raw_columns(self, meta: Mapping[str, Any]) -> tuple[int, int] | None:
        """Columns ``[start, stop)`` of the agent observation the normalisation only scales, or
        None (``"everything"``: SB3's normalisation of every column)."""
        if self.reads == "estimates":  # a privileged actor's block follows its estimates
            start, stop = meta["estimate_columns"]
            return (start, int(meta["obs_dim"])) if meta.get("privileged_actor") else (start, stop)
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


def _actors(*actors: Actor) -> dict[str, Actor]:
    return {a.name: a for a in actors}


#: Actor architectures by name (see :class:`Actor`).
ACTORS: dict[str, Actor] = _actors(
    # the default residual actor: one x/y gain and one z gain per estimate, no cross-axis terms
    Actor("isotropic", "agents.residual_policy:IsotropicResidualPolicy", "estimates", modes=("residual",),
          hand_start=True, needs_observer=True),
    # a linear map on the estimates (and history), any gain matrix
    Actor("disturbance", "agents.residual_policy:DisturbanceResidualPolicy", "estimates", modes=("residual",),
          hand_start=True, needs_observer=True, reads_privileged=True),
    # gains on the estimates scheduled by a tanh MLP of the whole observation and a 4-step history
    Actor("scheduled", "agents.residual_policy:ScheduledResidualPolicy", "estimates", modes=("residual",),
          schedules=True, hand_start=True, needs_observer=True),
    # a bias-free LSTM on the estimates (RecurrentPPO): memory, still zero on the nominal model
    Actor("recurrent", "agents.recurrent_policy:RecurrentResidualPolicy", "estimates", modes=("residual",),
          needs_observer=True, recurrent=True),
    # the default direct actor: bias-free, one x/y gain and one z gain per observation block
    Actor("odd_isotropic", "agents.residual_policy:IsotropicDirectPolicy", "observation", isotropic_blocks=True),
    # bias-free linear map of the RMS-scaled observation
    Actor("odd", "agents.residual_policy:DisturbanceResidualPolicy", "observation"),
    # SB3's MlpPolicy on the whole normalised observation
    Actor("all", "MlpPolicy", "everything"),
)  # fmt: skip

#: Agent modes: a residual on a base design, or the whole command.
MODES = ("residual", "direct")
#: The folder of the kind files: each ``<name>.yml`` there is a kind of the registry.
KINDS_DIR = Path(__file__).with_name("kinds")
#: The sections a kind file sets in full (``residual``: residual kinds only).
KIND_SECTIONS = ("env", "actor", "residual", "imitation")


@dataclass(frozen=True)
class AgentKind:
    """An agent kind: one YAML file (``agents/kinds/<name>.yml``) setting every key of the
    configuration's ``env``, ``actor`` and, for a residual kind, ``residual`` sections, and its PPO
    part as rl-baselines3-zoo entries keyed by env id (what ``rl_zoo3.train --conf-file`` reads).

    Attributes:
        name: Registry key; ``train --kind NAME``, the benchmark's label ``ppo_<name>``, the run
            folder's ``{env}__{kind}__{seed}__{time}``.
        summary: One line for tables and ``--help``.
        settings: The sections (``env``, ``actor``, ``residual`` if residual).
        ppo: The PPO part by env id (``n_timesteps`` is the kind's training budget).
        path: The file of a kind given by path (None: a kind of the registry, named by ``name``).
    """

    name: str
    summary: str
    settings: Mapping[str, Any]
    ppo: Mapping[str, Mapping[str, Any]]
    path: Path | None = None

    @property
    def mode(self) -> str:
        """ "residual" if the kind has a residual section, else "direct"."""
        return "residual" if "residual" in self.settings else "direct"

    @property
    def timesteps(self) -> int:
        """The training budget on the kind's own env id."""
        return int(self.ppo_for(self.settings["env"]["id"])["n_timesteps"])

    def ppo_for(self, env_id: str) -> Mapping[str, Any]:
        """The PPO part for ``env_id`` (a clear error for an id the kind has none for)."""
        if env_id not in self.ppo:
            raise ValueError(f"kind {self.name!r} has no PPO settings for {env_id!r}; it has {sorted(self.ppo)}")
        return self.ppo[env_id]

    def mapping(self, env_id: str | None = None) -> dict[str, Any]:
        """The kind as a configuration mapping (its sections and the PPO part for ``env_id``)."""
        env_id = env_id or self.settings["env"]["id"]
        return copy.deepcopy({**self.settings, "ppo": dict(self.ppo_for(env_id))})


class _UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a mapping that names a key twice (which YAML keeps the last of)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        keys = [self.construct_object(k, deep=deep) for k, _ in node.value]
        twice = sorted({str(k) for k in keys if keys.count(k) > 1})
        if twice:
            raise yaml.constructor.ConstructorError(None, None, f"the key {twice[0]!r} is given twice", node.start_mark)
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: str | Path) -> Any:
    """A YAML file's content; a syntax error or a key given twice is a ValueError naming the file."""
    try:
        return yaml.load(Path(path).read_text(), Loader=_UniqueKeyLoader)
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(e).split())})") from None


def load_kind(path: str | Path, registered: bool = False) -> AgentKind:
    """The kind in a YAML file; top-level keys are ``summary``, the sections and env ids (a clear
    error for any other, or a section missing)."""
    path = Path(path).resolve()
    data = read_yaml(path) or {}
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: a kind file is a mapping (summary, env, actor, residual, PPO per env id)")
    ppo = {k: v for k, v in data.items() if "/" in str(k)}
    rest = {k: v for k, v in data.items() if "/" not in str(k)}
    unknown = sorted(set(rest) - {"summary", *KIND_SECTIONS})
    if unknown:
        hint = " (this looks like a configuration file: give it to --config)" if "kind" in rest else ""
        raise ValueError(f"{path}: unknown keys {unknown}; a kind has summary, {list(KIND_SECTIONS)} and its PPO "
                         f"part keyed by env id{hint}")  # fmt: skip
    missing = sorted({"summary", "env", "actor"} - set(rest))
    if missing or not ppo:
        raise ValueError(f"{path}: a kind needs summary, env, actor and PPO settings per env id; missing "
                         f"{missing or ['an env id']}")  # fmt: skip
    settings = {k: v for k, v in rest.items() if k != "summary"}
    return AgentKind(path.stem, str(rest["summary"]), settings, ppo, None if registered else path)


#: The registry's kinds, one per file of :data:`KINDS_DIR` (``docs/agents.md`` says why each won).
AGENTS: dict[str, AgentKind] = {p.stem: load_kind(p, registered=True) for p in sorted(KINDS_DIR.glob("*.yml"))}


def actor(name: str) -> Actor:
    """The actor ``name`` (a clear error for a name not, or no longer, in the registry)."""
    if name not in ACTORS:
        raise ValueError(f"unknown actor {name!r}; the registry has {tuple(ACTORS)}")
    return ACTORS[name]


def agent_kind(name: str) -> AgentKind:
    """The kind ``name`` of the registry, or the kind file at ``name`` (a path ending .yml/.yaml)."""
    if name.endswith((".yml", ".yaml")):
        if not Path(name).is_file():
            raise ValueError(f"no kind file {name}")
        return load_kind(name)
    if name not in AGENTS:
        raise ValueError(f"unknown agent kind {name!r}; the registry has {tuple(AGENTS)}")
    return AGENTS[name]


def actor_of(meta: Mapping[str, Any]) -> Actor:
    """The actor of a saved run's ``agent.yaml`` (older runs call the key ``actor_inputs``)."""
    return actor(meta.get("actor", meta.get("actor_inputs")))


def n_privileged(meta: Mapping[str, Any]) -> int:
    """Trailing observation columns only the critic reads (the privileged block, if any; none for a
    privileged actor, which reads its block)."""
    from quad_env.plant import PRIVILEGED

    return len(PRIVILEGED) if meta.get("privileged") and not meta.get("privileged_actor") else 0


def xyz_blocks(meta: Mapping[str, Any]) -> tuple[int, ...]:
    """First columns of the agent observation's (x, y, z) blocks: the env's (:data:`XYZ_BLOCKS`
    present in its layout) and every block the agent I/O appends (integral, estimates, history)."""
    from quad_env.tasks import OBS

    env_dim = int(meta["env_dim"])
    starts = [getattr(OBS, name).start for name in XYZ_BLOCKS if getattr(OBS, name).stop <= env_dim]
    return (*sorted(starts), *range(env_dim, int(meta["obs_dim"]) - n_privileged(meta), 3))
