"""The hand designs' tuning spaces and the tuned settings they load as their defaults.

A design's free parameters are a :class:`Space` (:data:`SPACES`, keyed by the controller id of its
tuned setting); ``quad-env tune`` searches it by the one protocol of :mod:`quad_env.bench.tuning`
(distribution, seeds, objective, robustness screen, budget) and writes the best trial to
``baselines/tuned/<id>.json`` (the Hummingbird's) or ``baselines/tuned/<vehicle>/<id>.json``
(``quad-env tune --vehicle``), which that controller id loads as its defaults on that vehicle
(:func:`tuned`; ``tuned_on=`` flies another vehicle's setting: the transfer table). Loading needs
nothing but the standard library: the designs fly without the benchmark's extra.

The paper's law keeps the paper's gains (``linear_error``): it is the mission's reference point,
not a design to tune.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Where the tuned settings live (one JSON file per controller id), inside the installed package.
TUNED_DIR = Path(__file__).with_name("tuned")


@dataclass(frozen=True)
class Param:
    """One free parameter: its range, searched on a log scale where ``log``."""

    name: str
    low: float
    high: float
    log: bool = False


@dataclass(frozen=True)
class Space:
    """A design's free parameters.

    Attributes:
        base: Controller id of the design at its hand setting (what each trial builds).
        params: The searched parameters.
        start: The hand setting in the search's parameters (the first trial).
        to_kwargs: Parameters -> the base controller's keyword arguments.
        summary: What is tuned, for ``--help`` and docs.
    """

    base: str
    params: tuple[Param, ...]
    start: Mapping[str, float]
    to_kwargs: Callable[[Mapping[str, float]], dict[str, Any]]
    summary: str

    def kwargs(self, params: Mapping[str, float]) -> dict[str, Any]:
        """The base controller's keyword arguments for ``params`` (every parameter required)."""
        missing = {p.name for p in self.params} - set(params)
        if missing:
            raise ValueError(f"missing parameters {sorted(missing)} for {self.base}")
        return self.to_kwargs(params)


def _observer(p: Mapping[str, float]) -> dict[str, Any]:
    return {"tau_xy": p["tau_xy"], "tau_z": p["tau_z"], "gain_z": p["gain_z"],
            "poles_xy": (p["pole_xy"],) * 4, "poles_z": (p["pole_z"],) * 2}  # fmt: skip


def _se3(p: Mapping[str, float]) -> dict[str, Any]:
    return {"kp": (p["kp_xy"], p["kp_xy"], p["kp_z"]), "kd": (p["kd_xy"], p["kd_xy"], p["kd_z"]), "kR": p["kR"],
            "kw": p["kw"]}  # fmt: skip


def _kalman(p: Mapping[str, float]) -> dict[str, Any]:
    return {"poles_xy": (p["pole_xy"],) * 4, "poles_z": (p["pole_z"],) * 2, "window": p["window"], "wind": p["wind"],
            "rate_time": p["rate_time"]}  # fmt: skip


def _indi(p: Mapping[str, float]) -> dict[str, Any]:
    return {**_se3(p), "filter_bandwidth": p["filter_bandwidth"], "actuator_tau": p["actuator_tau"]}


def _l1(p: Mapping[str, float]) -> dict[str, Any]:
    return {**_se3(p), "cutoff": p["cutoff"]}


def _pid(p: Mapping[str, float]) -> dict[str, Any]:
    def xyz(key: str) -> tuple[float, float, float]:
        return p[f"{key}_xy"], p[f"{key}_xy"], p[f"{key}_z"]

    return {"k_pos": xyz("k_pos"), "k_vel": xyz("k_vel"), "k_vel_i": xyz("k_vel_i"),
            "k_att": (p["k_att_xy"], p["k_att_xy"], 2.8), "k_rate": p["k_rate"]}  # fmt: skip


#: SE(3)'s gains (shared by the designs on its attitude law) and RotorPy's values of them.
_SE3 = (
    Param("kp_xy", 1.0, 60.0, log=True),
    Param("kp_z", 2.0, 80.0, log=True),
    Param("kd_xy", 1.0, 20.0, log=True),
    Param("kd_z", 1.0, 25.0, log=True),
    Param("kR", 20.0, 3000.0, log=True),
    Param("kw", 5.0, 150.0, log=True),
)
_SE3_START = {"kp_xy": 6.5, "kp_z": 15.0, "kd_xy": 4.0, "kd_z": 9.0, "kR": 544.0, "kw": 46.64}

#: The tuned designs: controller id of the tuned setting -> its search space.
SPACES: dict[str, Space] = {
    "linear_error_observer_tuned": Space(
        "linear_error_observer_wide",
        (Param("tau_xy", 0.005, 2.0, log=True), Param("tau_z", 0.02, 3.0, log=True), Param("gain_z", 0.5, 3.0),
         Param("pole_xy", -10.0, -2.0), Param("pole_z", -15.0, -3.0)),
        {"tau_xy": 0.5, "tau_z": 1.5, "gain_z": 1.0, "pole_xy": -4.0, "pole_z": -6.0},
        _observer,
        "the wide observer design: both estimates' time constants, the z gain, the law's poles (x/y four "
        "repeated, z two repeated); guards and Box as designed",
    ),
    "kalman_adaptive": Space(
        "kalman_adaptive_hand",
        (Param("pole_xy", -10.0, -2.0), Param("pole_z", -15.0, -3.0), Param("window", 0.1, 5.0, log=True),
         Param("wind", 2.0, 20.0, log=True), Param("rate_time", 0.005, 2.0, log=True)),
        {"pole_xy": -4.0, "pole_z": -6.0, "window": 1.0, "wind": 8.5, "rate_time": 0.02},
        _kalman,
        "the adaptive Kalman bank: the law's poles, the likelihoods' forgetting time, the wind speed its gust "
        "and bias model is built for, the time its bias rate may change within",
    ),
    "se3": Space("se3_rotorpy", _SE3, _SE3_START, _se3, "SE(3): position and velocity gains (x/y shared, z), attitude "
                 "and rate gains"),
    "indi": Space("indi_hand", (*_SE3, Param("filter_bandwidth", 3.0, 150.0, log=True),
                                Param("actuator_tau", 0.0, 0.1)),
                  {**_SE3_START, "filter_bandwidth": 20.0, "actuator_tau": 0.0}, _indi,
                  "INDI: the acceleration command's gains, the attitude law's, the low-pass bandwidth, the "
                  "actuator model's lag"),
    "l1": Space("l1_hand", (*_SE3, Param("cutoff", 1.0, 50.0, log=True)), {**_SE3_START, "cutoff": 10.0}, _l1,
                "L1 on SE(3): the baseline's gains and the low-pass bandwidth (not the predictor's pole: the "
                "estimate the dead-beat adaptation law hands C(s) does not depend on it, L1Controller)"),
    "pid": Space(
        "pid_px4",
        (Param("k_pos_xy", 0.3, 6.0, log=True), Param("k_pos_z", 0.3, 6.0, log=True),
         Param("k_vel_xy", 0.5, 12.0, log=True), Param("k_vel_z", 0.5, 15.0, log=True),
         Param("k_vel_i_xy", 0.0, 4.0), Param("k_vel_i_z", 0.0, 6.0), Param("k_att_xy", 2.0, 25.0, log=True),
         Param("k_rate", 5.0, 60.0, log=True)),
        {"k_pos_xy": 0.95, "k_pos_z": 1.0, "k_vel_xy": 1.8, "k_vel_z": 4.0, "k_vel_i_xy": 0.4, "k_vel_i_z": 2.0,
         "k_att_xy": 6.5, "k_rate": 20.0},
        _pid,
        "cascaded PID: position P, velocity P and I (x/y shared, z), roll/pitch attitude P, rate P",
    ),
}  # fmt: skip


def space(name: str) -> Space:
    """The search space of the tuned controller id ``name``."""
    if name not in SPACES:
        raise ValueError(f"no tuning space for {name!r}; tunable: {sorted(SPACES)}")
    return SPACES[name]


#: The vehicle whose settings sit at the top of a tuned directory (every other one's in its folder).
REFERENCE = "hummingbird"


def tuned_file(name: str, directory: str | Path | None = None, vehicle: str = REFERENCE) -> Path:
    """The tuned-setting file of controller id ``name`` for ``vehicle`` (a name of
    :data:`quad_env.params.VEHICLES`): ``<directory>/<name>.json`` for the Hummingbird,
    ``<directory>/<vehicle>/<name>.json`` for another."""
    root = Path(directory if directory is not None else TUNED_DIR)
    return root / f"{name}.json" if vehicle == REFERENCE else root / vehicle / f"{name}.json"


def load(name: str, directory: str | Path | None = None, vehicle: str = REFERENCE) -> dict[str, Any]:
    """The tuned-setting record of ``name`` on ``vehicle`` (parameters, objective, budget, command)."""
    path = tuned_file(name, directory, vehicle)
    if not path.exists():
        flag = "" if vehicle == REFERENCE else f" --vehicle {vehicle}"
        raise FileNotFoundError(f"{path} is missing: `quad-env tune --controllers {name}{flag}` writes it")
    return json.loads(path.read_text())


def tuned_kwargs(name: str, vehicle: str = REFERENCE) -> dict[str, Any]:
    """The base controller's keyword arguments at the tuned setting of ``name`` on ``vehicle`` (from
    :data:`TUNED_DIR`)."""
    return space(name).kwargs(load(name, vehicle=vehicle)["params"])


def switched(cls: type, name: str, doc: str, **fixed: Any) -> type:
    """A subclass of ``cls`` named ``name`` with the keyword arguments ``fixed`` set (a parity
    switch turned off on a tuned design, for the ablation table); others given pass through."""

    def init(self: Any, **kwargs: Any) -> None:
        cls.__init__(self, **{**kwargs, **fixed})

    return type(f"{cls.__name__}_{name}", (cls,), {"__init__": init, "name": name, "__doc__": doc,
                                                  "__module__": __name__})  # fmt: skip


def sensed(cls: type, name: str, doc: str) -> type:
    """A subclass of ``cls`` named ``name`` whose env reads the state of its in-loop law through the
    IMU-like sensor (:func:`quad_env.layers.with_sensor`, the sensor's defaults)."""
    from quad_env.layers import with_sensor

    def env_kwargs(self: Any) -> dict[str, Any]:
        return with_sensor(cls.env_kwargs(self), True)

    return type(f"{cls.__name__}_{name}", (cls,), {"env_kwargs": env_kwargs, "name": name, "__doc__": doc,
                                                  "__module__": __name__})  # fmt: skip


def tuned(cls: type, name: str, doc: str) -> type:
    """A subclass of ``cls`` named ``name`` whose defaults are the tuned setting of ``name`` for the
    vehicle it flies (``params``; read at construction; keyword arguments given override them).

    ``tuned_on`` (a vehicle name) takes another vehicle's setting instead: the design still assumes
    the model of ``params``, only its tuned parameters come from that vehicle's study (how the
    transfer table flies a setting on the airframe it was not tuned on).
    """

    def init(self: Any, *, tuned_on: str | None = None, **kwargs: Any) -> None:
        from baselines.base import design_params

        vehicle = tuned_on if tuned_on is not None else design_params(kwargs.get("params")).name
        cls.__init__(self, **{**tuned_kwargs(name, vehicle), **kwargs})
        self.tuned_on = vehicle

    return type(f"Tuned{cls.__name__}", (cls,), {"__init__": init, "name": name, "__doc__": doc,
                                                 "__module__": __name__, "tuned_setting": name})  # fmt: skip
