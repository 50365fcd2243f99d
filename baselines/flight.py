"""The Kalman design in C: its filter, law and guards as a flight controller would run them.

:func:`export_design` writes ``quad_kalman.h`` / ``quad_kalman.c`` (``quad_env/flight/``: the
design's step in float32 C11, fixed-size arrays, no allocation, ``<math.h>`` only) with the two
headers of one design object: ``quad_design.h`` (the dimensions, the observation's layout and the
scalars) and ``quad_design_tables.h`` (the filter's exact discretisation, its gains from an
episode's start to the steady state, the law's and the cancellation's gains), every number the
Python design's own (9 significant digits: float32 round-trips). :class:`CompiledDesign` calls
the step compiled by ``quad_env.flight.compile_library(dir, source="quad_kalman.c")`` through
``ctypes`` (``tests/test_flight_design.py`` holds it to the design on recorded flights of both
vehicles).

What is exported: :class:`~baselines.kalman.KalmanDesign` with one filter (``kalman``, the design
the residual agents ride on), the rate state on or off, its start gains, setpoint limits and
guards as it flies. The adaptive bank (several filters weighted by their likelihoods, the delay
hypotheses and the prediction through them) is refused: not written in C yet.
"""

from __future__ import annotations

import ctypes
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from quad_env.flight import c_float
from quad_env.tasks import FULL_OBS_DIM, OBS

#: The design's C files (``quad_env/flight/``).
DESIGN_SOURCES = ("quad_kalman.h", "quad_kalman.c")
_FLIGHT = Path(__file__).resolve().parent.parent / "quad_env" / "flight"


def check_exportable(design: Any) -> None:
    """Raise TypeError for a design other than the Kalman design, ValueError for its bank."""
    from baselines.kalman import KalmanDesign

    if not isinstance(design, KalmanDesign):
        raise TypeError(f"only the Kalman design is written in C, got {type(design).__name__}")
    f = design.filter
    if len(f.hypotheses) != 1 or f.hypotheses[0][1] != 0:
        raise ValueError("the adaptive bank (several filters, delay hypotheses) is not written in C: "
                         "export a KalmanDesign with one noise scale and no delay")  # fmt: skip


def _array(values: np.ndarray) -> str:
    """A C initialiser of the nested float array ``values``."""
    a = np.asarray(values, dtype=float)
    if a.ndim == 0:
        return c_float(float(a))
    return "{" + ", ".join(_array(x) for x in a) + "}"


def design_header(design: Any) -> str:
    """The text of ``quad_design.h``: the dimensions, the full observation's layout and the
    design's scalars as macros."""
    check_exportable(design)
    f, law, guard = design.filter, design.law, design.design
    p = design.params
    tilt = guard.tilt_guard
    ceiling = guard.max_thrust is not None
    macros = {
        "QK_NX": str(f.n_state), "QK_NSTART": str(f.n_start), "QK_OBS_DIM": str(FULL_OBS_DIM),
        **{f"QK_{name.upper()}": str(getattr(OBS, name).start)
           for name in ("e_p", "e_v", "e_a", "e_j", "ref_vel", "ref_acc", "ref_jerk", "ref_snap")},
        "QK_T": c_float(f.T), "QK_HOLD_DT": c_float(law.hold_dt), "QK_VZ_BANDWIDTH": c_float(law.vz_bandwidth),
        "QK_HAS_LIMITS": str(int(law.limits is not None)), "QK_HAS_GUARD": str(int(tilt is not None)),
        "QK_HAS_CEILING": str(int(tilt is not None and ceiling)),
        "QK_TAN_TILT": c_float(np.tan(tilt) if tilt is not None else 1.0), "QK_GRAVITY": c_float(p.gravity),
        "QK_MIN_THRUST": c_float(guard.min_thrust),
        "QK_TOP_ACC": c_float(guard.max_thrust * p.total_thrust_max / p.mass if ceiling else 0.0),
    }  # fmt: skip
    body = "\n".join(f"#define {k} {v}" for k, v in macros.items())
    return (f"/* The {p.name}'s {design.name} design for quad_kalman.c: dimensions, the observation's layout "
            "(quad_env.tasks.OBS)\n * and scalars, written by baselines.flight.export_design. */\n"
            f"#ifndef QUAD_DESIGN_H\n#define QUAD_DESIGN_H\n\n{body}\n\n#endif\n")  # fmt: skip


def tables_header(design: Any) -> str:
    """The text of ``quad_design_tables.h`` (included by ``quad_kalman.c`` alone): the filter's
    Phi and Gamma per axis, its gain at each step from the start to the steady state, the law's
    and the cancellation's gains, the layer's Box."""
    check_exportable(design)
    f, law = design.filter, design.law
    p = design.params
    limits = law.limits if law.limits is not None else (0.0, 0.0, 0.0)
    arrays = {
        "QK_PHI[3][QK_NX][QK_NX]": f.Phi, "QK_GAMMA[3][QK_NX][5]": f.Gamma,
        "QK_GAIN[QK_NSTART + 1][3][QK_NX][4]": f.K[0], "QK_A[2]": law.a, "QK_B[4]": law.b,
        "QK_LIMITS[3]": np.asarray(limits), "QK_CANCEL[3]": design.gains, "QK_CANCEL_RATE[3]": design.rate_gains[0],
        "QK_DRAG_PER_MASS[3]": np.asarray(p.drag) / p.mass, "QK_V_MAX[3]": f.v_max,
    }  # fmt: skip
    body = "\n".join(f"static const float {k} = {_array(v)};" for k, v in arrays.items())
    return ("/* The design's tables for quad_kalman.c alone, written by baselines.flight.export_design. */\n"
            f"#ifndef QUAD_DESIGN_TABLES_H\n#define QUAD_DESIGN_TABLES_H\n\n{body}\n\n#endif\n")  # fmt: skip


def export_design(out_dir: str | Path, design: Any) -> list[Path]:
    """Write the design's C files and its two headers into ``out_dir``; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [Path(shutil.copyfile(_FLIGHT / name, out / name)) for name in DESIGN_SOURCES]
    for name, text in (("quad_design.h", design_header(design)), ("quad_design_tables.h", tables_header(design))):
        (out / name).write_text(text)
        paths.append(out / name)
    return paths


class CompiledDesign:
    """The compiled design through ``ctypes``: one episode's state, stepped on observations.

    Args:
        library: ``quad_kalman.c`` compiled (``quad_env.flight.compile_library(dir, source="quad_kalman.c")``).
        n_state: The design's ``QK_NX`` (its filter's states) and ``obs_dim`` its ``QK_OBS_DIM``.
    """

    def __init__(self, library: str | Path, n_state: int, obs_dim: int = FULL_OBS_DIM) -> None:
        self._lib = ctypes.CDLL(str(library))
        self.obs_dim = obs_dim
        floats = 3 * n_state + 9 + 3 * 3 + obs_dim  # qk_state: x, ref, v, d_hat, rate, filtered

        class State(ctypes.Structure):
            _fields_ = [("f", ctypes.c_float * floats), ("age", ctypes.c_int), ("started", ctypes.c_int)]

        self._s = State()
        self._lib.qk_reset(ctypes.byref(self._s))

    def reset(self) -> None:
        """A new episode (``qk_reset``)."""
        self._lib.qk_reset(ctypes.byref(self._s))

    def step(self, obs: np.ndarray) -> np.ndarray:
        """``qk_step`` on a float32 copy of the observation ``obs`` (obs_dim,): the design's v (3,)."""
        row = np.ascontiguousarray(obs, dtype=np.float32)
        if row.shape != (self.obs_dim,):
            raise ValueError(f"need one observation of {self.obs_dim} entries, got shape {row.shape}")
        v = np.zeros(3, dtype=np.float32)
        f32p = ctypes.POINTER(ctypes.c_float)
        self._lib.qk_step(ctypes.byref(self._s), row.ctypes.data_as(f32p), v.ctypes.data_as(f32p))
        return v.astype(float)
