"""One axis of the Kalman designs' model (``baselines.kalman``): its exact discretisation over the
agent step, the steady-state filter, the time-varying gains from an episode's start, and the
accuracy a fixed gain reaches -- the linear-algebra half, free of the controller."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: The measured columns per axis and their noise std (``quad_env.scenarios.NOISE_BY_BLOCK``).
BLOCKS = ("e_p", "e_v", "e_a", "e_j")
N_STATE, N_INPUT = 6, 5  # (e_p, e_v, e_a, e_j, b, g); (v, a_ref, j_ref, s_ref, ds_ref)
#: The bias-rate state's index (with ``rate``: state 6, b' = r).
RATE = 6


def noise_std() -> np.ndarray:
    """The env's noise std of (e_p, e_v, e_a, e_j), one axis."""
    from quad_env.scenarios import NOISE_BY_BLOCK

    return np.array([NOISE_BY_BLOCK[b] for b in BLOCKS])


@dataclass(frozen=True)
class AxisModel:
    """One axis' discrete model: s' = Phi s + Gamma u, y = H s + n; Q the process noise per step."""

    Phi: np.ndarray
    Gamma: np.ndarray
    Q: np.ndarray
    H: np.ndarray


def axis_model(T: float, vertical: bool, delta: float, bandwidth: float, tau_g: float, sigma_g: float, q_b: float,
               q_a: float, q_j: float, q_r: float | None = None) -> AxisModel:  # fmt: skip
    """The exact discretisation of one axis (module docstring) over the agent step ``T``; with
    ``q_r`` the bias has a rate state r (b' = r + w_b, r' = w_r, E[w_r^2] = q_r): state 6."""
    from scipy.linalg import expm

    n, m = N_STATE + (q_r is not None), N_INPUT
    A = np.zeros((n + m, n + m))  # the plant and its known inputs: v held, a_ref' = j_ref, ..., ds' = 0
    A[0, 1] = A[1, 2] = A[2, 3] = 1.0
    A[1, 4] = A[1, 5] = 1.0
    A[5, 5] = -1.0 / tau_g
    if q_r is not None:
        A[4, RATE] = 1.0
    v, a_r, j_r, s_r, ds = range(n, n + m)
    A[a_r, j_r] = A[j_r, s_r] = A[s_r, ds] = 1.0
    if vertical:
        w = bandwidth
        A[3, 2], A[3, 3] = -w * w, -2.0 * w
        A[3, v], A[3, a_r], A[3, j_r], A[3, s_r] = w * w, -w * w, -2.0 * w, -1.0
    else:
        A[2, 4] = A[2, 5] = -delta
        A[3, 4] = A[3, 5] = delta * delta
        A[3, v], A[3, s_r] = 1.0, -1.0
    E = expm(A * T)
    Ac = A[:n, :n]
    Qc = np.diag([0.0, 0.0, q_a, q_j, q_b, 2.0 * sigma_g**2 / tau_g, *(() if q_r is None else (q_r,))])
    F = expm(np.block([[-Ac, Qc], [np.zeros((n, n)), Ac.T]]) * T)  # Van Loan
    Phi = E[:n, :n]
    Q = Phi @ F[:n, n:]
    H = np.zeros((4, n))
    H[:, :4] = np.eye(4)
    return AxisModel(Phi, E[:n, n:], 0.5 * (Q + Q.T), H)


def steady_state(model: AxisModel, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K, P_prior, S): the steady-state gain, a-priori covariance and innovation covariance."""
    from scipy.linalg import solve_discrete_are

    P = solve_discrete_are(model.Phi.T, model.H.T, model.Q, R)
    S = model.H @ P @ model.H.T + R
    K = P @ model.H.T @ np.linalg.inv(S)
    return K, P, S


def start_gains(
    models: Sequence[AxisModel], R: np.ndarray, P0: np.ndarray, tol: float = 1e-3, max_steps: int = 500
) -> tuple[np.ndarray, np.ndarray]:
    """The time-varying gains K_k and innovation covariances S_k (k = 1, 2, ...) of filters started
    at the a-posteriori covariances ``P0`` (B, n, n) for the ``models`` (B,) and noise ``R`` (B, 4,
    4): the Riccati recursion P_k^- = Phi P_{k-1} Phi^T + Q, S_k = H P_k^- H^T + R, K_k = P_k^- H^T
    S_k^-1, P_k = (I - K_k H) P_k^-, each filter's up to the first step whose gain is within ``tol``
    (relative, max norm) of its steady state's, which follows from there. Returns (K (B, L, n, 4),
    S (B, L, 4, 4)), the last entry the steady state for every filter (``max_steps`` = 0: it alone).
    The covariance depends on the step count alone (the model is linear and time invariant), so
    one table serves every episode and batch row."""
    steady = [steady_state(m, r) for m, r in zip(models, R, strict=True)]
    K_ss, S_ss = np.array([k for k, _, _ in steady]), np.array([S for _, _, S in steady])
    Phi, Q, H = np.array([m.Phi for m in models]), np.array([m.Q for m in models]), models[0].H
    scale = np.abs(K_ss).max(axis=(1, 2))
    P, done, gains, innov = np.array(P0, dtype=float), np.zeros(len(models), dtype=bool), [], []
    for _ in range(max_steps):
        P_prior = Phi @ P @ Phi.swapaxes(1, 2) + Q
        S = H @ P_prior @ H.T + R
        K = P_prior @ H.T @ np.linalg.inv(S)
        done |= np.abs(K - K_ss).max(axis=(1, 2)) <= tol * scale
        if done.all():
            break
        gains.append(np.where(done[:, None, None], K_ss, K))
        innov.append(np.where(done[:, None, None], S_ss, S))
        IKH = np.eye(K.shape[1]) - K @ H
        P = IKH @ P_prior @ IKH.swapaxes(1, 2) + K @ R @ K.swapaxes(1, 2)  # Joseph form: symmetric
    return np.stack([*gains, K_ss], axis=1), np.stack([*innov, S_ss], axis=1)


def actual_covariance(model: AxisModel, K: np.ndarray, Q_true: np.ndarray, R_true: np.ndarray) -> np.ndarray:
    """The a-posteriori error covariance the fixed gain ``K`` reaches when the true process noise is
    ``Q_true`` and the true measurement noise ``R_true`` (a mismatched filter's real accuracy):
    P = (I - K H)(Phi P Phi^T + Q)(I - K H)^T + K R K^T, a discrete Lyapunov equation."""
    from scipy.linalg import solve_discrete_lyapunov

    IKH = np.eye(len(K)) - K @ model.H
    A = IKH @ model.Phi
    return solve_discrete_lyapunov(A, IKH @ Q_true @ IKH.T + K @ R_true @ K.T)
