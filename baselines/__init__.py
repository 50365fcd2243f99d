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
* ``se3`` -- Lee et al.'s geometric controller on the wrench layer;
* ``pid`` -- a PX4-style cascaded PID on the wrench layer.
"""

from __future__ import annotations

from typing import Any

from baselines.base import Controller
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
from baselines.se3 import SE3Controller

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
    "se3": SE3Controller,
    "pid": CascadedPID,
}


def make_controller(name: str, **kwargs: Any) -> Controller:
    """A baseline controller by name."""
    try:
        return CONTROLLERS[name](**kwargs)
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}") from None


__all__ = [
    "CONTROLLERS",
    "CascadedPID",
    "Controller",
    "FastObserver",
    "GuardedObserver",
    "GuardedSplitObserver",
    "InLoopLinearError",
    "LinearErrorController",
    "LinearErrorIntegral",
    "LinearErrorObserver",
    "SE3Controller",
    "SplitObserver",
    "WideSplitObserver",
    "make_controller",
]
