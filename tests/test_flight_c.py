"""The flight code in C: compiles without a warning and is the Python kernel's law in float32."""

from __future__ import annotations

import shutil

import gymnasium as gym
import numpy as np
import pytest

import quad_env  # noqa: F401
from baselines import LinearErrorController
from quad_env import frames as F
from quad_env import kernel as K
from quad_env import linearization as L
from quad_env.flight import DIAG_ROWS, CompiledLaw, c_float, compile_library, export, run_program
from quad_env.params import VEHICLES

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs the system C compiler (cc)")

#: docs/performance.md "Flight code in C": the float32 C law's rotor thrusts within 5e-7 of the rotor's
#: thrust limit of the float64 kernel's, on recorded trajectories and at random states of both
#: vehicles (measured: 4.1e-7 and 4.3e-7 at worst, the Crazyflie's).
TOL = 5e-7
#: ... and its other outputs (S, S', gamma, q_p, the flat outputs, yaw and its rate, v_z and its rate)
#: within 1e-5 of 1 + |value| (measured: 4.0e-6, the jerk), the saturation flag exactly.
DIAG_TOL = 1e-5


@pytest.fixture(scope="module", params=sorted(VEHICLES))
def compiled(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"flight_{request.param}")
    export(out, request.param)
    return request.param, CompiledLaw(compile_library(out)), out


def random_state(rng: np.random.Generator, max_tilt: float) -> L.PaperState:
    """A state tilted up to ``max_tilt`` [rad] about a random axis, with unit-normal rates."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(0.0, max_tilt)
    q = np.array([*(axis * np.sin(angle / 2)), np.cos(angle / 2)])
    return L.PaperState(rng.normal(size=3), rng.normal(size=3), q, rng.normal(size=3))


def _trajectory(vehicle: str, scenario: str):
    """(t, qpos, qvel, cmd) at every agent step of one figure-8 episode flown by the paper's law."""
    env = gym.make("quad_env/Track-v2", vehicle=vehicle, scenario=scenario)
    ctrl = LinearErrorController()
    obs, _ = env.reset(seed=3)
    u = env.unwrapped
    for _ in range(500):
        obs, _, term, trunc, _ = env.step(ctrl.predict(obs)[0])
        ph = u.physics
        yield ph.data.time, ph.qpos.copy(), ph.qvel.copy(), u.layer.cmd.copy(), u.layer.ctx.prm
        if term or trunc:
            break
    env.close()


@pytest.mark.parametrize("scenario", ["nominal", "wind_dryden_8.5"])
def test_c_law_is_the_kernel_on_recorded_trajectories(compiled, scenario):
    vehicle, law, _ = compiled
    worst, n = 0.0, 0
    for t, qpos, qvel, cmd, prm in _trajectory(vehicle, scenario):
        ref, diag = np.zeros(4), np.zeros(K.N_DIAG)
        K.law(t, qpos, qvel, cmd, prm, ref, diag)
        reason, rotor, _ = law.law(t, qpos, qvel, cmd, prm)
        assert reason == diag[K.D_REASON]
        worst = max(worst, float(np.abs(rotor - ref).max() / prm[K.P_FMAX]))
        n += 1
    assert n == 500  # the whole episode flown
    assert worst <= TOL


def test_c_law_is_the_kernel_at_random_states_and_flags_the_same_singular_states(compiled):
    vehicle, law, _ = compiled
    env = gym.make("quad_env/Hover-v1", vehicle=vehicle)
    prm = env.unwrapped.layer.ctx.prm
    env.close()
    rng = np.random.default_rng(11)
    worst, worst_diag, saturated, reasons = 0.0, 0.0, 0, set()
    for i in range(400):
        st = random_state(rng, max_tilt=1.2 if i % 4 else 1.6)  # a quarter beyond the envelope
        qpos = np.array([*F.vec_ned_to_world(st.position), *F.quat_paper_to_mj(st.quaternion)])
        qvel = np.array([*F.vec_ned_to_world(st.velocity), *F.vec_ned_to_world(st.rates)])
        cmd = np.zeros(K.N_CMD)
        cmd[[K.C_VX, K.C_VY, K.C_VZ1]] = rng.normal(size=3) * [5, 5, 2]
        cmd[[K.C_WF, K.C_VZ0, K.C_VZD0, K.C_YAW]] = 20.0, rng.normal(), 10 * rng.normal(), rng.normal()
        t = rng.uniform(0, 0.02)
        ref, diag = np.zeros(4), np.zeros(K.N_DIAG)
        K.law(t, qpos, qvel, cmd, prm, ref, diag)
        reason, rotor, fields = law.law(t, qpos, qvel, cmd, prm)
        assert reason == diag[K.D_REASON]
        if reason == K.REASON_OK:  # what the law computed on the way, and the saturation flag
            for name, rows in DIAG_ROWS.items():
                want = diag[rows]
                worst_diag = max(worst_diag, float(np.max(np.abs(fields[name] - want) / (1.0 + np.abs(want)))))
            saturated += int(fields["saturated"][0])
        low, high = np.float32(prm[K.P_FMIN]), np.float32(prm[K.P_FMAX])  # the limits the C law holds
        assert np.all(np.isfinite(rotor)) and np.all((rotor >= low) & (rotor <= high))
        reasons.add(reason)
        if reason == K.REASON_OK:
            worst = max(worst, float(np.abs(rotor - ref).max() / prm[K.P_FMAX]))
    assert reasons >= {K.REASON_OK, K.REASON_TILT} and saturated > 0
    assert worst <= TOL and worst_diag <= DIAG_TOL


def test_the_exported_header_compiles_into_a_flight_program_and_reads_the_envs_row(compiled, tmp_path):
    """quad_vehicle.h holds the env's prm row (float32-exact) and builds with the law and a main."""
    vehicle, _, out = compiled
    text = (out / "quad_vehicle.h").read_text()
    env = gym.make("quad_env/Track-v2", vehicle=vehicle)
    prm = env.unwrapped.layer.ctx.prm
    env.close()
    for value in prm:
        assert f"= {c_float(value)}," in text
    main = tmp_path / "main.c"
    main.write_text(
        '#include "quad_vehicle.h"\n#include <stdio.h>\n'
        "int main(void) {\n  float qpos[7] = {0, 0, 1, 1, 0, 0, 0}, qvel[6] = {0}, rotor[4];\n"
        "  ql_command cmd = {0};\n  int r = ql_law(0.0f, qpos, qvel, &cmd, &QL_VEHICLE, rotor, 0);\n"
        '  printf("%d %.9g %.9g %.9g %.9g\\n", r, rotor[0], rotor[1], rotor[2], rotor[3]);\n  return 0;\n}\n'
    )
    reason, *rotor = run_program(out, main).split()  # every warning an error
    p = VEHICLES[vehicle]
    assert int(reason) == K.REASON_OK
    np.testing.assert_allclose(np.array(rotor, dtype=float), p.hover_thrust / 4, rtol=1e-6)  # hover at rest


def test_c_float_literals_round_trip_and_refuse_nonfinite():
    for value in (0.0, 25.0, -0.342020143, 1e-9, 0.0244165171, 12.5325):
        assert np.float32(float(c_float(value)[:-1])) == np.float32(value)
    assert c_float(0.0) == "0.0f" and c_float(25.0) == "25.0f"
    with pytest.raises(ValueError, match="finite"):
        c_float(float("inf"))
