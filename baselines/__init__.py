"""Analytic controllers sharing one interface (:class:`baselines.base.Controller`).

``make_controller(name, **kwargs)`` builds one by name (:data:`CONTROLLERS`):

* ``linear_error`` -- the paper's linear error dynamics (30), (32), (33) as a policy at the agent
  rate (the fair comparison with RL agents);
* ``linear_error_in_loop`` -- the same law evaluated at every RK4 stage (its best case);
* ``linear_error_integral`` -- the same law plus a hand-tuned integral residual (what a residual
  of the agents' structure can reach; not from the paper);
* ``linear_error_observer`` -- the same law plus a disturbance-observer residual (hand-designed,
  exactly the paper's law on the nominal model; not from the paper);
* ``linear_error_observer_fast`` -- the same with a fast estimate (0.5 s) and the model-derived
  gains: the other end of the hand observer's trade (exact in constant wind, crashes in ``hard``);
* ``linear_error_observer_split`` -- x/y from the fast estimate with the model's gain, z from the
  slow one with gain 1 (each axis at the safe end of the observer's trade);
* ``linear_error_observer_guarded``, ``linear_error_observer_split_guarded`` -- the hand and split
  observers with the guards of :mod:`baselines.guard` (a v_z floor that keeps the thrust axis
  within 60 deg, setpoint limits on the x/y law's cascade), which act only in large transients;
* ``linear_error_observer_wide`` -- the guarded split observer on a layer with a wider action Box
  (the default Box, not the law, is where that design breaks under payload, start offsets and
  noise);

How each compares, with the commands that measure it: ``docs/benchmark.md``.
* ``linear_error_observer_tuned`` -- the wide design at the setting the tuning protocol found
  (:mod:`baselines.tuning`: the time constants, the z gain and the law's poles);
* ``kalman`` -- the paper's law on a steady-state Kalman filter of the linearised chains with bias
  and Dryden gust states, built from the env's noise and disturbance models alone
  (:mod:`baselines.kalman`); ``kalman_adaptive`` -- a bank of such filters over noise scales,
  weighted by their innovations (fast where the observation is clean), built from the models
  alone as ``kalman_adaptive_hand``, at its tuned poles, forgetting and model wind as
  ``kalman_adaptive``;
* ``indi_hand`` -- incremental nonlinear dynamic inversion of the acceleration on SE(3)'s attitude
  law, ``l1_hand`` -- SE(3) with L1 adaptive augmentation of the translational loop, both at hand
  settings (:mod:`baselines.adaptive`); ``indi`` and ``l1`` the same at their tuned settings;
* ``se3_rotorpy`` -- Lee et al.'s geometric controller on the attitude layer at RotorPy's gains;
  ``se3`` the same at its tuned gains;
* ``pid_px4`` -- a PX4-style cascaded PID on the attitude layer at PX4's gains; ``pid`` the same at
  its tuned gains;
* ``privileged`` -- the bound, not a design: the ``kalman`` design's law on the true errors, the
  true disturbance of the last step and the true delay, read from the env it flies
  (:mod:`baselines.privileged`); it never enters the verdict.

A tuned id reads its setting from ``baselines/tuned/<id>.json`` (``quad-env tune`` writes it).
``<family>_no_<switch>`` (:data:`SWITCHES`) is a tuned family with one of the features every design
has turned off: the known drag's feedforward, the guard, the in-loop attitude law, the Kalman
designs' bias rate, the adaptive bank's delay hypotheses. ``<design>_imu`` (:data:`SENSED`) is a
design whose inner loop reads the IMU-like sensor of :mod:`quad_env.sensor` instead of the truth.
"""

from __future__ import annotations

from typing import Any

from baselines.adaptive import INDIController, L1Controller
from baselines.base import Controller
from baselines.kalman import AdaptiveKalmanDesign, KalmanDesign
from baselines.linear_error import (
    FastObserver,
    GuardedObserver,
    GuardedSplitObserver,
    InLoopLinearError,
    LinearErrorController,
    LinearErrorIntegral,
    LinearErrorObserver,
    SplitObserver,
    WideSplitObserver,
)
from baselines.pid import CascadedPID
from baselines.privileged import PrivilegedBound
from baselines.se3 import SE3Controller
from baselines.tuning import sensed, switched, tuned

CONTROLLERS: dict[str, type[Controller]] = {
    "linear_error": LinearErrorController,
    "linear_error_in_loop": InLoopLinearError,
    "linear_error_integral": LinearErrorIntegral,
    "linear_error_observer": LinearErrorObserver,
    "linear_error_observer_fast": FastObserver,
    "linear_error_observer_split": SplitObserver,
    "linear_error_observer_guarded": GuardedObserver,
    "linear_error_observer_split_guarded": GuardedSplitObserver,
    "linear_error_observer_wide": WideSplitObserver,
    "linear_error_observer_tuned": tuned(
        WideSplitObserver,
        "linear_error_observer_tuned",
        "The wide observer design at its tuned setting (baselines/tuned/).",
    ),
    "kalman": KalmanDesign,
    "kalman_adaptive": tuned(
        AdaptiveKalmanDesign,
        "kalman_adaptive",
        "The adaptive Kalman bank at its tuned setting (baselines/tuned/kalman_adaptive.json).",
    ),
    "kalman_adaptive_hand": AdaptiveKalmanDesign,
    "indi": tuned(INDIController, "indi", "INDI at its tuned setting (baselines/tuned/indi.json)."),
    "indi_hand": INDIController,
    "l1": tuned(L1Controller, "l1", "SE(3) with L1 augmentation at its tuned setting (baselines/tuned/l1.json)."),
    "l1_hand": L1Controller,
    "se3": tuned(SE3Controller, "se3", "SE(3) at its tuned gains (baselines/tuned/se3.json)."),
    "se3_rotorpy": SE3Controller,
    "pid": tuned(CascadedPID, "pid", "The cascaded PID at its tuned gains (baselines/tuned/pid.json)."),
    "pid_px4": CascadedPID,
    "privileged": PrivilegedBound,
}
#: The parity switches: each tuned family with one structural feature off (the ablation table shows
#: what each is worth): the known drag's feedforward, the guard, the in-loop attitude law (off: the
#: wrench layer at the agent rate), the Kalman bias rate and the dynamic cancellation of d' and d'',
#: the Kalman filters' start from the disturbance's prior, the adaptive bank's delay hypotheses and
#: the prediction through the delay its posterior believes in.
SWITCHES: dict[str, dict[str, Any]] = {
    **{f"{f}_no_drag_feedforward": {"drag_feedforward": False} for f in ("se3", "indi", "l1", "pid")},
    **{f"{f}_no_guard": {"guard": False} for f in ("se3", "indi", "l1", "pid")},
    **{f"{f}_no_inner_loop": {"inner_loop": False} for f in ("se3", "indi", "l1", "pid")},
    **{f"{f}_no_rate": {"rate_state": False, "dynamic_cancellation": False} for f in ("kalman", "kalman_adaptive")},
    **{f"{f}_no_start_prior": {"start_prior": False} for f in ("kalman", "kalman_adaptive")},
    "kalman_adaptive_no_delay": {"delays": (0,)},
    "kalman_adaptive_no_delay_prediction": {"predict_delay": False},
}
CONTROLLERS.update({name: switched(CONTROLLERS[name.partition("_no_")[0]], name,
                                   f"{name.partition('_no_')[0]} with {fixed} (a parity switch off).", **fixed)
                    for name, fixed in SWITCHES.items()})  # fmt: skip


#: The designs whose inner loop can read through the IMU-like sensor: ``<name>_imu`` is ``<name>``
#: with its in-loop law on :class:`quad_env.sensor.InnerSensor`'s defaults (the sensor table).
SENSED = ("linear_error", "linear_error_observer_tuned", "kalman", "kalman_adaptive", "indi", "l1", "se3", "pid",
          "linear_error_in_loop")  # fmt: skip
CONTROLLERS.update({f"{name}_imu": sensed(CONTROLLERS[name], f"{name}_imu", f"{name} with its inner loop on the "
                                          "IMU-like sensor.") for name in SENSED})  # fmt: skip


def tuning_of(name: str) -> str | None:
    """The tuned id whose setting the controller ``name`` loads (itself, or the tuned design a
    parity switch or sensor variant is built on), or None for a design with no tuned setting."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}")
    return getattr(CONTROLLERS[name], "tuned_setting", None)


def make_controller(name: str, **kwargs: Any) -> Controller:
    """A baseline controller by name."""
    try:
        return CONTROLLERS[name](**kwargs)
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}") from None


__all__ = [
    "CONTROLLERS",
    "SENSED",
    "SWITCHES",
    "AdaptiveKalmanDesign",
    "CascadedPID",
    "Controller",
    "FastObserver",
    "GuardedObserver",
    "GuardedSplitObserver",
    "INDIController",
    "InLoopLinearError",
    "KalmanDesign",
    "L1Controller",
    "LinearErrorController",
    "LinearErrorIntegral",
    "LinearErrorObserver",
    "PrivilegedBound",
    "SE3Controller",
    "SplitObserver",
    "WideSplitObserver",
    "make_controller",
    "tuning_of",
]
