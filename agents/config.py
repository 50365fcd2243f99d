"""Training configuration as data: a dataclass, PPO hyperparameters from plain YAML per env id.

``agents/hyperparams/ppo.yml`` (residual agents) and ``ppo_direct.yml`` are in rl-baselines3-zoo's
format (one mapping per env id), so the same files serve ``python -m rl_zoo3.train --conf-file``.
They are the one home of PPO's hyperparameters: :func:`resolve` copies the PPO arguments of the
mode's file into ``TrainConfig.ppo`` under those the config gives; the zoo's own keys
(``n_timesteps``, ``policy``, ``n_envs``, ``normalize``) serve rl-zoo3 only (``quad-env train`` takes
them from the agent kind). No ``eval`` anywhere: ``policy_kwargs`` is a mapping.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from agents.registry import KIND_FIELDS, actor, agent_kind

HYPERPARAMS = Path(__file__).with_name("hyperparams") / "ppo.yml"
#: PPO hyperparameters of direct agents (same format; sized for the batched env).
HYPERPARAMS_DIRECT = Path(__file__).with_name("hyperparams") / "ppo_direct.yml"
ZOO_KEYS = ("n_timesteps", "policy", "n_envs", "normalize")
#: Output-layer starts of the residual actors and the estimates (time constants [s]) each needs:
#: zero (the analytic controller), "hand" (:class:`baselines.LinearErrorObserver`), "hand_split"
#: (:class:`baselines.SplitObserver`: fast x/y, slow z).
ACTOR_INITS: dict[str, tuple[float, ...]] = {"zero": (), "hand": (1.5,), "hand_split": (0.5, 1.5)}
VEC_ENVS = ("dummy", "subproc", "quad")


@dataclass
class TrainConfig:
    """Everything a training run needs; saved resolved as ``config.yaml`` in its run directory.

    Fields left at None take the agent kind's value (:data:`agents.registry.AGENTS`, where every
    kind writes each of them out), so ``TrainConfig(kind="direct")`` is the default direct agent and
    a config file need only say what differs. A resolved config (every field set, ``ppo`` filled from
    the YAML, :func:`resolve`) reproduces its run whatever the defaults become: that is what a run's
    ``config.yaml`` and the recorded experiments (``experiments/agents/*.yaml``) hold.

    Attributes:
        env_id: Registered env id.
        kind: The agent kind (:data:`agents.registry.AGENTS`): its mode (:attr:`mode`) and the
            settings of the fields left at None.
        actor: The actor architecture (:data:`agents.registry.ACTORS`).
        scenario: Training scenario.
        reference: The training envs' reference (:data:`quad_env.references.REFERENCES`):
            "figure8" (the env's own: Track's figure-8; Hover's set point, which takes no other),
            or "training" (per episode the figure-8 at a drawn speed or a random smooth one; the
            lemniscate and the circle held out). Evaluations choose their own reference.
        total_timesteps: PPO timesteps (None: the kind's budget); :func:`resolve` rounds it up to
            whole rollouts (``n_steps`` x ``n_envs``), the number PPO trains.
        seed: Training seed (< quad_env.bench.evaluation.EVAL_SEED_BASE, disjoint from evaluation).
        n_envs: Envs per learner.
        vec_env: "dummy" (one process), "subproc" (one process per env) or "quad" (the batched
            QuadVectorEnv in this process); ``scripts/bench_speed.py --ppo`` measures them.
        env_threads: Threads stepping the batched env (``vec_env="quad"``).
        residual_scale: Residual half-range (v_x, v_y, v_z) [m/s^4, m/s^4, m/s^2]. On the paper's
            law (the direct kinds carry 576, 576, 8): to cancel a disturbance acceleration d
            the residual must supply -b_2 d in snap (the law's acceleration feedback b_2 = 96 1/s^2
            resists the tilt that d needs): 576 = 96 x 6 m/s^2 covers 12 m/s wind (4.7 m/s^2 on
            this airframe); 8 m/s^2 in z covers +30 % payload (2.9 m/s^2) times the 2.3 gain of
            the v_z filter inversion. On an observer design that cancels d itself the residual is
            a correction and a smaller x/y range serves (the kinds' settings say which).
        integral: Append the position-error integral to the observation.
        observer_taus: Time constants [s] of the disturbance-observer estimates appended to the
            observation (empty: none); see :mod:`baselines.observer`.
        estimate_differences: The estimates enter the observation as differences from the slowest
            one (d_tau_i - d_tau_slowest, i < k: 3 (k - 1) columns), not as levels: zero in any
            steady state, so a residual on a base that cancels a steady disturbance itself (the
            Kalman bank) cannot bias it there and reads only how the disturbance changes. The
            history's measurements d_raw then enter minus the slowest estimate too.
        actor_net: Hidden layer widths of the actor (``()``: a linear actor).
        history: Steps of raw measurements and applied inputs appended.
        actor_init: Start of the residual actor's output layer (:data:`ACTOR_INITS`): "zero" (the
            base bit for bit), "hand" (the hand observer) or "hand_split" (the split
            hand observer, fast x/y and slow z estimate; needs observer_taus 0.5 and 1.5).
        base: The hand design a residual agent rides on: "linear_error" (the paper's law) or a
            :class:`baselines.base.ResidualBase` design of :data:`baselines.CONTROLLERS` (the
            observer designs, the Kalman designs: e.g. "kalman_adaptive"), whose env arguments
            (action Box, observation, twist gains) its envs are built with and whose guards act
            on the final v (:mod:`agents.wrappers`).
        residual_penalty: Weight w of the residual agents' extra reward term -w ||a||^2 (default 0.1).
        tilt_penalty: Weight w of the training-only tilt-margin term -w max(0, tilt - tilt_margin)^2
            (:class:`agents.wrappers.TrainingTerms`; 0: off).
        tilt_margin: Tilt [rad] above which the tilt penalty acts (the env terminates at 1.22).
        guard: Apply the guards of :mod:`baselines.guard` (the tilt guard on the agent's final v,
            the setpoint limits in a residual agent's analytic controller), in training and
            evaluation alike. With a design as ``base`` it must be True: the design's
            own guards act (they are part of the design).
        privileged_critic: Append the episode's plant parameters
            (:data:`quad_env.plant.PRIVILEGED`) to the observation for the critic only (an
            asymmetric actor-critic). No actor reads them; the evaluation never provides them.
        env_kwargs: Extra ``gym.make`` arguments.
        ppo: PPO keyword arguments over the mode's YAML (``agents/hyperparams``); the policy's
            ``log_std_init`` and actor widths are this config's own fields, never stored here.
        log_std_init: Initial log std of the Gaussian policy.
        eval_freq: Timesteps between periodic evaluations (0: none).
        eval_episodes: Evaluation seeds per scenario at each evaluation.
        eval_scenarios: Scenarios of the periodic evaluation.
        checkpoint_freq: Timesteps between checkpoints (0: none).
        runs_dir: Parent of the run directories.
        progress_bar: Print a progress line (timesteps, rate, latest evaluation, ETA) every 10 s.
    """

    env_id: str = "quad_env/Track-v2"
    kind: str = "residual"
    actor: str | None = None
    scenario: str | None = None
    reference: str | None = None
    total_timesteps: int | None = None
    seed: int = 0
    n_envs: int | None = None
    vec_env: str | None = None
    env_threads: int | None = None
    residual_scale: tuple[float, float, float] | None = None
    integral: bool | None = None
    observer_taus: tuple[float, ...] | None = None
    estimate_differences: bool | None = None
    actor_net: tuple[int, ...] | None = None
    history: int | None = None
    actor_init: str | None = None
    base: str | None = None
    residual_penalty: float | None = None
    tilt_penalty: float = 0.0
    tilt_margin: float = 0.8
    guard: bool | None = None
    privileged_critic: bool | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    ppo: dict[str, Any] = field(default_factory=dict)
    log_std_init: float | None = None
    eval_freq: int = 50_000
    eval_episodes: int = 3
    eval_scenarios: tuple[str, ...] = ("nominal", "hard")
    checkpoint_freq: int = 100_000
    runs_dir: str = "runs"
    progress_bar: bool = True

    def __post_init__(self) -> None:
        import gymnasium as gym

        import quad_env  # noqa: F401 - registers the ids
        from quad_env.bench.evaluation import EVAL_SEED_BASE

        if self.env_id not in gym.registry:
            ids = sorted(k for k in gym.registry if k.startswith("quad_env/"))
            raise ValueError(f"unknown env id {self.env_id!r}; registered: {ids}")
        kind = agent_kind(self.kind)
        for key in KIND_FIELDS:
            if key == "ppo":
                self.ppo = {**kind.settings["ppo"], **self.ppo}
            elif getattr(self, key) is None:
                setattr(self, key, kind.settings[key])
        if self.total_timesteps is None:
            self.total_timesteps = kind.timesteps
        for name, typ in _FIELD_TYPES.items():
            setattr(self, name, _typed(name, getattr(self, name), typ))
        if not (0 <= self.seed < EVAL_SEED_BASE):
            raise ValueError(f"training seeds must lie in [0, {EVAL_SEED_BASE}) (evaluation uses the rest)")
        if self.vec_env not in VEC_ENVS:
            raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {self.vec_env!r}")
        if self.total_timesteps <= 0 or self.n_envs <= 0:
            raise ValueError("total_timesteps and n_envs must be positive")
        if "log_std_init" in self.ppo.get("policy_kwargs", {}):
            raise ValueError("log_std_init is a TrainConfig field of its own, not a ppo.policy_kwargs entry")
        self.residual_scale = tuple(float(x) for x in self.residual_scale)
        self.observer_taus = tuple(float(x) for x in self.observer_taus)
        spec = actor(self.actor)
        if self.mode not in spec.modes:
            raise ValueError(f"actor {self.actor!r} serves {spec.modes} agents, not mode={self.mode!r}")
        if spec.needs_observer and not self.observer_taus:
            raise ValueError(f"actor {self.actor!r} needs observer_taus")
        self.actor_net = tuple(int(x) for x in self.actor_net)
        self.history = int(self.history)
        if self.privileged_critic and spec.reads == "everything":
            raise ValueError(f"privileged_critic needs an actor that does not read everything (not {self.actor!r})")
        if self.actor_init not in ACTOR_INITS:
            raise ValueError(f"actor_init must be one of {tuple(ACTOR_INITS)}, got {self.actor_init!r}")
        needs = ACTOR_INITS[self.actor_init]
        hand_ok = (self.mode == "residual" and set(needs) <= set(self.observer_taus) and spec.hand_start
                   and not self.estimate_differences)  # fmt: skip
        if self.estimate_differences and len(self.observer_taus) < 2:
            raise ValueError(
                "estimate_differences needs at least two observer_taus (the others are taken against the slowest)"
            )
        if self.actor_init != "zero" and not hand_ok:
            raise ValueError(f"actor_init={self.actor_init!r} needs a residual agent with an actor that can start "
                             f"at a hand design, {needs} among observer_taus and the estimates as levels")  # fmt: skip
        if self.base != "linear_error":
            from agents.wrappers import base_design

            if self.mode != "residual":
                raise ValueError(f"base={self.base!r} needs a residual agent (a direct agent has no base)")
            if not self.guard:
                raise ValueError(f"base {self.base!r} flies with its own guards (part of the design): guard must be "
                                 "True")  # fmt: skip
            if self.actor_init != "zero":
                raise ValueError(f"actor_init={self.actor_init!r} starts the residual at a hand observer on the "
                                 f"paper's law; base {self.base!r} is one already (use actor_init='zero')")  # fmt: skip
            base_design(self.base)  # raises for a controller a residual cannot ride on
        from quad_env.references import REFERENCES

        if self.reference not in REFERENCES:
            raise ValueError(f"unknown reference {self.reference!r}; choose one of {sorted(REFERENCES)}")
        if "reference" in self.env_kwargs:
            raise ValueError("the training reference is the reference field, not an env_kwargs entry")
        self.eval_scenarios = tuple(self.eval_scenarios)

    @property
    def mode(self) -> str:
        """The kind's mode: "residual" (v = v_base + scale a) or "direct" (v = v_max a)."""
        return agent_kind(self.kind).mode

    def flight_env_kwargs(self) -> dict[str, Any]:
        """The env arguments the agent flies with wherever it is evaluated (its ``agent.yaml``): the
        base design's, then ``env_kwargs``. The training reference is not one of them: an
        evaluation chooses its own reference (the figure-8, or a held-out one)."""
        from agents.wrappers import base_env_kwargs

        return {**base_env_kwargs(self.base), **self.env_kwargs}

    def all_env_kwargs(self) -> dict[str, Any]:
        """The ``gym.make`` arguments of this config's training envs: :meth:`flight_env_kwargs` and
        the training reference (where it is not the env's default figure-8)."""
        reference = {} if self.reference == "figure8" else {"reference": self.reference}
        return {**self.flight_env_kwargs(), **reference}

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML types (tuples as lists)."""
        d = dataclasses.asdict(self)
        for key in ("residual_scale", "eval_scenarios", "observer_taus"):
            d[key] = list(d[key])
        d["actor_net"] = list(self.actor_net)
        return d

    @classmethod
    def from_dict(cls, fields: dict[str, Any], **overrides: Any) -> TrainConfig:
        """A config from :meth:`to_dict`'s mapping (a ``config.yaml`` or an experiment file).
        Unknown keys raise, so a typo in a config file is an error, not a default."""
        unknown = set(fields) - set(cls.__dataclass_fields__)
        if unknown:
            raise TypeError(f"unknown TrainConfig fields {sorted(unknown)}; the fields: {sorted(FIELDS)}")
        fields = {**fields, **overrides}
        for key in ("residual_scale", "observer_taus", "eval_scenarios", "actor_net"):
            if fields.get(key) is not None:
                fields[key] = tuple(fields[key])
        return cls(**fields)

    @classmethod
    def from_file(cls, path: str | Path, **overrides: Any) -> TrainConfig:
        """The config in a YAML file (:meth:`from_dict`), with ``overrides`` applied. A recorded
        experiment (``experiments/agents/*.yaml``) is its kind and the settings it changes, plus
        its ``result`` row (what it measured: :mod:`agents.records`), which is not a setting."""
        fields = yaml.safe_load(Path(path).read_text())
        fields.pop("result", None)
        return cls.from_dict(fields, **overrides)


def apply_override(fields: dict[str, Any], assignment: str) -> None:
    """Apply ``key=value`` (a YAML value) to a TrainConfig mapping; ``ppo.<arg>`` and
    ``env_kwargs.<arg>`` reach into those mappings."""
    key, sep, value = assignment.partition("=")
    if not sep or not key:
        raise ValueError(f"an override is key=value, got {assignment!r}")
    target, parts = fields, key.split(".")
    for p in parts[:-1]:
        target = target.setdefault(p, {})
    parsed = yaml.safe_load(value)
    if isinstance(parsed, str):  # YAML 1.1 reads 1e-3 as a string
        with contextlib.suppress(ValueError):
            parsed = float(parsed)
    target[parts[-1]] = parsed


def load_hyperparams(env_id: str, path: str | Path = HYPERPARAMS) -> dict[str, Any]:
    """The YAML entry for ``env_id`` (zoo format)."""
    table = yaml.safe_load(Path(path).read_text())
    if env_id not in table:
        raise KeyError(f"no hyperparameters for {env_id!r} in {path}")
    return dict(table[env_id])


def resolve(config: TrainConfig, hyperparams_path: str | Path | None = None) -> TrainConfig:
    """Fill ``config.ppo`` from the mode's YAML (keeping explicitly given PPO arguments) and round
    ``total_timesteps`` up to whole rollouts of ``n_steps`` x ``n_envs`` (what PPO trains)."""
    default = HYPERPARAMS_DIRECT if config.mode == "direct" else HYPERPARAMS
    hp = load_hyperparams(config.env_id, hyperparams_path or default)
    ppo = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    ppo.update(config.ppo)
    _check_ppo(ppo)
    ppo["policy_kwargs"] = dict(ppo.get("policy_kwargs", {}))
    if "net_arch" in ppo["policy_kwargs"]:  # the actor's widths are config.actor_net: only the critic's stay
        ppo["policy_kwargs"]["net_arch"] = {"vf": _critic_widths(ppo["policy_kwargs"])}
    rollout = int(ppo["n_steps"]) * config.n_envs
    return dataclasses.replace(config, ppo=ppo, total_timesteps=rollout * math.ceil(config.total_timesteps / rollout))


#: Scalar fields and their types: a config file's or ``--set``'s value of another type is an error
#: that names the field (an integer-valued float is taken as that integer).
_FIELD_TYPES = {"seed": int, "total_timesteps": int, "n_envs": int, "env_threads": int, "history": int,
                "eval_freq": int, "eval_episodes": int, "checkpoint_freq": int, "residual_penalty": float,
                "tilt_penalty": float, "tilt_margin": float, "log_std_init": float, "integral": bool, "guard": bool,
                "estimate_differences": bool,
                "privileged_critic": bool, "progress_bar": bool}  # fmt: skip
#: PPO arguments ``quad-env train`` sets itself (never in ``ppo``).
_PPO_OWN = ("_init_setup_model", "seed", "device", "tensorboard_log", "verbose")


def _typed(name: str, value: Any, typ: type) -> Any:
    """``value`` as ``typ``, or a ValueError naming the field (no NaN, inf or bool for a number)."""
    if typ is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if typ is int:
        if value != int(value):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        return int(value)
    return float(value)


def _check_ppo(ppo: dict[str, Any]) -> None:
    """Raise ValueError for a PPO hyperparameter of the wrong type or range (before any division)."""
    for key in ("n_steps", "batch_size", "n_epochs"):
        if key in ppo and (_typed(f"ppo.{key}", ppo[key], int) < 1):
            raise ValueError(f"ppo.{key} must be >= 1, got {ppo[key]!r}")
    for key in ("gamma", "gae_lambda"):
        if key in ppo and not 0.0 < _typed(f"ppo.{key}", ppo[key], float) <= 1.0:
            raise ValueError(f"ppo.{key} must lie in (0, 1], got {ppo[key]!r}")
    for key in ("learning_rate", "clip_range", "ent_coef", "vf_coef", "max_grad_norm"):
        value = ppo.get(key)
        if isinstance(value, str) and value.startswith("lin_"):  # rl-zoo3's linear schedule
            value = value[4:]
            with contextlib.suppress(ValueError):
                value = float(value)
        if value is not None and _typed(f"ppo.{key}", value, float) < 0.0:
            raise ValueError(f"ppo.{key} must be >= 0, got {ppo[key]!r}")


def check(config: TrainConfig) -> None:
    """Raise ValueError for anything of a resolved ``config`` that would fail only once training has
    started: an unknown training or evaluation scenario, env arguments the
    env does not take, PPO arguments PPO does not take. The CLIs call it before any folder exists."""
    import inspect

    import gymnasium as gym
    from stable_baselines3 import PPO

    import quad_env  # noqa: F401 - registers the ids
    from quad_env.bench.presets import expand_scenarios
    from quad_env.scenarios import make_scenario

    for name in (config.scenario, *expand_scenarios(config.eval_scenarios)):
        make_scenario(name)
    accepted = set(inspect.signature(PPO.__init__).parameters) - {"self", "policy", "env", *_PPO_OWN}
    unknown = sorted(set(config.ppo) - accepted)
    if unknown:
        raise ValueError(f"unknown PPO arguments {unknown} (ppo.<arg>); PPO takes {sorted(accepted)}")
    try:
        gym.make(config.env_id, **config.all_env_kwargs()).close()
    except TypeError as e:
        raise ValueError(f"env_kwargs: {e}") from None


#: Kinds no longer in the registry, and the live kind of the same mode their saved configs load as.
RETIRED_KINDS = {"residual_mlp": "residual"}
#: Fields added after configs were first recorded, with the value a config without them means (the
#: estimates as levels; the figure-8): :func:`upgrade` fills them in, and a config that holds them
#: at these values is the same configuration as one written before they existed (the benchmark's
#: training cache keys it so).
LEGACY_DEFAULTS: dict[str, Any] = {"estimate_differences": False, "reference": "figure8"}


def upgrade(fields: dict[str, Any]) -> dict[str, Any]:
    """A config mapping written by an older version in today's fields: ``actor_inputs`` is the
    actor's old key; a run saved before the guards existed had them off and flew on the paper's law;
    ``agent`` (or, before kinds, ``mode``) named the kind; a retired kind (:data:`RETIRED_KINDS`)
    loads as the live one of its mode; the policy's ``log_std_init`` and actor widths were copied
    into ``ppo.policy_kwargs`` (the fields are the truth); the fields of :data:`LEGACY_DEFAULTS`
    take the value their absence meant; retired keys dropped."""
    fields = {k: v for k, v in fields.items() if k not in ("normalize_reward", "torch_threads")}
    if "actor_inputs" in fields:
        fields["actor"] = fields.pop("actor_inputs")
    if "kind" not in fields and ("agent" in fields or "mode" in fields):
        fields.setdefault("guard", False)
        fields.setdefault("base", "linear_error")
        fields["kind"] = fields.pop("agent", None) or fields["mode"]
    fields.pop("agent", None)
    fields.pop("mode", None)
    if fields.get("kind") in RETIRED_KINDS:  # a resolved config names every kind field: only the mode is the kind's
        fields["kind"] = RETIRED_KINDS[fields["kind"]]
    for key, value in LEGACY_DEFAULTS.items():
        fields.setdefault(key, value)
    ppo = dict(fields.get("ppo") or {})
    kw = dict(ppo.get("policy_kwargs") or {})
    kw.pop("log_std_init", None)
    arch = kw.get("net_arch")
    if isinstance(arch, dict) and "pi" in arch:
        if fields.get("actor_net") is None:
            fields["actor_net"] = list(arch["pi"])
        kw["net_arch"] = {k: v for k, v in arch.items() if k != "pi"}
    if kw or "policy_kwargs" in ppo:
        ppo["policy_kwargs"] = kw
    if "ppo" in fields:
        fields["ppo"] = ppo
    return fields


def policy_kwargs(config: TrainConfig) -> dict[str, Any]:
    """SB3's ``policy_kwargs`` of a resolved config: the YAML's, the config's ``log_std_init`` and
    its actor widths (the critic's from the YAML's ``net_arch``)."""
    kw = dict(config.ppo.get("policy_kwargs", {}))
    return {**kw, "log_std_init": config.log_std_init,
            "net_arch": {"pi": list(config.actor_net), "vf": _critic_widths(kw)}}  # fmt: skip


def _critic_widths(policy_kw: dict[str, Any]) -> list[int]:
    """The critic's hidden widths in SB3 ``policy_kwargs`` (``net_arch`` a dict or one list for both;
    SB3's 64 x 64 if unset)."""
    arch = policy_kw.get("net_arch", {})
    return list(arch.get("vf", [64, 64]) if isinstance(arch, dict) else arch)


#: The fields of TrainConfig (what a config file may set).
FIELDS = tuple(TrainConfig.__dataclass_fields__)
