"""The flight code in C: the linearising law as a flight controller would run it.

``quad_law.h`` / ``quad_law.c`` (this folder) are the law of :mod:`quad_env.kernel` in float32
C99/C11 with fixed-size arguments, no allocation and only ``<math.h>``; :func:`export` writes them
with ``quad_vehicle.h``, one vehicle's model and validity envelope (the env's own ``prm`` row, so
the C law assumes what the simulated law assumes). :func:`compile_library` builds them with the
system C compiler (:data:`CFLAGS`: every warning an error) and :class:`CompiledLaw` calls the
result through ``ctypes``, which is how ``tests/test_flight_c.py`` holds the C law to the Python
kernel on recorded trajectories of every vehicle.
"""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np

from quad_env import kernel as K
from quad_env.params import QuadParams, vehicle_params

__all__ = ["CFLAGS", "DIAG_ROWS", "SOURCES", "CompiledLaw", "c_float", "compile_library", "export", "measure_cost",
           "run_program", "vehicle_header"]  # fmt: skip

#: The C files of the law (this folder), and the timing program of :func:`measure_cost`.
SOURCES = ("quad_law.h", "quad_law.c")
BENCH, BENCH_CLOCK = "bench_law.c", "bench_clock.h"
#: The compiler flags: C11, optimised, every warning an error.
CFLAGS = ("-std=c11", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
_HERE = Path(__file__).resolve().parent
#: The C struct ql_params in kernel prm order (quad_law.h).
_PRM_FIELDS = ("mass", "gravity", "drag[0]", "drag[1]", "drag[2]", "inertia[0]", "inertia[1]", "inertia[2]",
               "arm", "yaw_ratio", "rotor_min", "rotor_max", "gamma_max", "thrust_min", "kp_yaw", "kd_yaw",
               "turn_cos", "turn_sin")  # fmt: skip
assert len(_PRM_FIELDS) == K.N_PRM


def _prm(vehicle: str | QuadParams, **env_kwargs: object) -> tuple[np.ndarray, QuadParams]:
    """The prm row an env for ``vehicle`` (and ``env_kwargs``: max_tilt, yaw_gains, ...) packs."""
    from quad_env.env import QuadEnv

    env = QuadEnv(vehicle=vehicle_params(vehicle), **env_kwargs)
    try:
        return env.layer.ctx.prm.copy(), env.params
    finally:
        env.close()


def c_float(value: float) -> str:
    """``value`` as a C float literal that rounds to the same float32 (9 significant digits)."""
    if not np.isfinite(value):
        raise ValueError(f"a C float literal needs a finite value, got {value!r}")
    text = f"{float(value):.9g}"
    return f"{text}{'' if any(ch in text for ch in '.e') else '.0'}f"


def vehicle_header(vehicle: str | QuadParams = "hummingbird", **env_kwargs: object) -> str:
    """The text of ``quad_vehicle.h``: ``QL_VEHICLE``, the ql_params of ``vehicle`` as the env
    built with ``env_kwargs`` packs them (9 significant digits: float32 round-trips)."""
    prm, p = _prm(vehicle, **env_kwargs)
    rows = "\n".join(f"    .{name} = {c_float(v)}," for v, name in zip(prm, _PRM_FIELDS, strict=True))
    return (
        f"/* The {p.name} vehicle's model and the law's validity envelope for quad_law.c, written by\n"
        " * quad_env.flight.export from the env's own parameter row (quad_env.kernel.pack_params). */\n"
        '#ifndef QUAD_VEHICLE_H\n#define QUAD_VEHICLE_H\n\n#include "quad_law.h"\n\n'
        f"static const ql_params QL_VEHICLE = {{\n{rows}\n}};\n\n#endif\n"
    )


def export(out_dir: str | Path, vehicle: str | QuadParams = "hummingbird", **env_kwargs: object) -> list[Path]:
    """Write the law's C files and ``quad_vehicle.h`` for ``vehicle`` into ``out_dir``; returns
    the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [Path(shutil.copyfile(_HERE / name, out / name)) for name in SOURCES]
    header = out / "quad_vehicle.h"
    header.write_text(vehicle_header(vehicle, **env_kwargs))
    return [*paths, header]


def _compile(cmd: list[str]) -> None:
    run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if run.returncode != 0 or run.stderr.strip():
        raise RuntimeError(f"{' '.join(cmd)} failed or warned:\n{run.stderr}")


def run_program(src_dir: str | Path, program: str | Path, sources: tuple[str, ...] = ("quad_law.c",),
                cc: str = "cc") -> str:  # fmt: skip
    """Build the C ``program`` (a path) with the exported ``sources`` of ``src_dir`` (:data:`CFLAGS`:
    every warning an error, a RuntimeError with the compiler's output) and run it; returns what it
    printed."""
    src, program = Path(src_dir), Path(program)
    exe = program.with_suffix("")
    _compile([cc, *CFLAGS, f"-I{src}", "-o", str(exe), str(program), *(str(src / s) for s in sources), "-lm"])
    return subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout


def measure_cost(src_dir: str | Path, cc: str = "cc", program: str = BENCH,
                 sources: tuple[str, ...] = ("quad_law.c",)) -> dict[str, float]:  # fmt: skip
    """Run the timing ``program`` (this folder's; default ``bench_law.c``, with ``bench_clock.h``)
    on the exported ``sources`` of ``src_dir`` (:func:`run_program`): what it prints, e.g.
    {"ns_per_law": wall time per evaluation [ns], "ticks_per_law": time-stamp-counter ticks per
    evaluation (x86; 0 elsewhere)} over millions of evaluations on one core (its checksum left out)."""
    src = Path(src_dir)
    for name in (program, BENCH_CLOCK):
        shutil.copyfile(_HERE / name, src / name)
    out = json.loads(run_program(src, src / program, sources, cc))
    return {key: float(value) for key, value in out.items() if key != "checksum"}


def compile_library(src_dir: str | Path, out: str | Path | None = None, cc: str = "cc",
                    source: str = "quad_law.c") -> Path:  # fmt: skip
    """Compile ``source`` of ``src_dir`` (``quad_law.c``; the design's ``quad_kalman.c``) into a
    shared library (default ``lib<stem>.so`` beside it) with :data:`CFLAGS`.

    Raises:
        RuntimeError: The compiler failed or warned (its output in the message).
    """
    src = Path(src_dir)
    lib = Path(out) if out is not None else src / f"lib{Path(source).stem}.so"
    _compile([cc, *CFLAGS, "-shared", "-fPIC", f"-I{src}", "-o", str(lib), str(src / source), "-lm"])
    return lib


class _Diag(ctypes.Structure):
    """``ql_diag`` (quad_law.h)."""

    _fields_ = [
        *((name, ctypes.c_float) for name in ("thrust", "thrust_rate", "gamma", "qp")),
        ("acc", ctypes.c_float * 3),
        ("jerk", ctypes.c_float * 3),
        *((name, ctypes.c_float) for name in ("yaw", "yaw_rate", "vz", "vz_rate")),
        ("saturated", ctypes.c_int),
    ]


#: The kernel's diag entries of each ``ql_diag`` field (world frame where a vector).
DIAG_ROWS = {"thrust": [K.D_S], "thrust_rate": [K.D_SDOT], "gamma": [K.D_GAMMA], "qp": [K.D_QP],
             "acc": [K.D_AX, K.D_AY, K.D_AZ], "jerk": [K.D_JX, K.D_JY, K.D_JZ], "yaw": [K.D_YAW],
             "yaw_rate": [K.D_YAWRATE], "vz": [K.D_VZ], "vz_rate": [K.D_VZDOT], "saturated": [K.D_SAT]}  # fmt: skip


class CompiledLaw:
    """The compiled C law through ``ctypes``, in the kernel's array layouts.

    Args:
        library: A shared library from :func:`compile_library`.
    """

    def __init__(self, library: str | Path) -> None:
        self._lib = ctypes.CDLL(str(library))
        f32p = ctypes.POINTER(ctypes.c_float)
        self._lib.ql_law.argtypes = [ctypes.c_float, f32p, f32p, f32p, f32p, f32p, ctypes.POINTER(_Diag)]
        self._lib.ql_law.restype = ctypes.c_int

    def law(self, t: float, qpos: np.ndarray, qvel: np.ndarray, cmd: np.ndarray,
            prm: np.ndarray) -> tuple[int, np.ndarray, dict[str, np.ndarray]]:  # fmt: skip
        """``ql_law`` on float32 copies of the kernel's rows: (reason, rotor thrusts (4,) [N], the
        ``ql_diag`` fields as arrays, keyed as :data:`DIAG_ROWS`)."""
        f32p = ctypes.POINTER(ctypes.c_float)
        rows = [np.ascontiguousarray(a, dtype=np.float32) for a in (qpos, qvel, cmd, prm)]
        if [r.size for r in rows] != [7, 6, K.N_CMD, K.N_PRM]:
            raise ValueError("need qpos (7,), qvel (6,), cmd (N_CMD,), prm (N_PRM,)")
        rotor, diag = np.zeros(4, dtype=np.float32), _Diag()
        ptrs = [r.ctypes.data_as(f32p) for r in (*rows, rotor)]
        reason = self._lib.ql_law(ctypes.c_float(t), *ptrs, ctypes.byref(diag))
        fields = {name: np.atleast_1d(np.array(getattr(diag, name), dtype=float)) for name in DIAG_ROWS}
        return int(reason), rotor, fields
