"""The one place where MuJoCo's conventions meet the paper's.

MuJoCo world: x forward, y left, z up (ENU-like "FLU"); body frame FLU; quaternions scalar first
``(w, x, y, z)``; ball-joint ``qvel`` is the body angular velocity in body coordinates.

Paper [Buhl2011]: inertial NED, body FRD; quaternions vector first ``(q1, q2, q3, q4)`` with the
scalar ``q4 >= 0`` (Sect. 2.2); Hamilton product (8); R(q) of (11) maps body to inertial.

Both frames are related by the same proper rotation ``T = diag(1, -1, -1)`` (half a turn about x),
for world<->NED and for body FLU<->FRD alike. Hence a vector maps by ``T v``, a rotation matrix by
``T R T`` and a unit quaternion by rotating its vector part: ``(w, x, y, z) -> (x, -y, -z, w)``.

The scalar functions (``*_s``) take and return plain floats so that the compiled law
(:mod:`quad_env.kernel`) jit-compiles exactly these definitions; the array functions are the
convenient form for users and tests.
"""

from __future__ import annotations

import math

import numpy as np

#: The proper rotation relating MuJoCo's world/body frames to the paper's NED/FRD frames.
T = np.diag([1.0, -1.0, -1.0])


def vec_s(x: float, y: float, z: float) -> tuple[float, float, float]:
    """World (FLU) vector -> NED (FRD) vector, and back (T is its own inverse)."""
    return x, -y, -z


def quat_mj_to_paper_s(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """MuJoCo body quaternion (w, x, y, z) -> paper quaternion (q1, q2, q3, q4), q4 >= 0."""
    q1, q2, q3, q4 = x, -y, -z, w
    if q4 < 0.0:  # q and -q are the same attitude; the paper fixes q4 >= 0
        return -q1, -q2, -q3, -q4
    return q1, q2, q3, q4


def quat_paper_to_mj_s(q1: float, q2: float, q3: float, q4: float) -> tuple[float, float, float, float]:
    """Paper quaternion (q1, q2, q3, q4) -> MuJoCo quaternion (w, x, y, z)."""
    return q4, q1, -q2, -q3


def vec_world_to_ned(v: np.ndarray) -> np.ndarray:
    """World/FLU vector(s) (..., 3) -> NED/FRD."""
    return np.asarray(v, dtype=float) * np.array([1.0, -1.0, -1.0])


vec_ned_to_world = vec_world_to_ned  # T = T^-1


def quat_mj_to_paper(q_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) -> paper quaternion (q1, q2, q3, q4) with q4 >= 0."""
    return np.array(quat_mj_to_paper_s(*(float(c) for c in q_wxyz)))


def quat_paper_to_mj(q: np.ndarray) -> np.ndarray:
    """Paper quaternion (q1, q2, q3, q4) -> MuJoCo quaternion (w, x, y, z)."""
    return np.array(quat_paper_to_mj_s(*(float(c) for c in q)))


def rotation_paper(q: np.ndarray) -> np.ndarray:
    """R(q) of paper eq. (11): body (FRD) -> inertial (NED), q vector first."""
    q1, q2, q3, q4 = q
    return np.array(
        [
            [q4**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 - q3 * q4), 2 * (q1 * q3 + q2 * q4)],
            [2 * (q1 * q2 + q3 * q4), q4**2 - q1**2 + q2**2 - q3**2, 2 * (q2 * q3 - q1 * q4)],
            [2 * (q1 * q3 - q2 * q4), 2 * (q2 * q3 + q1 * q4), q4**2 - q1**2 - q2**2 + q3**2],
        ]
    )


def quat_multiply_paper(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Hamilton product q o p of paper eq. (8), vector-first quaternions."""
    q1, q2, q3, q4 = q
    Q = np.array(
        [
            [q4, -q3, q2, q1],
            [q3, q4, -q1, q2],
            [-q2, q1, q4, q3],
            [-q1, -q2, -q3, q4],
        ]
    )
    return Q @ np.asarray(p, dtype=float)


def paper_state_to_world(
    position: np.ndarray, velocity: np.ndarray, quaternion: np.ndarray, rates: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A state in the paper's frames (NED position and velocity, vector-first quaternion, FRD
    body rates) as MuJoCo's: world position and velocity, (w, x, y, z) quaternion, FLU body rates."""
    return (vec_ned_to_world(position), vec_ned_to_world(velocity), quat_paper_to_mj(quaternion),
            vec_ned_to_world(rates))  # fmt: skip


def quat_multiply_mj(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of MuJoCo quaternions (w, x, y, z): rotation b, then a."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])  # fmt: skip


def quat_from_rpy_mj(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll), world frame."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def rotations_mj(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3), body -> world, from MuJoCo quaternions (n, 4) = (w, x, y, z)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )
