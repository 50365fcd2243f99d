"""The Kalman design in C: compiles without a warning and is the Python design in float32."""

from __future__ import annotations

import shutil

import gymnasium as gym
import numpy as np
import pytest

import quad_env  # noqa: F401
from baselines import make_controller
from baselines.flight import CompiledDesign, check_exportable, export_design
from quad_env.bench.evaluation import EVAL_SEED_BASE
from quad_env.flight import compile_library, run_program
from quad_env.params import VEHICLES

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs the system C compiler (cc)")

#: docs/performance.md "Flight code in C": the float32 C design's v within 3e-4 of 1 + |v| of the
#: float64 Python design's, on recorded flights of both vehicles (measured: 2.1e-4 at worst, the
#: Hummingbird's Dryden gusts; the filter's float32 state through the law's gains of up to 256).
TOL = 3e-4
#: ... and flown in closed loop (the C design's v into the env), its position RMSE within 5e-5 cm of
#: the Python design's on the same episode (measured: 1.5e-5 cm at worst, the Hummingbird's).
RMSE_TOL = 5e-5  # cm


def _flight(design, scenario: str, seed: int = EVAL_SEED_BASE, step=None):
    """One episode of ``design``'s env: (observations, Python v clipped to the Box, RMSE after 3 s
    [cm]); ``step`` (obs -> v) flies it instead of the design (v still recorded from the design)."""
    env = gym.make("quad_env/Track-v2", scenario=scenario, **design.env_kwargs())
    obs, _ = env.reset(seed=seed)
    design.reset()
    box, seen, vs, err = design.input_box(), [], [], []
    for _ in range(500):
        v = np.clip(design.predict(obs)[0].astype(float), -box, box)
        seen.append(obs.copy())
        vs.append(v)
        obs, _, term, trunc, info = env.step((v if step is None else step(seen[-1])).astype(np.float32))
        if info["time"] > 3.0:
            err.append(np.linalg.norm(info["position"] - info["reference_position"]))
        if term or trunc:
            break
    env.close()
    return np.array(seen), np.array(vs), 100.0 * float(np.sqrt(np.mean(np.square(err)))) if err else np.nan


#: The exported designs: ``kalman``, without its rate state, and bare (no setpoint limits, no guard,
#: the steady-state gain from the first step, no look-ahead in z): every switch of the C code.
DESIGNS = {
    "kalman": {},
    "kalman_no_rate": {},
    "bare": {"limits": None, "tilt_guard": None, "min_thrust": 0.0, "start_prior": False, "hold_dt": 0.0},
}


@pytest.fixture(scope="module", params=[(v, d) for v in sorted(VEHICLES) for d in DESIGNS],
                ids=lambda p: f"{p[0]}-{p[1]}")  # fmt: skip
def compiled(request, tmp_path_factory):
    vehicle, name = request.param
    out = tmp_path_factory.mktemp(f"design_{vehicle}_{name}")
    design = make_controller("kalman" if name == "bare" else name, params=vehicle, **DESIGNS[name])
    export_design(out, design)
    lib = compile_library(out, source="quad_kalman.c")
    return design, CompiledDesign(lib, design.filter.n_state), out


@pytest.mark.parametrize("scenario", ["wind_dryden_8.5", "hard"])
def test_the_c_design_is_the_python_design_on_recorded_flights(compiled, scenario):
    """Replayed on the observations of a flight of the Python design, the C design gives its v at
    every agent step: the filter from its start gains to the steady state, the cancellation, the
    setpoint limits and guards (``hard``'s start transient reaches them)."""
    design, c, _ = compiled
    seen, vs, _ = _flight(design, scenario)
    assert len(seen) == 500 or design.design.tilt_guard is None  # unguarded, hard's start crashes it
    c.reset()
    out = np.array([c.step(o) for o in seen])
    worst = np.max(np.abs(out - vs) / (1.0 + np.abs(vs)))
    assert worst <= TOL, worst


def test_the_c_design_flies_the_env_as_the_python_design(compiled):
    """Closed loop: the C design's v flies ``hard`` (the unguarded one the gusts); the episode is the
    Python design's to rounding."""
    design, c, _ = compiled
    scenario = "hard" if design.design.tilt_guard is not None else "wind_dryden_8.5"
    _, _, python_rmse = _flight(design, scenario)
    c.reset()
    _, _, c_rmse = _flight(design, scenario, step=c.step)
    assert abs(c_rmse - python_rmse) <= RMSE_TOL, (c_rmse, python_rmse)


def test_the_design_builds_into_a_program_of_its_own(compiled, tmp_path):
    """A flight program includes quad_kalman.h alone, compiles with every warning an error (the
    tables live in quad_kalman.c's translation unit only) and holds a hover: zero errors on a
    hovering reference ask v = 0."""
    _, _, src = compiled
    main = tmp_path / "main.c"
    main.write_text(
        '#include <stdio.h>\n#include "quad_kalman.h"\n'
        "int main(void) {\n    float obs[QK_OBS_DIM] = {0};\n    float v[3];\n    qk_state s;\n    qk_reset(&s);\n"
        '    for (int i = 0; i < 200; ++i) qk_step(&s, obs, v);\n    printf("%g %g %g\\n", v[0], v[1], v[2]);\n'
        "    return 0;\n}\n"
    )
    v = np.array(run_program(src, main, ("quad_kalman.c",)).split(), dtype=float)  # every warning an error
    np.testing.assert_array_equal(v, 0.0)


def test_the_export_refuses_what_it_cannot_write():
    with pytest.raises(ValueError, match="adaptive bank"):
        check_exportable(make_controller("kalman_adaptive"))
    with pytest.raises(TypeError, match="only the Kalman design"):
        check_exportable(make_controller("se3"))
