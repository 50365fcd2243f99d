"""Experiments that verify the exact linearisation in simulation (used by tests and scripts).

:func:`aggressive_snap_sequence` makes a fixed, seeded sequence of piecewise-constant virtual
inputs that tilts the vehicle well beyond 20 degrees; :func:`open_loop_deviation` flies it and
compares the flight with the exact integrator-chain prediction of :mod:`quad_env.chain`.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from quad_env.chain import chain_matrices, predict_open_loop


def aggressive_snap_sequence(
    seed: int, n_steps: int, T: float, accel: float = 5.0, vz_std: float = 0.0, v_max: float = 100.0
) -> np.ndarray:
    """Seeded piecewise-constant (v_x, v_y, v_z) that swing x'', y'' with peak ``accel``.

    Per axis the target is x*(t) = (D/4)(1 - cos w t)^2, whose first four derivatives vanish at
    t = 0 (a start at rest), with peak acceleration w^2 D = ``accel`` and a seeded w in [2, 3]
    rad/s and sign. The inputs are computed open loop: the target's snap plus a pole-placement
    law (poles at -5 rad/s) on the *predicted* chain state, plus N(0, 5^2) noise. ``accel`` =
    5 m/s^2 tilts the thrust axis by about 27 degrees at the peaks; 2 s excursions stay within a
    metre. v_z is N(0, ``vz_std``^2) per step (0: z'' = 0 demanded throughout).
    """
    rng = np.random.default_rng(seed)
    A, b = chain_matrices(4, T)
    gains = np.array([625.0, 500.0, 150.0, 20.0])  # (s + 5)^4
    out = np.zeros((n_steps, 3))
    for axis in range(2):
        w = rng.uniform(2.0, 3.0)
        D = rng.choice([-1.0, 1.0]) * accel / w**2
        s = np.zeros(4)
        for k in range(n_steps):
            t = k * T
            # x* = D/4 (3/2 - 2 cos(w t) + 1/2 cos(2 w t)); d^n/dt^n cos(a t) = a^n cos(a t + n pi/2)
            tgt = [
                0.25 * D * ((1.5 if n == 0 else 0.0) - 2.0 * w**n * np.cos(w * t + n * np.pi / 2)
                            + 0.5 * (2.0 * w) ** n * np.cos(2.0 * w * t + n * np.pi / 2))
                for n in range(5)
            ]  # fmt: skip
            v = tgt[4] + float(gains @ (np.array(tgt[:4]) - s)) + rng.normal(0.0, 5.0)
            v = float(np.clip(v, -v_max, v_max))
            out[k, axis] = v
            s = A @ s + b * v
    if vz_std > 0:
        out[:, 2] = rng.normal(0.0, vz_std, n_steps)
    return out


@dataclass(frozen=True)
class Deviation:
    """Result of :func:`open_loop_deviation`."""

    xy_relative: float  # max |p_xy - p_xy_pred| / max |p_xy_pred - p_xy_0|
    xy_absolute: float  # max |p_xy - p_xy_pred| [m]
    z_absolute: float  # max |z - z_pred| [m]
    max_tilt_deg: float
    displacement: float  # max |p_xy_pred - p_xy_0| [m]


def open_loop_deviation(env: gym.Env, actions: np.ndarray, seed: int = 0) -> Deviation:
    """Fly ``actions`` from ``env.reset(seed)`` and compare with the integrator-chain prediction.

    The env must use the linearized layer and ``reset_noise_scale=0`` (start at rest).
    """
    base = env.unwrapped
    _, info = env.reset(seed=seed)
    p0, v0 = info["position"], info["velocity"]
    positions, tilt = [p0], 0.0
    for a in actions:
        _, _, terminated, truncated, info = env.step(a.astype(np.float32))
        positions.append(info["position"])
        tilt = max(tilt, info["tilt"])
        if terminated or truncated:
            raise RuntimeError(f"episode ended early: {info['termination_reason']}")
    sim = np.array(positions)
    # The env sees float32 actions: predict with exactly those values.
    a32 = np.asarray(actions, dtype=np.float32).astype(np.float64)
    pred = predict_open_loop(p0, v0, a32, base.ctrl_dt, base.layer.vz_bandwidth)
    err = np.abs(sim - pred)
    disp = float(np.max(np.abs(pred[:, :2] - p0[:2])))
    return Deviation(
        xy_relative=float(err[:, :2].max() / disp),
        xy_absolute=float(err[:, :2].max()),
        z_absolute=float(err[:, 2].max()),
        max_tilt_deg=float(np.degrees(tilt)),
        displacement=disp,
    )
