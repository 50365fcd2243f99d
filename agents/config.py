"""Training configuration as data: a nested dataclass over an agent kind's YAML file.

A configuration has five sections, each a dataclass whose fields are the truth of the run (no field
that does nothing, unknown keys raise):

* ``env`` (:class:`EnvConfig`): the training envs -- id, scenario, reference, extra env arguments,
  the guards, the training-only tilt term, how they are stepped;
* ``actor`` (:class:`ActorConfig`): what the policy reads -- the actor architecture, the observer's
  estimates, the integral, the history, the critic's privileged block;
* ``residual`` (:class:`ResidualConfig`): the base design and the residual's range, penalty and
  start; absent (None) for a direct agent, whose mode that absence is;
* ``ppo``: PPO's part, one entry of rl-baselines3-zoo's format (``n_timesteps``, ``n_envs`` and
  the arguments of ``stable_baselines3.PPO``, ``policy_kwargs`` with the actor's widths
  ``net_arch.pi``, the critic's ``net_arch.vf`` and ``log_std_init``), so ``rl_zoo3.train
  --conf-file agents/kinds/<kind>.yml`` reads the same values (the zoo builds its ``MlpPolicy``
  stand-in for the actor: it cannot build this package's actors or agent I/O, and is given
  ``policy`` and ``normalize`` on its command line);
* ``run`` (:class:`RunConfig`): one run's own settings -- seed, evaluation, checkpoints, folder.

A kind (:mod:`agents.registry`, one YAML file each) sets every key of env, actor, residual and ppo;
a configuration file (a run's ``config.yaml``, a recorded experiment under ``experiments/agents/``)
is ``kind:`` and the keys it changes, merged over the kind's. No ``eval`` anywhere.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from agents.registry import actor, agent_kind

#: Output-layer starts of the residual actors and the estimates (time constants [s]) each needs:
#: zero (the base bit for bit), "hand" (:class:`baselines.LinearErrorObserver`), "hand_split"
#: (:class:`baselines.SplitObserver`: fast x/y, slow z).
ACTOR_INITS: dict[str, tuple[float, ...]] = {"zero": (), "hand": (1.5,), "hand_split": (0.5, 1.5)}
VEC_ENVS = ("dummy", "subproc", "quad")
#: The ppo section's keys besides PPO's own arguments (rl-zoo3's, which quad-env reads too).
ZOO_KEYS = ("n_timesteps", "n_envs")
#: rl-zoo3 keys a kind may not hold: quad-env builds the actor (``actor.name``) and its
#: normalisation itself, so these would be values one side ignores.
ZOO_ONLY = ("policy", "normalize", "env_wrapper", "vec_env_wrapper", "frame_stack", "callback", "env_kwargs",
            "monitor_kwargs")  # fmt: skip
#: PPO arguments ``quad-env train`` sets itself (never in ``ppo``).
PPO_OWN = ("_init_setup_model", "seed", "device", "tensorboard_log", "verbose", "policy", "env")


@dataclass(frozen=True)
class Tilt:
    """The training-only tilt-margin term -penalty max(0, tilt - margin)^2 (tilt in rad; the env
    terminates at 1.22): a gradient toward the crash of a start transient."""

    penalty: float
    margin: float


@dataclass(frozen=True)
class EnvConfig:
    """The training envs.

    Attributes:
        id: Registered env id.
        scenario: Training scenario (:mod:`quad_env.scenarios`).
        reference: "figure8" (the env's own: Track's figure-8; Hover's set point) or "training"
            (per episode the figure-8 at a drawn speed or a random smooth one; the lemniscate and
            the circle held out). Evaluations choose their own reference.
        kwargs: Extra ``gym.make`` arguments, flown wherever the agent is evaluated.
        guard: The guards of :mod:`baselines.guard` on the agent's final v (and the setpoint limits
            of a residual's analytic controller), in training and evaluation; a residual on a design
            needs them (the design's own guards are part of it).
        tilt: The training-only tilt term (None: off).
        vec_env: "dummy" (one process), "subproc" (one process per env) or "quad" (the batched
            QuadVectorEnv in this process); ``quad-env bench-speed --ppo`` measures them.
        threads: Threads stepping the batched env (``vec_env="quad"``).
    """

    id: str
    scenario: str
    reference: str
    kwargs: Mapping[str, Any]
    guard: bool
    tilt: Tilt | None
    vec_env: str
    threads: int


@dataclass(frozen=True)
class ActorConfig:
    """What the policy reads.

    Attributes:
        name: The actor architecture (:data:`agents.registry.ACTORS`).
        observer_taus: Time constants [s] of the disturbance-observer estimates appended to the
            observation (empty: none); see :mod:`baselines.observer`.
        estimate_differences: The estimates enter as differences from the slowest one (zero in any
            steady state, so a residual on a base that cancels a steady disturbance itself cannot
            bias it there); the history's measurements then enter minus the slowest estimate too.
        integral: Append the position-error integral.
        history: Steps of raw measurements and applied inputs appended.
        privileged_critic: Append the episode's plant parameters (:data:`quad_env.plant.PRIVILEGED`)
            for the critic only (an asymmetric actor-critic); no actor reads them.
    """

    name: str
    observer_taus: tuple[float, ...]
    estimate_differences: bool
    integral: bool
    history: int
    privileged_critic: bool


@dataclass(frozen=True)
class ResidualConfig:
    """A residual agent: v = v_base + scale a.

    Attributes:
        base: The design it rides on: "linear_error" (the paper's law) or a
            :class:`baselines.base.ResidualBase` design of :data:`baselines.CONTROLLERS`, whose env
            arguments its envs are built with.
        scale: Half-range (v_x, v_y, v_z) [m/s^4, m/s^4, m/s^2]. To cancel a disturbance
            acceleration d on the paper's law the residual must supply -b_2 d in snap (b_2 = 96
            1/s^2): 576 = 96 x 6 m/s^2; on a design that cancels d itself it is a correction.
        penalty: Weight w of the training reward term -w ||a||^2.
        init: The output layer's start (:data:`ACTOR_INITS`): "zero" (the base bit for bit),
            "hand" or "hand_split" (a hand observer on the paper's law).
    """

    base: str
    scale: tuple[float, float, float]
    penalty: float
    init: str


@dataclass(frozen=True)
class RunConfig:
    """One run's own settings (no kind sets them).

    Attributes:
        seed: Training seed (< quad_env.bench.evaluation.EVAL_SEED_BASE, disjoint from evaluation).
        eval_freq: Timesteps between periodic evaluations (0: none).
        eval_episodes: Evaluation seeds per scenario at each evaluation.
        eval_scenarios: Scenarios (or suites) of the periodic evaluation.
        checkpoint_freq: Timesteps between checkpoints (0: none).
        runs_dir: Parent of the run directories.
        progress_bar: Print a progress line every 10 s.
    """

    seed: int = 0
    eval_freq: int = 50_000
    eval_episodes: int = 3
    eval_scenarios: tuple[str, ...] = ("nominal", "hard")
    checkpoint_freq: int = 100_000
    runs_dir: str = "runs"
    progress_bar: bool = True


#: Each section's class and the type of each of its keys (what a file's value is checked against).
_TYPES: dict[type, dict[str, Any]] = {
    Tilt: {"penalty": float, "margin": float},
    EnvConfig: {"id": str, "scenario": str, "reference": str, "kwargs": dict, "guard": bool, "tilt": Tilt,
                "vec_env": str, "threads": int},
    ActorConfig: {"name": str, "observer_taus": (float,), "estimate_differences": bool, "integral": bool,
                  "history": int, "privileged_critic": bool},
    ResidualConfig: {"base": str, "scale": (float,), "penalty": float, "init": str},
    RunConfig: {"seed": int, "eval_freq": int, "eval_episodes": int, "eval_scenarios": (str,),
                "checkpoint_freq": int, "runs_dir": str, "progress_bar": bool},
}  # fmt: skip
#: The sections of a configuration mapping, in file order.
SECTIONS = ("env", "actor", "residual", "ppo", "run")


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run needs; saved as ``config.yaml`` (:meth:`to_dict`) in its run folder.

    Build one with :meth:`of` (a kind and ``section.key`` overrides) or :meth:`from_dict` (a nested
    mapping over the kind's); both check every value. ``ppo["n_timesteps"]`` is rounded up to whole
    rollouts (``n_steps`` x ``n_envs``), the number PPO trains.
    """

    kind: str
    env: EnvConfig
    actor: ActorConfig
    residual: ResidualConfig | None
    ppo: Mapping[str, Any]
    run: RunConfig = field(default_factory=RunConfig)

    def __post_init__(self) -> None:
        _validate(self)
        rollout = int(self.ppo["n_steps"]) * self.n_envs
        object.__setattr__(
            self, "ppo", {**self.ppo, "n_timesteps": rollout * math.ceil(self.total_timesteps / rollout)}
        )

    @property
    def mode(self) -> str:
        """ "residual" (v = v_base + scale a) or "direct" (v = v_max a): whether it has a residual."""
        return "direct" if self.residual is None else "residual"

    @property
    def total_timesteps(self) -> int:
        """PPO timesteps of the run (``ppo.n_timesteps``)."""
        return int(self.ppo["n_timesteps"])

    @property
    def n_envs(self) -> int:
        """Envs per rollout (``ppo.n_envs``)."""
        return int(self.ppo["n_envs"])

    @property
    def base(self) -> str:
        """The design under the agent: the residual's base, the paper's law for a direct agent (the
        law it flies through; it adds nothing to v)."""
        return "linear_error" if self.residual is None else self.residual.base

    def ppo_arguments(self) -> dict[str, Any]:
        """``stable_baselines3.PPO``'s keyword arguments of the ppo section (the zoo's own keys out)."""
        return {k: copy.deepcopy(v) for k, v in self.ppo.items() if k not in ZOO_KEYS}

    def flight_env_kwargs(self) -> dict[str, Any]:
        """The env arguments the agent flies with wherever it is evaluated (its ``agent.yaml``): the
        base design's, then ``env.kwargs``. The training reference is not one of them."""
        from agents.wrappers import base_env_kwargs

        return {**base_env_kwargs(self.base), **self.env.kwargs}

    def all_env_kwargs(self) -> dict[str, Any]:
        """The ``gym.make`` arguments of the training envs: :meth:`flight_env_kwargs` and the
        training reference (where it is not the env's default figure-8)."""
        reference = {} if self.env.reference == "figure8" else {"reference": self.env.reference}
        return {**self.flight_env_kwargs(), **reference}

    def to_dict(self) -> dict[str, Any]:
        """The nested mapping in plain YAML types (tuples as lists; ``residual`` left out for a
        direct agent)."""
        out: dict[str, Any] = {"kind": self.kind}
        for name in SECTIONS:
            value = getattr(self, name)
            if value is not None:
                out[name] = _plain(dataclasses.asdict(value) if dataclasses.is_dataclass(value) else value)
        return out

    @classmethod
    def from_dict(cls, fields: Mapping[str, Any]) -> TrainConfig:
        """A config from a nested mapping (a ``config.yaml``, an experiment file) merged over its
        kind's (``kind`` absent: "residual"). Unknown keys raise, naming the section."""
        unknown = set(fields) - {"kind", *SECTIONS}
        if unknown:
            raise TypeError(f"unknown configuration keys {sorted(unknown)}; a configuration has kind and "
                            f"the sections {list(SECTIONS)}")  # fmt: skip
        kind = agent_kind(str(fields.get("kind", "residual")))
        env_id = (fields.get("env") or {}).get("id", kind.settings["env"]["id"])
        merged = _merge(kind.mapping(env_id), {k: v for k, v in fields.items() if k != "kind"})
        if kind.mode == "direct" and merged.get("residual") is not None:
            raise ValueError(f"kind {kind.name!r} is a direct agent: it has no residual section")
        sections = {name: _section(cls_, merged.get(name) or {}, name)
                    for name, cls_ in (("env", EnvConfig), ("actor", ActorConfig), ("run", RunConfig))}  # fmt: skip
        residual = None if kind.mode == "direct" else _section(ResidualConfig, merged["residual"], "residual")
        return cls(kind=kind.name if kind.path is None else str(kind.path), residual=residual,
                   ppo=_ppo(merged["ppo"]), **sections)  # fmt: skip

    @classmethod
    def of(cls, kind: str = "residual", sets: Mapping[str, Any] | None = None) -> TrainConfig:
        """The kind's config with ``sets`` applied: ``{"ppo.n_envs": 4, "env.scenario": "hard"}``
        (each key a dotted path into the sections, as ``--set`` takes them)."""
        fields: dict[str, Any] = {"kind": kind}
        for key, value in (sets or {}).items():
            _assign(fields, key, value)
        return cls.from_dict(fields)

    @classmethod
    def from_file(cls, path: str | Path) -> TrainConfig:
        """The config in a YAML file; a recorded experiment's ``result`` row (what it measured:
        :mod:`agents.records`) is not a setting and is left out."""
        return cls.from_dict(file_fields(path))


def file_fields(path: str | Path) -> dict[str, Any]:
    """A configuration file's mapping, without its ``result`` row (an old flat file upgraded)."""
    fields = yaml.safe_load(Path(path).read_text()) or {}
    fields.pop("result", None)
    return upgrade(fields)


def apply_override(fields: dict[str, Any], assignment: str) -> None:
    """Apply ``section.key=value`` (a YAML value) to a configuration mapping, e.g.
    ``ppo.gamma=0.995``, ``env.scenario=hard``, ``ppo.policy_kwargs.net_arch.pi=[64,64]``."""
    key, sep, value = assignment.partition("=")
    if not sep or not key:
        raise ValueError(f"an override is section.key=value, got {assignment!r}")
    parsed = yaml.safe_load(value)
    if isinstance(parsed, str):  # YAML 1.1 reads 1e-3 as a string
        with contextlib.suppress(ValueError):
            parsed = float(parsed)
    _assign(fields, key, parsed)


def _assign(fields: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    if parts[0] != "kind" and (parts[0] not in SECTIONS or len(parts) < 2):
        raise ValueError(f"{key!r} is not section.key (sections: {list(SECTIONS)}), e.g. env.scenario")
    target = fields
    for p in parts[:-1]:
        target = target.setdefault(p, {})
        if not isinstance(target, dict):
            raise ValueError(f"{key!r}: {p} is not a mapping")
    target[parts[-1]] = value


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` deep-merged into a copy of ``base`` (mappings merge key by key; other values replace)."""
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else copy.deepcopy(v)
    return out


def _section(cls: type, given: Mapping[str, Any], path: str) -> Any:
    """The section dataclass ``cls`` from ``given``, every value checked against its type."""
    if not isinstance(given, Mapping):
        raise ValueError(f"{path} must be a mapping, got {given!r}")
    types = _TYPES[cls]
    unknown = sorted(set(given) - set(types))
    if unknown:
        raise TypeError(f"unknown keys {[f'{path}.{k}' for k in unknown]}; {path} takes {sorted(types)}")
    defaults = {f.name for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
    missing = sorted(set(types) - set(given) - defaults)
    if missing:
        raise ValueError(f"{path} lacks {missing}")
    out = {}
    for key, value in given.items():
        typ, name = types[key], f"{path}.{key}"
        if typ is Tilt:
            out[key] = None if value is None else _section(Tilt, value, name)
        elif isinstance(typ, tuple):
            if not isinstance(value, (list, tuple)):
                raise ValueError(f"{name} must be a list, got {value!r}")
            out[key] = tuple(typed(name, x, typ[0]) for x in value)
        else:
            out[key] = typed(name, value, typ)
    return cls(**out)


def typed(name: str, value: Any, typ: type) -> Any:
    """``value`` as ``typ``, or a ValueError naming the key (no NaN, inf or bool for a number)."""
    if typ in (bool, str, dict):
        if not isinstance(value, typ):
            raise ValueError(f"{name} must be {({bool: 'true or false', str: 'a string', dict: 'a mapping'})[typ]}, "
                             f"got {value!r}")  # fmt: skip
        return dict(value) if typ is dict else value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if typ is int:
        if value != int(value):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        return int(value)
    return float(value)


def _ppo(ppo: Mapping[str, Any]) -> dict[str, Any]:
    """The ppo section checked: its zoo keys present, no zoo-only key, PPO's numbers in range."""
    ppo = copy.deepcopy(dict(ppo))
    held = sorted(set(ppo) & set(ZOO_ONLY))
    if held:
        raise ValueError(f"ppo.{held[0]}: quad-env builds the kind's actor and its normalisation itself "
                         "(actor.name); rl-zoo3 takes policy and normalize on its command line")  # fmt: skip
    for key in ZOO_KEYS:
        if key not in ppo:
            raise ValueError(f"ppo lacks {key}")
        ppo[key] = typed(f"ppo.{key}", ppo[key], int)
        if ppo[key] <= 0:
            raise ValueError(f"ppo.{key} must be positive, got {ppo[key]}")
    for key in ("n_steps", "batch_size", "n_epochs"):
        if key in ppo and typed(f"ppo.{key}", ppo[key], int) < 1:
            raise ValueError(f"ppo.{key} must be >= 1, got {ppo[key]!r}")
    if "n_steps" not in ppo:
        raise ValueError("ppo lacks n_steps")
    for key in ("gamma", "gae_lambda"):
        if key in ppo and not 0.0 < typed(f"ppo.{key}", ppo[key], float) <= 1.0:
            raise ValueError(f"ppo.{key} must lie in (0, 1], got {ppo[key]!r}")
    for key in ("learning_rate", "clip_range", "ent_coef", "vf_coef", "max_grad_norm"):
        value = ppo.get(key)
        if isinstance(value, str) and value.startswith("lin_"):  # rl-zoo3's linear schedule
            value = value[4:]
            with contextlib.suppress(ValueError):
                value = float(value)
        if value is not None and typed(f"ppo.{key}", value, float) < 0.0:
            raise ValueError(f"ppo.{key} must be >= 0, got {ppo[key]!r}")
    kw = ppo.setdefault("policy_kwargs", {})
    arch = kw.get("net_arch")
    if not (isinstance(arch, Mapping) and set(arch) == {"pi", "vf"}):
        raise ValueError("ppo.policy_kwargs.net_arch must be {pi: [actor widths], vf: [critic widths]}, got "
                         f"{arch!r}")  # fmt: skip
    kw["net_arch"] = {k: [typed(f"ppo.policy_kwargs.net_arch.{k}", w, int) for w in arch[k]] for k in ("pi", "vf")}
    if "log_std_init" in kw:
        kw["log_std_init"] = typed("ppo.policy_kwargs.log_std_init", kw["log_std_init"], float)
    return ppo


def _validate(c: TrainConfig) -> None:
    """Raise ValueError for values that disagree with each other or with the registries."""
    import gymnasium as gym

    import quad_env  # noqa: F401 - registers the ids
    from quad_env.bench.evaluation import EVAL_SEED_BASE
    from quad_env.references import REFERENCES

    if c.env.id not in gym.registry:
        ids = sorted(k for k in gym.registry if k.startswith("quad_env/"))
        raise ValueError(f"unknown env id {c.env.id!r}; registered: {ids}")
    if not 0 <= c.run.seed < EVAL_SEED_BASE:
        raise ValueError(f"training seeds must lie in [0, {EVAL_SEED_BASE}) (evaluation uses the rest)")
    if c.env.vec_env not in VEC_ENVS:
        raise ValueError(f"env.vec_env must be one of {VEC_ENVS}, got {c.env.vec_env!r}")
    if c.env.reference not in REFERENCES:
        raise ValueError(f"unknown reference {c.env.reference!r}; choose one of {sorted(REFERENCES)}")
    if "reference" in c.env.kwargs:
        raise ValueError("the training reference is env.reference, not an env.kwargs entry")
    if c.env.tilt is not None and not (c.env.tilt.penalty >= 0 and c.env.tilt.margin >= 0):
        raise ValueError(f"env.tilt's penalty and margin must be >= 0, got {c.env.tilt}")
    a, spec = c.actor, actor(c.actor.name)
    if c.mode not in spec.modes:
        raise ValueError(f"actor {a.name!r} serves {spec.modes} agents, not a {c.mode} one")
    if spec.needs_observer and not a.observer_taus:
        raise ValueError(f"actor {a.name!r} needs actor.observer_taus")
    if a.privileged_critic and spec.reads == "everything":
        raise ValueError(f"actor.privileged_critic needs an actor that does not read everything (not {a.name!r})")
    if a.estimate_differences and len(a.observer_taus) < 2:
        raise ValueError("estimate_differences needs at least two observer_taus (the others are taken against the "
                         "slowest)")  # fmt: skip
    if c.residual is not None:
        _validate_residual(c.residual, a, spec.hand_start, c.env.guard)


def _validate_residual(r: ResidualConfig, a: ActorConfig, hand_start: bool, guard: bool) -> None:
    if len(r.scale) != 3 or min(r.scale) <= 0:
        raise ValueError(f"residual.scale must be three positive half-ranges, got {r.scale}")
    if r.penalty < 0:
        raise ValueError(f"residual.penalty must be >= 0, got {r.penalty}")
    if r.init not in ACTOR_INITS:
        raise ValueError(f"residual.init must be one of {tuple(ACTOR_INITS)}, got {r.init!r}")
    needs = ACTOR_INITS[r.init]
    if r.init != "zero" and not (set(needs) <= set(a.observer_taus) and hand_start and not a.estimate_differences):
        raise ValueError(f"residual.init={r.init!r} needs an actor that can start at a hand design, {needs} among "
                         "observer_taus and the estimates as levels")  # fmt: skip
    if r.base != "linear_error":
        from agents.wrappers import base_design

        if not guard:
            raise ValueError(f"base {r.base!r} flies with its own guards (part of the design): env.guard must be true")
        if r.init != "zero":
            raise ValueError(f"residual.init={r.init!r} starts the residual at a hand observer on the paper's law; "
                             f"base {r.base!r} is one already (use init: zero)")  # fmt: skip
        base_design(r.base)  # raises for a controller a residual cannot ride on


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def check(config: TrainConfig) -> None:
    """Raise ValueError for anything of ``config`` that would fail only once training has started:
    an unknown training or evaluation scenario, env arguments the env does not take, PPO arguments
    PPO does not take. The CLIs call it before any folder exists."""
    import inspect

    import gymnasium as gym
    from stable_baselines3 import PPO

    from quad_env.bench.presets import expand_scenarios
    from quad_env.scenarios import make_scenario

    for name in (config.env.scenario, *expand_scenarios(config.run.eval_scenarios)):
        make_scenario(name)
    accepted = set(inspect.signature(PPO.__init__).parameters) - {"self", *PPO_OWN}
    unknown = sorted(set(config.ppo_arguments()) - accepted)
    if unknown:
        raise ValueError(f"unknown PPO arguments {unknown} (ppo.<arg>); PPO takes {sorted(accepted)}")
    try:
        gym.make(config.env.id, **config.all_env_kwargs()).close()
    except TypeError as e:
        raise ValueError(f"env.kwargs: {e}") from None


#: Kinds no longer in the registry, and the live kind of the same mode their saved configs load as.
RETIRED_KINDS = {"residual_mlp": "residual"}
#: Where each key of the flat configurations written before the sections lives now.
FLAT_KEYS = {"env_id": "env.id", "scenario": "env.scenario", "reference": "env.reference",
             "env_kwargs": "env.kwargs", "guard": "env.guard", "vec_env": "env.vec_env",
             "env_threads": "env.threads", "actor": "actor.name", "observer_taus": "actor.observer_taus",
             "estimate_differences": "actor.estimate_differences", "integral": "actor.integral",
             "history": "actor.history", "privileged_critic": "actor.privileged_critic", "base": "residual.base",
             "residual_scale": "residual.scale", "residual_penalty": "residual.penalty",
             "actor_init": "residual.init", "total_timesteps": "ppo.n_timesteps", "n_envs": "ppo.n_envs",
             "actor_net": "ppo.policy_kwargs.net_arch.pi", "log_std_init": "ppo.policy_kwargs.log_std_init",
             "seed": "run.seed", "eval_freq": "run.eval_freq", "eval_episodes": "run.eval_episodes",
             "eval_scenarios": "run.eval_scenarios", "checkpoint_freq": "run.checkpoint_freq",
             "runs_dir": "run.runs_dir", "progress_bar": "run.progress_bar"}  # fmt: skip


def upgrade(fields: Mapping[str, Any]) -> dict[str, Any]:
    """A configuration mapping written by an older version in today's sections. Flat keys move to
    their section (:data:`FLAT_KEYS`); a direct agent's residual keys, which did nothing, are
    dropped; ``tilt_penalty``/``tilt_margin`` become ``env.tilt``; ``actor_inputs`` is the actor's
    old key; a run saved before the guards existed had them off and flew on the paper's law;
    ``agent`` or ``mode`` named the kind; a retired kind loads as the live one of its mode; the
    actor widths and ``log_std_init`` copied into ``ppo.policy_kwargs`` stay there."""
    fields = {k: v for k, v in fields.items() if k not in ("normalize_reward", "torch_threads")}
    if fields.get("kind") in RETIRED_KINDS:  # a saved config names every key: only the mode is the kind's
        fields["kind"] = RETIRED_KINDS[fields["kind"]]
    flat = {*FLAT_KEYS, "actor_inputs", "agent", "mode", "tilt_penalty", "tilt_margin"} - {"actor"}
    if not (set(fields) & flat or isinstance(fields.get("actor"), str)):
        return fields  # already in sections
    if "actor_inputs" in fields:
        fields["actor"] = fields.pop("actor_inputs")
    if "kind" not in fields and ("agent" in fields or "mode" in fields):
        fields.setdefault("guard", False)
        fields.setdefault("base", "linear_error")
        fields["kind"] = fields.pop("agent", None) or fields["mode"]
    fields.pop("agent", None)
    fields.pop("mode", None)
    fields["kind"] = RETIRED_KINDS.get(fields.get("kind", "residual"), fields.get("kind", "residual"))
    penalty, margin = fields.pop("tilt_penalty", 0.0), fields.pop("tilt_margin", 0.8)
    if agent_kind(fields["kind"]).mode == "direct":
        for key in ("base", "residual_scale", "residual_penalty", "actor_init"):
            fields.pop(key, None)
    out: dict[str, Any] = {"kind": fields.pop("kind")}
    ppo = dict(fields.pop("ppo", None) or {})
    kw = dict(ppo.pop("policy_kwargs", None) or {})
    arch = kw.pop("net_arch", None)
    for key, value in fields.items():
        if key not in FLAT_KEYS:
            raise TypeError(f"unknown configuration key {key!r}")
        _assign(out, FLAT_KEYS[key], list(value) if isinstance(value, tuple) else value)
    if penalty:
        _assign(out, "env.tilt", {"penalty": penalty, "margin": margin})
    if ppo:
        out["ppo"] = _merge(ppo, out.get("ppo", {}))
    if isinstance(arch, Mapping) and "vf" in arch:
        _assign(out, "ppo.policy_kwargs.net_arch.vf", list(arch["vf"]))
        if "pi" in arch and "actor_net" not in fields:
            _assign(out, "ppo.policy_kwargs.net_arch.pi", list(arch["pi"]))
    for key, value in kw.items():
        out.setdefault("ppo", {}).setdefault("policy_kwargs", {}).setdefault(key, value)
    return out
