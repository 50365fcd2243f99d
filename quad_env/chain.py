"""Exact discrete-time models of the linearised plant (what the env must reproduce).

On the nominal model, with the exact law, x and y are quadruple integrators of v_x, v_y (held over
each agent step) and z is a double integrator of v_f, the commanded v_z through the layer's
critically damped filter (or of v_z itself when it is held). These functions propagate those
chains exactly over agent steps; tests and ``scripts/measure_exactness.py`` compare the simulation
with them, and the agent-rate analytic controller's designed closed loop is predicted with them.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm


def chain_matrices(order: int, T: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) with s_{k+1} = A s_k + b v for an ``order``-fold integrator held over T.

    The state is (y, y', ..., y^(order-1)); exact zero-order-hold discretisation.
    """
    A = np.zeros((order, order))
    b = np.zeros(order)
    for i in range(order):
        for j in range(i, order):
            A[i, j] = T ** (j - i) / math.factorial(j - i)
        b[i] = T ** (order - i) / math.factorial(order - i)
    return A, b


def z_filter_matrices(bandwidth: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) of the z channel with the v_z filter, state (z, z', v_f, v_f'), v_z held over T.

    z'' = v_f, v_f'' = w^2 (v_z - v_f) - 2 w v_f' (w = ``bandwidth``); exact discretisation.
    """
    w = bandwidth
    Ac = np.zeros((5, 5))
    Ac[0, 1] = Ac[1, 2] = Ac[2, 3] = 1.0
    Ac[3, 2], Ac[3, 3], Ac[3, 4] = -w * w, -2.0 * w, w * w
    E = expm(Ac * T)  # scipy's
    return E[:4, :4], E[:4, 4]


def predict_open_loop(
    p0: np.ndarray,
    v0: np.ndarray,
    actions: np.ndarray,
    T: float,
    vz_bandwidth: float = 0.0,
    a0: np.ndarray | None = None,
    j0: np.ndarray | None = None,
) -> np.ndarray:
    """Positions after each agent step for a sequence of held virtual inputs (world frame).

    Args:
        p0, v0: Start position and velocity.
        actions: (n, 3) virtual inputs (v_x, v_y, v_z) per agent step.
        T: Agent step.
        vz_bandwidth: The layer's v_z filter bandwidth w [rad/s] (0: v_z held, no filter).
        a0, j0: Start acceleration and jerk of x, y (default 0, at rest).

    Returns:
        (n + 1, 3) positions, row 0 = p0.
    """
    A, b = chain_matrices(4, T)
    sx = np.array([p0[0], v0[0], 0.0 if a0 is None else a0[0], 0.0 if j0 is None else j0[0]])
    sy = np.array([p0[1], v0[1], 0.0 if a0 is None else a0[1], 0.0 if j0 is None else j0[1]])
    if vz_bandwidth > 0:
        Az, bz = z_filter_matrices(vz_bandwidth, T)
    else:
        Az, bz = chain_matrices(2, T)
    sz = np.zeros(len(bz))
    sz[0], sz[1] = p0[2], v0[2]
    out = [np.array([sx[0], sy[0], sz[0]])]
    for vx, vy, vz in np.asarray(actions, dtype=float):
        sx = A @ sx + b * vx
        sy = A @ sy + b * vy
        sz = Az @ sz + bz * vz
        out.append(np.array([sx[0], sy[0], sz[0]]))
    return np.array(out)
