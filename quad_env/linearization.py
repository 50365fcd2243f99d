"""Exact input-output linearisation of the translational dynamics [Buhl2011] -- reference form.

Pure NumPy, no MuJoCo: everything here lives in the paper's frames (inertial NED, body FRD,
vector-first quaternions with q4 >= 0). :mod:`quad_env.frames` converts from MuJoCo. The compiled
law in :mod:`quad_env.kernel` is an expanded scalar transcription of this module, held equal to it
by ``tests/test_math.py`` (``test_kernel_equals_reference``).

Model (25)-(26), with gamma = 2 q_x^2 + 2 q_y^2 - 1 (= -cos tilt) and a = (-2 q_y q_p, 2 q_x q_p)::

    m x''   = -d_x x' + a_1 S            m z'' = -d_z z' + m g + gamma S
    m y''   = -d_y y' + a_2 S            (q_x'', q_y'') = u

Stage 1 (eq. 29, errata: d_z z' not d_z z''):  S = (m v_z - m g + d_z z') / gamma  =>  z'' = v_z.
Stage 2: differentiating twice more, m (x'''', y'''') = c + B u with B = 2 S W (eq. 38); solving
the 2x2 system for u gives x'''' = v_x, y'''' = v_y. Instead of transcribing the printed (38) (which
carries OCR errors, see ERRATA.md) we assemble c and B from the derivatives of a, S and q_p:

    m x'''  = -D x'' + a' S + a S'
    m x'''' = -D x''' + a'' S + 2 a' S' + a S''
    S'  = (d_z z'' + m v_z' - gamma' S) / gamma                                    (37, first)
    S'' = (d_z z''' + m v_z'' - gamma'' S - 2 gamma' S') / gamma                   (37, errata)
    gamma' = 4 (q_x q_x' + q_y q_y'),  gamma'' = 4 (q_x'^2 + q_y'^2) + 4 (q_x u_x + q_y u_y)
    q_p'  = -(q_x q_x' + q_y q_y') / q_p                                           (36)
    q_p'' = -(q_x'^2 + q_y'^2 + q_p'^2) / q_p - (q_x u_x + q_y u_y) / q_p          (36, errata)

u is affine in (q_x'', q_y''): every term above is split into its u-free part and its u-linear part.
u then becomes body angular acceleration through (19)-(22) (with the factor 1/2 of the errata in
(21)) and torque through Euler's equation (23). Yaw (the paper leaves w_z' open): with the twist
angle phi = 2 atan2(q_z, q_w) of the split (12) and phi' = w_z - w~_z, we choose w_z' so that
phi'' = v_phi exactly, v_phi coming from a separate PD law (:func:`yaw_law`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quad_env.params import QuadParams


@dataclass(frozen=True)
class PaperState:
    """Rigid-body state in the paper's frames.

    Attributes:
        position: Centre of mass in NED [m].
        velocity: Velocity in NED [m/s].
        quaternion: Attitude (q1, q2, q3, q4), vector first, q4 >= 0; body FRD -> NED.
        rates: Body angular velocity (w_x, w_y, w_z) in FRD [rad/s].
    """

    position: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray
    rates: np.ndarray


@dataclass(frozen=True)
class Split:
    """Thrust-axis/twist split q = q_xy o q_z (eqs. 12-16) and its rates (17)-(20)."""

    qx: float
    qy: float
    qp: float
    qz: float
    qw: float
    qx_dot: float
    qy_dot: float
    omega_tilde: np.ndarray  # rate of the intermediate frame (w~_x, w~_y, w~_z), eq. (18), (20)

    @property
    def gamma(self) -> float:
        """gamma = 2 q_x^2 + 2 q_y^2 - 1 = -cos(tilt of the thrust axis)."""
        return 2.0 * self.qx**2 + 2.0 * self.qy**2 - 1.0

    @property
    def qp_dot(self) -> float:
        """q_p' from (36)."""
        return -(self.qx * self.qx_dot + self.qy * self.qy_dot) / self.qp

    @property
    def phi(self) -> float:
        """Twist angle phi of the body about the thrust axis, phi = 2 arcsin q_z (Sect. 3)."""
        return 2.0 * np.arctan2(self.qz, self.qw)


@dataclass(frozen=True)
class LawOutput:
    """Result of :func:`linearizing_law` (paper frames, SI units)."""

    thrust: float  # S [N]
    thrust_rate: float  # S' [N/s]
    u: np.ndarray  # (q_x'', q_y'') [1/s^2]
    angular_acceleration: np.ndarray  # body w' (FRD) [rad/s^2]
    torque: np.ndarray  # body M (FRD) [N m]
    acceleration: np.ndarray  # x'' (NED) under this S [m/s^2]
    jerk: np.ndarray  # x''' (NED) under this S, S' [m/s^3]
    split: Split


def split_quaternion(q: np.ndarray) -> tuple[float, float, float, float, float]:
    """Split q = q_xy o q_z with q_xy = (q_x, q_y, 0, q_p), q_z = (0, 0, q_z, q_w) (eqs. 12-16).

    Multiplying out (8) gives q1 = q_w q_x + q_z q_y, q2 = q_w q_y - q_z q_x, q3 = q_p q_z,
    q4 = q_p q_w, which inverts in closed form. Undefined at q_p = 0 (upside down).

    Returns:
        (q_x, q_y, q_p, q_z, q_w) with q_p >= 0 and q_w >= 0 for q4 >= 0.
    """
    q1, q2, q3, q4 = (float(c) for c in q)
    qp = np.hypot(q3, q4)
    if qp == 0.0:
        raise ValueError("thrust axis points straight down (q_p = 0): the split (12) is undefined")
    qz, qw = q3 / qp, q4 / qp
    qx = qw * q1 - qz * q2
    qy = qz * q1 + qw * q2
    return qx, qy, qp, qz, qw


def compose_quaternion(qx: float, qy: float, qz: float) -> np.ndarray:
    """Inverse of :func:`split_quaternion`: q = q_xy o q_z with q_p, q_w from (14), (16)."""
    qp = np.sqrt(1.0 - qx**2 - qy**2)
    qw = np.sqrt(1.0 - qz**2)
    return np.array([qw * qx + qz * qy, qw * qy - qz * qx, qp * qz, qp * qw])


def rotation_phi(phi: float) -> np.ndarray:
    """R_phi of (20): body (w_x, w_y) -> intermediate-frame (w~_x, w~_y)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def thrust_axis_rates(state: PaperState) -> Split:
    """q_xy and its rates from the body rates: (18), (19), (20)."""
    qx, qy, qp, qz, qw = split_quaternion(state.quaternion)
    # cos(phi), sin(phi) of the twist phi = 2 arcsin(q_z), q_w >= 0
    c, s = qw * qw - qz * qz, 2.0 * qz * qw
    w = np.asarray(state.rates, dtype=float)
    wt_xy = np.array([[c, -s], [s, c]]) @ w[:2]  # (20)
    wt_z = (qy * wt_xy[0] - qx * wt_xy[1]) / qp  # (18)
    Z = np.array([[1.0 - qx * qx, -qx * qy], [-qx * qy, 1.0 - qy * qy]])
    qdot = 0.5 / qp * Z @ wt_xy  # (19)
    return Split(qx, qy, qp, qz, qw, float(qdot[0]), float(qdot[1]), np.array([*wt_xy, wt_z]))


def thrust_direction_coefficients(sp: Split) -> np.ndarray:
    """a = (-2 q_y q_p, 2 q_x q_p): horizontal force per unit thrust, from R(q_xy) in (27)."""
    return np.array([-2.0 * sp.qy * sp.qp, 2.0 * sp.qx * sp.qp])


def thrust_law(state: PaperState, sp: Split, v_z: float, p: QuadParams) -> float:
    """Stage 1, eq. (29) with the errata (d_z z', not d_z z''): S such that z'' = v_z (NED)."""
    return (p.mass * v_z - p.mass * p.gravity + p.drag[2] * state.velocity[2]) / sp.gamma


def translational_acceleration(state: PaperState, sp: Split, thrust: float, p: QuadParams) -> np.ndarray:
    """x'' of model (25)/(27) in NED for the thrust S."""
    D = np.asarray(p.drag)
    force = np.array([*(thrust_direction_coefficients(sp) * thrust), sp.gamma * thrust])
    return (-D * state.velocity + np.array([0.0, 0.0, p.mass * p.gravity]) + force) / p.mass


def translational_jerk(
    sp: Split, acceleration: np.ndarray, thrust: float, thrust_rate: float, p: QuadParams
) -> np.ndarray:
    """x''' in NED: time derivative of (27) for given S, S'."""
    D = np.asarray(p.drag)
    a = thrust_direction_coefficients(sp)
    a_dot = np.array([-2.0 * (sp.qy_dot * sp.qp + sp.qy * sp.qp_dot), 2.0 * (sp.qx_dot * sp.qp + sp.qx * sp.qp_dot)])
    gamma_dot = 4.0 * (sp.qx * sp.qx_dot + sp.qy * sp.qy_dot)
    force_dot = np.array([*(a_dot * thrust + a * thrust_rate), gamma_dot * thrust + sp.gamma * thrust_rate])
    return (-D * acceleration + force_dot) / p.mass


def yaw_law(phi: float, phi_dot: float, phi_ref: float, gains: tuple[float, float]) -> float:
    """PD law on the twist angle: phi'' = v_phi = -k_p wrap(phi - phi_ref) - k_d phi'."""
    k_p, k_d = gains
    err = (phi - phi_ref + np.pi) % (2.0 * np.pi) - np.pi
    return -k_p * err - k_d * phi_dot


def linearizing_law(
    state: PaperState,
    v: np.ndarray,
    p: QuadParams,
    v_z_dot: float = 0.0,
    v_z_ddot: float = 0.0,
    v_phi: float = 0.0,
) -> LawOutput:
    """The full law: virtual inputs (v_x, v_y, v_z) in NED -> thrust S and body torque M (FRD).

    Args:
        state: Current state (paper frames).
        v: (v_x, v_y, v_z) = (x'''', y'''', z'') demanded, NED [m/s^4, m/s^4, m/s^2].
        p: Model parameters the law assumes.
        v_z_dot: dv_z/dt (enters S' and so x''''); zero for a v_z held constant.
        v_z_ddot: d^2 v_z/dt^2 (enters S'').
        v_phi: Demanded twist acceleration phi'' [rad/s^2].

    Returns:
        LawOutput with S, u, w', M and the flat-output derivatives x'', x'''.
    """
    m = p.mass
    D = np.asarray(p.drag)
    sp = thrust_axis_rates(state)
    qx, qy, qp, qxd, qyd = sp.qx, sp.qy, sp.qp, sp.qx_dot, sp.qy_dot
    gamma = sp.gamma
    qpd = sp.qp_dot

    # Stage 1: thrust and its derivatives (u-free parts and u-coefficients).
    S = thrust_law(state, sp, v[2], p)
    acc = translational_acceleration(state, sp, S, p)  # acc[2] == v_z
    gamma_dot = 4.0 * (qx * qxd + qy * qyd)
    S_dot = (D[2] * acc[2] + m * v_z_dot - gamma_dot * S) / gamma
    jerk = translational_jerk(sp, acc, S, S_dot, p)  # jerk[2] == v_z_dot
    # gamma'' = g0 + g_u . u ; S'' = s0 + s_u . u
    g0 = 4.0 * (qxd * qxd + qyd * qyd)
    g_u = 4.0 * np.array([qx, qy])
    s0 = (D[2] * jerk[2] + m * v_z_ddot - g0 * S - 2.0 * gamma_dot * S_dot) / gamma
    s_u = -g_u * S / gamma

    # Thrust-direction coefficients a, a', a'' = a0 + A u.
    a = thrust_direction_coefficients(sp)
    a_dot = np.array([-2.0 * (qyd * qp + qy * qpd), 2.0 * (qxd * qp + qx * qpd)])
    qpdd0 = -(qxd * qxd + qyd * qyd + qpd * qpd) / qp  # q_p'' = qpdd0 + qpdd_u . u
    qpdd_u = -np.array([qx, qy]) / qp
    a_dd0 = np.array([-2.0 * (2.0 * qyd * qpd + qy * qpdd0), 2.0 * (2.0 * qxd * qpd + qx * qpdd0)])
    A = np.array(
        [
            [-2.0 * qy * qpdd_u[0], -2.0 * (qp + qy * qpdd_u[1])],
            [2.0 * (qp + qx * qpdd_u[0]), 2.0 * qx * qpdd_u[1]],
        ]
    )

    # m x'''' = c + B u  (B = 2 S W of eq. 38).
    c = -D[:2] * jerk[:2] + a_dd0 * S + 2.0 * a_dot * S_dot + a * s0
    B = S * A + np.outer(a, s_u)
    u = np.linalg.solve(B, m * np.asarray(v[:2], dtype=float) - c)

    # u -> body angular acceleration, (21) (with the errata's 1/2) and (22).
    wt = sp.omega_tilde
    Z = np.array([[1.0 - qx * qx, -qx * qy], [-qx * qy, 1.0 - qy * qy]])
    Z_dot = np.array([[-2.0 * qx * qxd, -(qxd * qy + qx * qyd)], [-(qxd * qy + qx * qyd), -2.0 * qy * qyd]])
    free = 0.5 * (-qpd / qp**2 * Z + Z_dot / qp) @ wt[:2]
    wt_dot_xy = np.linalg.solve(0.5 / qp * Z, u - free)  # (21) solved for w~'
    phi = sp.phi
    w = np.asarray(state.rates, dtype=float)
    phi_dot = w[2] - wt[2]
    Rphi = rotation_phi(phi)
    dRphi = np.array([[-np.sin(phi), -np.cos(phi)], [np.cos(phi), -np.sin(phi)]])
    w_dot_xy = Rphi.T @ (wt_dot_xy - phi_dot * dRphi @ w[:2])  # (22) solved for w'
    # Yaw: w_z' = phi'' + d/dt w~_z with w~_z = (q_y w~_x - q_x w~_y) / q_p from (18).
    wt_z_dot = (qyd * wt[0] + qy * wt_dot_xy[0] - qxd * wt[1] - qx * wt_dot_xy[1] - wt[2] * qpd) / qp
    w_dot = np.array([w_dot_xy[0], w_dot_xy[1], v_phi + wt_z_dot])
    J = np.asarray(p.inertia)
    M = J * w_dot + np.cross(w, J * w)  # (23)
    return LawOutput(S, S_dot, u, w_dot, M, acc, jerk, sp)


def flat_state(
    position: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    jerk: np.ndarray,
    phi: float,
    p: QuadParams,
    phi_dot: float = 0.0,
) -> tuple[PaperState, float, float]:
    """The state whose flat outputs are the given ones: the inverse of the law's flat-output map.

    Position and velocity are the flat outputs themselves. The model (27) needs the force
    S n = m x'' + D x' - m g e_3 (NED) along the thrust direction n = (a_1, a_2, gamma), a unit
    vector: S = |S n|, and q_xy follows from gamma = 2 (q_x^2 + q_y^2) - 1 and
    a = (-2 q_y q_p, 2 q_x q_p). Differentiating, (S n)' = m x''' + D x'' gives S' = n . (S n)'
    and n' = ((S n)' - S' n) / S, hence (q_x', q_y') from a' (with q_p' of (36)), the
    intermediate-frame rates from (19) and (18), and the body rates from (20) with the twist angle
    phi and its rate phi' = w_z - w~_z.

    Args:
        position: Flat output x in NED [m].
        velocity: x' [m/s].
        acceleration: x'' [m/s^2].
        jerk: x''' [m/s^3].
        phi: Twist angle of the body about the thrust axis [rad] (world yaw psi = -phi).
        p: The model's parameters.
        phi_dot: Twist rate [rad/s].

    Returns:
        (state, S, S'): the state in the paper's frames and the thrust and thrust rate it needs.

    Raises:
        ValueError: Where the required force does not point up (thrust axis at or beyond
            horizontal, or zero thrust: the law's singular set).
    """
    m, D = p.mass, np.asarray(p.drag, dtype=float)
    force = m * np.asarray(acceleration, float) + D * np.asarray(velocity, float) - np.array([0.0, 0.0, m * p.gravity])
    S = float(np.linalg.norm(force))
    if not (S > 0.0 and force[2] / S < 0.0):
        raise ValueError(f"the flat outputs need a thrust axis at or beyond horizontal (force {force} N, NED)")
    n = force / S
    r = 0.5 * (1.0 + n[2])  # q_x^2 + q_y^2
    qp = float(np.sqrt(1.0 - r))
    qx, qy = n[1] / (2.0 * qp), -n[0] / (2.0 * qp)
    force_dot = m * np.asarray(jerk, float) + D * np.asarray(acceleration, float)
    S_dot = float(n @ force_dot)
    n_dot = (force_dot - S_dot * n) / S
    # a_1' = -2 (q_y' q_p + q_y q_p'), a_2' = 2 (q_x' q_p + q_x q_p'), q_p' = -(q_x q_x' + q_y q_y') / q_p
    M = np.array([[2.0 * qy * qx / qp, -2.0 * qp + 2.0 * qy * qy / qp],
                  [2.0 * qp - 2.0 * qx * qx / qp, -2.0 * qx * qy / qp]])  # fmt: skip
    q_dot = np.linalg.solve(M, n_dot[:2])
    Z = np.array([[1.0 - qx * qx, -qx * qy], [-qx * qy, 1.0 - qy * qy]])
    wt_xy = np.linalg.solve(0.5 / qp * Z, q_dot)  # (19) solved for w~_xy
    wt_z = (qy * wt_xy[0] - qx * wt_xy[1]) / qp  # (18)
    qz, qw = float(np.sin(0.5 * phi)), float(np.cos(0.5 * phi))
    c, s = qw * qw - qz * qz, 2.0 * qz * qw
    w_xy = np.array([[c, s], [-s, c]]) @ wt_xy  # (20) inverted (R_phi is a rotation)
    rates = np.array([w_xy[0], w_xy[1], phi_dot + wt_z])
    state = PaperState(np.asarray(position, float), np.asarray(velocity, float), compose_quaternion(qx, qy, qz), rates)
    return state, S, S_dot


def rotor_thrusts(thrust: float, torque: np.ndarray, p: QuadParams) -> np.ndarray:
    """Mixer inverse of (2)-(5): (S, M_FRD) -> (F_1, ..., F_4), unsaturated."""
    return p.mixer_inverse @ np.array([thrust, *torque])
