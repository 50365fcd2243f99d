"""Compiled per-physics-step plant effects: the wind, the aerodynamic force and rotor-lag switching.

One implementation for both stepping paths: :class:`quad_env.plant.Plant` calls these before
every physics step of a single env, the native loop of :class:`quad_env.vector.QuadVectorEnv`
calls the same functions between its ``mj_step`` calls, so both give the same numbers bit for bit
(``tests/test_vector.py``).

Array layouts (indices are the constants below):

* plant row ``row`` (one per env, filled at reset from the episode's
  :class:`~quad_env.plant.Effects`): whether an aerodynamic force is applied, the model's
  linear drag D (the plant gets +D w, the -D v part being the slide joints' damping), the
  quadratic drag coefficients c, the wind (kind, speed, unit direction, phase, Dryden
  intensities and time constants), the rotor lag (on/off, rise and fall time constants), and a
  sinusoidal wind's amplitude and angular frequency.
* wind state ``ws``: the Dryden gust (3, mean-wind frame: longitudinal, lateral, vertical) and
  the time of its last update.
* ``z``: three standard normals for a Dryden update (drawn by the caller from the env's seeded
  generator, only when :func:`needs_draw` says so, so both paths consume the same stream).
"""

from __future__ import annotations

import math

import numpy as np

from quad_env.kernel import inline, jit

(R_AERO, R_DX, R_DY, R_DZ, R_CX, R_CY, R_CZ, R_KIND, R_SPEED, R_DIRX, R_DIRY, R_DIRZ, R_PHASE, R_SIGU, R_SIGV,
 R_SIGW, R_TAUU, R_TAUV, R_TAUW, R_LAG, R_RISE, R_FALL, R_AMP, R_OMEGA) = range(24)  # fmt: skip
N_ROW = 24
N_WIND_STATE = 4  # gust (u, v, w), time of the last update
#: Wind kinds in the plant row (0: no wind).
WIND_KINDS = {"constant": 1.0, "sinusoidal": 2.0, "dryden": 3.0}
DRYDEN = 3.0
#: Dynamics parameters per actuator in MuJoCo's ``actuator_dynprm`` (mjNDYN); the vector env checks
#: its model against it before taking the compiled path.
N_DYNPRM = 10


@inline
def needs_draw(t, row, ws):
    """True when the wind at time t advances the Dryden gust (and so consumes three normals)."""
    return row[R_KIND] == DRYDEN and t - ws[3] > 0.0


@inline
def wind_velocity(t, row, ws, z, out):
    """Wind velocity at time t [m/s, world] into ``out``; a Dryden gust advances from its last
    update by exact discretisation of its first-order Gauss-Markov model with the normals ``z``."""
    kind, speed = row[R_KIND], row[R_SPEED]
    dx, dy, dz = row[R_DIRX], row[R_DIRY], row[R_DIRZ]
    if kind == 0.0:
        out[0] = out[1] = out[2] = 0.0
    elif kind == 1.0:
        out[0], out[1], out[2] = speed * dx, speed * dy, speed * dz
    elif kind == 2.0:
        s = speed + row[R_AMP] * math.sin(row[R_OMEGA] * t + row[R_PHASE])
        out[0], out[1], out[2] = s * dx, s * dy, s * dz
    else:
        dt = t - ws[3]
        if dt > 0.0:
            for k in range(3):
                a = math.exp(-dt / row[R_TAUU + k])
                ws[k] = a * ws[k] + row[R_SIGU + k] * math.sqrt(1.0 - a * a) * z[k]
            ws[3] = t
        gu, gv, gw = ws[0], ws[1], ws[2]
        # longitudinal along the mean wind, lateral = z x direction, vertical
        out[0] = speed * dx + gu * dx - gv * dy
        out[1] = speed * dy + gu * dy + gv * dx
        out[2] = speed * dz + gu * dz + gw


@inline
def aero_force(t, row, ws, z, qvel, force, wind):
    """Scenario force before a physics step: D w - c ||v - w|| (v - w) [N, world] into
    ``force[0:3]`` (``wind``: 3 scratch cells, left holding the wind)."""
    wind_velocity(t, row, ws, z, wind)
    rx, ry, rz = qvel[0] - wind[0], qvel[1] - wind[1], qvel[2] - wind[2]
    n = math.sqrt(rx * rx + ry * ry + rz * rz)
    force[0] = row[R_DX] * wind[0] - row[R_CX] * n * rx
    force[1] = row[R_DY] * wind[1] - row[R_CY] * n * ry
    force[2] = row[R_DZ] * wind[2] - row[R_CZ] * n * rz


@inline
def lag_switch(row, ctrl, act, dynprm, stride):
    """Rise or fall time constant per rotor from the sign of (command - thrust): ``dynprm[k *
    stride]`` is rotor k's first dynamics parameter (MuJoCo's ``actuator_dynprm`` row-major)."""
    for k in range(4):
        dynprm[k * stride] = row[R_RISE] if ctrl[k] > act[k] else row[R_FALL]


@jit
def wind_at(t, row, ws, z, out):
    """:func:`wind_velocity` as a Python-callable entry point."""
    wind_velocity(t, row, ws, z, out)


@jit
def before_substep(t, row, ws, z, qvel, force, wind, ctrl, act, dynprm):
    """What a single env's plant does before one physics step: the aerodynamic force (if any)
    and the rotor-lag switching (if any). ``dynprm``: the model's ``actuator_dynprm`` flattened."""
    if row[R_AERO] != 0.0:
        aero_force(t, row, ws, z, qvel, force, wind)
    if row[R_LAG] != 0.0:
        lag_switch(row, ctrl, act, dynprm, N_DYNPRM)


ZERO3 = np.zeros(3)
