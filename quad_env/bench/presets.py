"""What the benchmark runs, as data: the evaluation suites, the table rows, the presets.

A new suite is one entry of :data:`SUITES`, a new preset one entry of :data:`PRESETS`, a new
held-out cell one entry of :data:`CELLS`; nothing else names them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from agents.registry import AGENTS
from baselines import SENSED, SWITCHES

#: Named evaluation suites, the one list the CLIs (``--scenarios <suite>``; "suite" = "full"), the
#: presets and the README's results table ("headline") draw from. "full": nominal, every single
#: disturbance (wind at all three constant speeds), and the combined one.
SUITES: dict[str, tuple[str, ...]] = {
    "quick": ("nominal", "payload", "motor_lag", "wind_constant_8.5", "wind_dryden_8.5", "hard"),
    "headline": ("nominal", "payload", "wind_constant_8.5", "wind_constant_12.1", "wind_dryden_8.5", "hard"),
    # Neural-Fly's wind-tunnel conditions on its figure-8 (the default reference)
    "neural_fly": ("nominal", "wind_constant_4.2", "wind_constant_8.5", "wind_constant_12.1",
                   "wind_sinusoidal_8.5_2.4"),
    "full": (
        "nominal", "payload", "inertia", "thrust_coeff", "motor_lag", "wind_constant_4.2", "wind_constant_8.5",
        "wind_constant_12.1", "wind_sinusoidal_8.5", "wind_dryden_8.5", "quadratic_drag", "noise", "delay", "hard",
    ),
}  # fmt: skip


def expand_scenarios(names: Iterable[str]) -> list[str]:
    """Scenario names with suite names (:data:`SUITES`, "suite" = "full") replaced by their members."""
    out: list[str] = []
    for name in names:
        out += list(SUITES["full" if name == "suite" else name]) if name in (*SUITES, "suite") else [name]
    return out


#: One row per design family at its tuned setting (the main table): the paper's law at the paper's
#: gains (the mission's reference point), the tuned observer design, the Kalman design from the
#: models alone, the adaptive Kalman bank, INDI, L1, SE(3), PID, and the in-loop law (the exactness
#: bound).
FAMILIES = ("linear_error", "linear_error_observer_tuned", "kalman", "kalman_adaptive", "indi", "l1", "se3", "pid",
            "linear_error_in_loop")  # fmt: skip
#: The privileged bound (:mod:`baselines.privileged`): reads the truth no real controller has,
#: gives every scenario a bound and never enters the verdict.
BOUNDS = ("privileged",)
#: The variants and hand settings behind the families (the ablation table).
ABLATION = ("linear_error_observer", "linear_error_observer_fast", "linear_error_observer_split",
            "linear_error_observer_guarded", "linear_error_observer_split_guarded", "linear_error_observer_wide",
            "linear_error_integral", "kalman_adaptive_hand", "indi_hand", "l1_hand", "se3_rotorpy",
            "pid_px4", *SWITCHES)  # fmt: skip
#: The inner-loop sensor table: each family ideal (its in-loop law on the true state, the default)
#: beside ``<family>_imu`` (the same on the IMU-like sensor of :mod:`quad_env.sensor`).
SENSOR_ROWS = tuple(row for f in SENSED for row in (f, f"{f}_imu"))
#: The hand settings whose breaking points are the tuning's robustness screen
#: (:data:`quad_env.bench.tuning.STRESS`): the full envelope sweeps them beside the families.
SCREEN_REFERENCES = ("pid_px4", "se3_rotorpy")
#: Baselines that run at the physics rate (the law inside the RK4 loop): a bound, not a design an
#: agent at the agent rate could be; the verdict compares agents with the others.
PHYSICS_RATE = ("linear_error_in_loop",)
#: The agent kinds (:data:`agents.registry.AGENTS`); an agent's rows are labelled ``ppo_<kind>``.
KINDS = tuple(AGENTS)
#: The kinds whose actor reads privileged information (a teacher, ``actor.privileged_actor``): in
#: the tables and the gap to the bound, never in the verdict (no real controller could fly them).
PRIVILEGED_KINDS = tuple(k for k in KINDS if AGENTS[k].settings["actor"].get("privileged_actor"))
#: The main table's rows: the design families at their tuned settings, the bound, the agent kinds.
TABLE_ROWS = (*FAMILIES, *BOUNDS, *(f"ppo_{k}" for k in KINDS))
#: The README's rows: the paper's law, the tuned designs, the classic controllers, the agent kinds.
README_ROWS = ("linear_error", "linear_error_observer_tuned", "kalman", "kalman_adaptive", "indi", "se3", "pid",
               *(f"ppo_{k}" for k in KINDS if k != "direct"))  # fmt: skip

#: Held-out cells (reference, scenario): the figure-8 in 15 m/s constant wind (``randomized`` trains
#: on 0-12.1 m/s), and the lemniscate, circle and a seeded random reference in nominal, 8.5 m/s wind
#: and ``hard``.
CELLS = (
    ("figure8", "wind_constant_15.0"),
    *((ref, sc) for ref in ("lemniscate", "circle", "random") for sc in ("nominal", "wind_constant_8.5", "hard")),
)
#: What the cells hold out, for the tables.
HELD_OUT = ("Held out: the lemniscate and the circle, random references drawn from evaluation seeds (only "
            "`residual_general` trains on random ones, from training seeds), wind above 12.1 m/s. "
            "Position RMSE [cm] after 3 s; agents: mean ± 95 % CI over training seeds.")  # fmt: skip
#: The designs the held-out cells evaluate beside the agents: the linearised layer's family (the
#: ones a residual agent composes with).
CELL_DESIGNS = ("linear_error", "linear_error_observer_tuned", "kalman", "kalman_adaptive",
                "linear_error_observer_wide")  # fmt: skip

#: The quick preset's envelope grids: three magnitudes per axis, inside, near and past where the
#: hand designs break.
COARSE_GRIDS = {"speed": (1.0, 1.5, 2.0), "rotor_lag": (0.0, 0.05, 0.1), "wind": (0.0, 15.0, 30.0),
                "payload": (0.0, 0.5, 1.0), "offset": (0.0, 2.5, 5.0), "noise": (0.0, 4.0, 16.0),
                "delay": (0.0, 2.0, 4.0)}  # fmt: skip


@dataclass(frozen=True)
class EnvelopeSweep:
    """The envelope sweep (:mod:`quad_env.bench.envelope`) of a preset: the designs and every
    swept agent, ``seeds`` evaluation seeds per magnitude, ``refine`` bisection rounds."""

    seeds: int
    refine: int
    designs: tuple[str, ...] | None = None  # None: the preset's designs
    grids: Mapping[str, tuple[float, ...]] | None = None  # None: each axis's own grid


@dataclass(frozen=True)
class Preset:
    """What one benchmark preset trains, evaluates and sweeps.

    Attributes:
        seeds: Training seeds per agent kind.
        timesteps: PPO timesteps per agent kind; its keys are the kinds trained by default.
        scenarios: The evaluation scenarios.
        episodes: Evaluation seeds per scenario.
        designs: The hand designs evaluated beside the agents.
        crash_seeds: ``hard`` also over this many evaluation seeds, for its failure rates (0: not).
        generalization: Also evaluate the held-out cells (:data:`CELLS`).
        envelope: The envelope sweep, or None.
        curve_freq: Timesteps between a training run's evaluations for its learning curve (0: none).
        transfer: Also fly each tuned family at the settings tuned on the other vehicles (the
            transfer table).
    """

    seeds: int
    timesteps: Mapping[str, int]
    scenarios: tuple[str, ...]
    episodes: int
    designs: tuple[str, ...]
    crash_seeds: int = 0
    generalization: bool = False
    envelope: EnvelopeSweep | None = field(default=None)
    curve_freq: int = 0
    transfer: bool = False


#: The presets ``quad-env benchmark`` runs (``--preset NAME``). The quick preset trains the default
#: residual (500k timesteps) beside the bootstrapped direct agent (its cloning and one PPO rollout);
#: the PPO-only direct kinds need their 3M timesteps (315 s beside the residual runs; 45 cm on the
#: nominal figure-8 at 1M), more than the quick job's whole budget, so only the full preset trains
#: them, with ``residual_general``.
PRESETS: dict[str, Preset] = {
    "quick": Preset(seeds=1, timesteps={"residual": 500_000,
                                        "direct_bootstrapped": AGENTS["direct_bootstrapped"].timesteps},
                    scenarios=SUITES["quick"], episodes=3, designs=FAMILIES + BOUNDS,
                    envelope=EnvelopeSweep(1, 1, ("linear_error", "kalman_adaptive", "se3", "pid"), COARSE_GRIDS)),
    # the full suite and Neural-Fly's time-varying tunnel wind (its other conditions are in the suite)
    "full": Preset(seeds=5, timesteps={k: AGENTS[k].timesteps for k in KINDS},
                   scenarios=tuple(dict.fromkeys(SUITES["full"] + SUITES["neural_fly"])), episodes=10,
                   designs=FAMILIES + BOUNDS + ABLATION + tuple(f"{f}_imu" for f in SENSED), crash_seeds=100,
                   generalization=True, envelope=EnvelopeSweep(5, 3, (*FAMILIES, *SCREEN_REFERENCES)),
                   curve_freq=200_000, transfer=True),
}  # fmt: skip
