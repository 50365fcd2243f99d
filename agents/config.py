"""Training configuration as data: a dataclass, PPO hyperparameters from plain YAML per env id.

``agents/hyperparams/ppo.yml`` is in rl-baselines3-zoo's format (one mapping per env id), so the
same file serves ``python -m rl_zoo3.train --conf-file agents/hyperparams/ppo.yml``. Zoo-only keys
(``n_timesteps``, ``policy``, ``n_envs``, ``normalize``) are read into :class:`TrainConfig`'s own
fields; the rest are PPO's keyword arguments. No ``eval`` anywhere: ``policy_kwargs`` is a mapping.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

HYPERPARAMS = Path(__file__).with_name("hyperparams") / "ppo.yml"
#: PPO hyperparameters of direct agents (same format; sized for the batched env).
HYPERPARAMS_DIRECT = Path(__file__).with_name("hyperparams") / "ppo_direct.yml"

#: Per-mode defaults of the fields left at None. Both train on the batched env (N = 256 residual,
#: 512 direct: 16384-sample rollouts halved the direct agent's error at the same wall time; its
#: compiled loop runs every scenario's effects: ~25k PPO timesteps/s for residual agents on
#: domain randomisation against 2.1k with DummyVecEnv(4), docs/bench_speed_ppo.md). Residual
#: agents train on domain randomisation with a fast and a slow estimate (0.5 s, 1.5 s) and gSDE
#: exploration (log sigma_0 -2 for the noise matrix; use_sde in agents/hyperparams/ppo.yml)
#: and the guards of :mod:`baselines.guard` (tilt guard, setpoint limits: the crashes of ``hard``);
#: direct agents on the nominal model with a linear actor on
#: the error observation (the optimal tracking law on the linearised plant is linear in it) and no
#: observer or integral (nothing to estimate on the nominal model). The runs behind these choices:
#: docs/agent-experiments.md.
MODE_DEFAULTS: dict[str, dict[str, Any]] = {
    "residual": {"scenario": "randomized", "n_envs": 256, "vec_env": "quad", "env_threads": 2, "integral": True,
                 "observer_taus": (0.5, 1.5), "log_std_init": -2.0, "guard": True},
    "direct": {"scenario": "nominal", "n_envs": 512, "vec_env": "quad", "env_threads": 2, "integral": False,
               "observer_taus": (), "log_std_init": -1.5, "guard": False},
}  # fmt: skip
ZOO_KEYS = ("n_timesteps", "policy", "n_envs", "normalize")
#: Bias-free actors on the whole observation scaled by its running RMS (direct agents; and the
#: residual feedback actor, which reads the error and estimate blocks of that observation).
ODD_ACTORS = ("odd", "odd_isotropic", "feedback_isotropic")
#: Residual actors with an MLP (default widths 64 x 64, a 4-step history).
MLP_ACTORS = ("general", "scheduled", "scheduled_isotropic")
#: Actors that read the disturbance observer's estimates through a fixed scale.
ESTIMATE_ACTORS = ("disturbance", "general", "scheduled", "isotropic", "scheduled_isotropic")
#: Output-layer starts of the residual actors and the estimates (time constants [s]) each needs:
#: zero (the analytic controller), "hand" (:class:`baselines.LinearErrorObserver`), "hand_split"
#: (:class:`baselines.SplitObserver`: fast x/y, slow z).
ACTOR_INITS: dict[str, tuple[float, ...]] = {"zero": (), "hand": (1.5,), "hand_split": (0.5, 1.5)}


@dataclass
class TrainConfig:
    """Everything a training run needs; saved resolved as ``config.yaml`` in its run directory.

    Attributes:
        env_id: Registered env id.
        mode: "residual" (v = v_analytic + scale a) or "direct" (v = v_max a).
        scenario: Training scenario. Fields documented "per mode" default to :data:`MODE_DEFAULTS` when None.
        total_timesteps: PPO timesteps.
        seed: Training seed (< quad_env.evaluation.EVAL_SEED_BASE, disjoint from evaluation).
        n_envs: Envs per learner (per mode).
        vec_env: "dummy" (one process), "subproc" (one process per env) or "quad" (the batched
            QuadVectorEnv in this process); ``scripts/bench_speed.py --ppo`` measures them.
        env_threads: Threads stepping the batched env (``vec_env="quad"``).
        residual_scale: Residual half-range (v_x, v_y, v_z) [m/s^4, m/s^4, m/s^2]. To cancel a
            disturbance acceleration d the residual must supply -b_2 d in snap (the analytic law's
            acceleration feedback b_2 = 96 1/s^2 resists the tilt that d needs): 576 = 96 x 6 m/s^2
            covers 12 m/s wind (4.7 m/s^2 on this airframe); 8 m/s^2 in z covers +30 % payload
            (2.9 m/s^2) times the 2.3 gain of the v_z filter inversion.
        integral: Append the position-error integral to the observation.
        observer_taus: Time constants [s] of the disturbance-observer estimates appended to the
            observation (empty: none); see :mod:`baselines.observer`. Residual default: 0.5 s and
            1.5 s -- with gain-space exploration (gSDE, ``agents/hyperparams/ppo.yml``) the
            isotropic actor learns to take x/y from the fast one and z from the slow one, as the
            best hand design does (``docs/agent-experiments.md``).
        actor_inputs: "disturbance" (the actor reads only the estimates and, with ``history``, the
            last measurements d_raw -- the columns that are zero on the nominal model -- through
            :class:`agents.residual_policy.DisturbanceResidualPolicy`: zero estimate, zero
            residual), "isotropic" (the same, one x/y gain and one z gain per estimate),
            "general" / "scheduled" / "scheduled_isotropic" (MLP residual actors,
            :mod:`agents.residual_policy`), "odd" (a bias-free linear actor on the whole
            observation, scaled by its running RMS without centering: zero error and zero
            reference give zero action, as the tracking law on the linearised plant does),
            "odd_isotropic" (the same with one x/y gain and one z gain per observation block,
            x and y sharing one RMS: the plant's symmetry), "feedback_isotropic" (a residual
            actor of that form on the tracking errors e_p, e_v, e_a, e_j, the integral and the
            estimates -- not the reference --: it can retune the law's own feedback as well as the
            estimate gains, and stays zero at zero error and zero estimate), "all" (SB3's MlpPolicy on the whole
            observation) or "auto": isotropic for residual agents, odd_isotropic for direct ones
            -- each the best of its mode over 5 seeds (docs/agent-experiments.md).
        actor_net: Hidden layer widths of the actor (``()``: a linear actor). None: linear for the
            disturbance actor (cancelling an acceleration is a linear map; a linear actor also
            learned faster, ``docs/agent-experiments.md``), the YAML's ``net_arch.pi`` otherwise.
        history: Steps of raw measurements and applied inputs appended (None: 4 for the MLP actors, 0 otherwise).
        actor_init: Start of the residual actor's output layer (:data:`ACTOR_INITS`): "zero" (the
            analytic controller bit for bit), "hand" (the hand observer) or "hand_split" (the split
            hand observer, fast x/y and slow z estimate; needs observer_taus 0.5 and 1.5).
        residual_penalty: Weight w of the residual agents' extra reward term -w ||a||^2.
        tilt_penalty: Weight w of the training-only tilt-margin term -w max(0, tilt - tilt_margin)^2
            (:class:`agents.wrappers.TrainingTerms`; 0: off).
        tilt_margin: Tilt [rad] above which the tilt penalty acts (the env terminates at 1.22).
        guard: Apply the guards of :mod:`baselines.guard` (the tilt guard on the agent's final v,
            the setpoint limits in a residual agent's analytic controller), in training and
            evaluation alike. Per mode: on for residual agents, off for direct ones.
        env_kwargs: Extra ``gym.make`` arguments.
        ppo: PPO keyword arguments (from the YAML unless given).
        log_std_init: Initial log std of the Gaussian policy (mode-specific default).
        eval_freq: Timesteps between periodic evaluations (0: none).
        eval_episodes: Evaluation seeds per scenario at each evaluation.
        eval_scenarios: Scenarios of the periodic evaluation.
        checkpoint_freq: Timesteps between checkpoints (0: none).
        runs_dir: Parent of the run directories.
        torch_threads: torch.set_num_threads (1: the env threads get the other cores).
        privileged_critic: Append the episode's plant parameters
            (:data:`quad_env.scenarios.PRIVILEGED`) to the observation for the critic only (an
            asymmetric actor-critic: the value baseline knows the wind, payload and lag the actor
            must infer). No actor reads them; the evaluation never provides them.
        progress_bar: Print a progress line (timesteps, rate, latest evaluation RMSE, ETA) every 10 s.
    """

    env_id: str = "quad_env/Track-v1"
    mode: str = "residual"
    scenario: str | None = None
    total_timesteps: int = 200_000
    seed: int = 0
    n_envs: int | None = None
    vec_env: str | None = None
    env_threads: int | None = None
    residual_scale: tuple[float, float, float] = (576.0, 576.0, 8.0)
    integral: bool | None = None
    observer_taus: tuple[float, ...] | None = None
    actor_inputs: str = "auto"
    actor_net: tuple[int, ...] | None = None
    history: int | None = None
    actor_init: str = "zero"
    residual_penalty: float = 0.1
    tilt_penalty: float = 0.0
    tilt_margin: float = 0.8
    guard: bool | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    ppo: dict[str, Any] = field(default_factory=dict)
    log_std_init: float | None = None
    eval_freq: int = 50_000
    eval_episodes: int = 3
    eval_scenarios: tuple[str, ...] = ("nominal", "hard")
    checkpoint_freq: int = 100_000
    runs_dir: str = "runs"
    torch_threads: int = 1
    progress_bar: bool = True
    normalize_reward: bool = True
    privileged_critic: bool = False

    def __post_init__(self) -> None:
        from quad_env.evaluation import EVAL_SEED_BASE

        if self.mode not in ("residual", "direct"):
            raise ValueError(f"mode must be 'residual' or 'direct', got {self.mode!r}")
        for key, value in MODE_DEFAULTS[self.mode].items():
            if getattr(self, key) is None:
                setattr(self, key, value)
        if not (0 <= self.seed < EVAL_SEED_BASE):
            raise ValueError(f"training seeds must lie in [0, {EVAL_SEED_BASE}) (evaluation uses the rest)")
        if self.vec_env not in ("dummy", "subproc", "quad"):
            raise ValueError(f"vec_env must be 'dummy', 'subproc' or 'quad', got {self.vec_env!r}")
        if self.total_timesteps <= 0 or self.n_envs <= 0:
            raise ValueError("total_timesteps and n_envs must be positive")
        self.residual_scale = tuple(float(x) for x in self.residual_scale)
        self.observer_taus = tuple(float(x) for x in self.observer_taus)
        if self.actor_inputs == "auto":
            self.actor_inputs = "isotropic" if self.mode == "residual" else "odd_isotropic"
        if self.actor_inputs not in ("all", *ODD_ACTORS, *ESTIMATE_ACTORS):
            raise ValueError(f"actor_inputs must be one of {('auto', 'all', *ODD_ACTORS, *ESTIMATE_ACTORS)}, "
                             f"got {self.actor_inputs!r}")  # fmt: skip
        if self.actor_inputs == "feedback_isotropic" and self.mode != "residual":
            raise ValueError("actor_inputs='feedback_isotropic' is a residual actor (mode='residual')")
        if self.actor_inputs in (*ESTIMATE_ACTORS, "feedback_isotropic") and not self.observer_taus:
            raise ValueError(f"actor_inputs={self.actor_inputs!r} needs observer_taus")
        if self.actor_net is None and self.actor_inputs in ("disturbance", "isotropic", *ODD_ACTORS):
            self.actor_net = ()
        if self.actor_net is None and self.actor_inputs in MLP_ACTORS:
            self.actor_net = (64, 64)
        if self.history is None:
            self.history = 4 if self.actor_inputs in MLP_ACTORS else 0
        self.history = int(self.history)
        if self.privileged_critic and self.actor_inputs == "all":
            raise ValueError("privileged_critic needs an actor that does not read the whole observation (not 'all')")
        if self.actor_init not in ACTOR_INITS:
            raise ValueError(f"actor_init must be one of {tuple(ACTOR_INITS)}, got {self.actor_init!r}")
        needs = ACTOR_INITS[self.actor_init]
        hand_ok = (self.mode == "residual" and set(needs) <= set(self.observer_taus)
                   and self.actor_inputs in ESTIMATE_ACTORS)  # fmt: skip
        if self.actor_init != "zero" and not hand_ok:
            raise ValueError(f"actor_init={self.actor_init!r} needs a residual agent with one of the actors "
                             f"{ESTIMATE_ACTORS} and {needs} among observer_taus")  # fmt: skip
        if self.actor_net is not None:
            self.actor_net = tuple(int(x) for x in self.actor_net)
        self.eval_scenarios = tuple(self.eval_scenarios)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["residual_scale"] = list(self.residual_scale)
        d["eval_scenarios"] = list(self.eval_scenarios)
        d["observer_taus"] = list(self.observer_taus)
        d["actor_net"] = None if self.actor_net is None else list(self.actor_net)
        return d


def load_hyperparams(env_id: str, path: str | Path = HYPERPARAMS) -> dict[str, Any]:
    """The YAML entry for ``env_id`` (zoo format)."""
    table = yaml.safe_load(Path(path).read_text())
    if env_id not in table:
        raise KeyError(f"no hyperparameters for {env_id!r} in {path}")
    return dict(table[env_id])


def resolve(config: TrainConfig, hyperparams_path: str | Path | None = None) -> TrainConfig:
    """Fill ``config.ppo`` from the mode's YAML (keeping explicitly given PPO arguments)."""
    default = HYPERPARAMS_DIRECT if config.mode == "direct" else HYPERPARAMS
    hp = load_hyperparams(config.env_id, hyperparams_path or default)
    ppo = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    ppo.update(config.ppo)
    ppo.setdefault("policy_kwargs", {})
    ppo["policy_kwargs"] = {**ppo["policy_kwargs"], "log_std_init": config.log_std_init}
    if config.actor_net is not None:
        arch = ppo["policy_kwargs"].get("net_arch", {})
        vf = list(arch.get("vf", [64, 64])) if isinstance(arch, dict) else list(arch)
        ppo["policy_kwargs"]["net_arch"] = {"pi": list(config.actor_net), "vf": vf}
    return dataclasses.replace(config, ppo=ppo)
