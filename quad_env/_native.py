"""The exact law as a native ``mjcb_control``: a numba ``cfunc`` MuJoCo calls without Python.

A Python callback costs ~0.6 us of interpreter overhead per RK4 stage and holds the GIL; this
one is plain machine code, so it is faster and lets several threads step several ``MjData`` at
once (the vector env does). Per-env arrays (command, parameters, diagnostics, counters) are found
through ``mjData.userdata``: the model reserves ``N_USERDATA`` slots and :func:`attach` writes the
arrays' addresses there (exact in float64, addresses < 2^53).

How the callback finds its fields, and why that is safe across MuJoCo versions. The callback
reads ``time``, ``qpos``, ``qvel``, ``ctrl`` and ``userdata`` of ``struct mjData`` at fixed byte
offsets. The offsets are never hard-coded: :func:`offsets` discovers them at import time from live
``MjData`` of two probe models of different sizes, by scanning the struct's memory for values the
bindings tell us independently -- each array's address (``data.qpos.ctypes.data`` ...) and a
sentinel written into ``data.time``. A slot counts only if it matches in both probes (a zero-length
array shares its address with its neighbour, so a wrong slot matches in one probe only); where two
slots still remain, the one MuJoCo is seen to *read* during ``mj_forward`` wins (:func:`_reads`).
Then :func:`verify` re-checks the offsets on every ``MjData`` before :func:`attach` uses them: the
slots must hold that data's own array addresses and its current time. Struct layouts differ
between MuJoCo releases, but a layout in which these checks pass is one in which the callback reads
exactly the arrays the bindings expose, so no version pin is needed; when a check fails (an
unexpected build), nothing native is used: :class:`~quad_env.layers.Linearized` warns and installs
the Python callback (bit-identical, ``tests/test_vector.py``), and ``layer.native`` is false.
Checked on MuJoCo 4.0.1 by ``tests/test_vector.py`` (offsets resolved and verified on models with and
without actuator states; native and Python callbacks bit-identical).
"""

from __future__ import annotations

import ctypes
import functools

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.extending import intrinsic

from quad_env import _kernel as K
from quad_env.physics import installed_control

N_USERDATA = 4  # addresses of cmd, prm, diag, counters
_SCAN_LIMIT = 1 << 21  # bytes of struct mjData searched for the fields (it is ~160 kB in MuJoCo 4)


@intrinsic
def _addr(typingctx, p):
    sig = types.uint64(types.voidptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.uint64))

    return sig, codegen


@intrinsic
def _load_u64(typingctx, addr):
    sig = types.uint64(types.uint64)

    def codegen(context, builder, signature, args):
        ptr = builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.uint64)))
        return builder.load(ptr)

    return sig, codegen


@intrinsic
def _f64_ptr(typingctx, addr):
    sig = types.CPointer(types.float64)(types.uint64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@intrinsic
def _call_vv(typingctx, fn, a, b):
    """Call the C function ``void fn(void*, void*)`` at address ``fn`` (e.g. ``mj_step(m, d)``)."""
    sig = types.void(types.uint64, types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        i8p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i8p])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], i8p), builder.inttoptr(args[2], i8p)])
        return context.get_dummy_value()

    return sig, codegen


def _targets(data: mujoco.MjData, sentinel: float) -> dict[str, int]:
    return {
        "qpos": data.qpos.ctypes.data,
        "qvel": data.qvel.ctypes.data,
        "ctrl": data.ctrl.ctypes.data,
        "userdata": data.userdata.ctypes.data,
        "time": int(np.array([sentinel]).view(np.uint64)[0]),
    }


def _hits(data: mujoco.MjData) -> dict[str, set[int]]:
    """All offsets in struct mjData holding each field's value (zero-length arrays can alias)."""
    sentinel = 1234.5678901234567
    old_time = data.time
    data.time = sentinel
    try:
        want = _targets(data, sentinel)
        words = np.frombuffer(ctypes.string_at(data._address, _SCAN_LIMIT), dtype=np.uint64)
        return {name: {8 * int(i) for i in np.flatnonzero(words == np.uint64(v))} for name, v in want.items()}
    finally:
        data.time = old_time


def _probe_model(extra: bool) -> mujoco.MjModel:
    # Two probes of different sizes: an array of length zero shares its address with the next one,
    # so a wrong slot matches in one probe only; the true slot matches in both.
    act = ' dyntype="filter" dynprm="0.1"' if extra else ""
    mocap = '<body mocap="true"><geom size=".1" contype="0" conaffinity="0"/></body>' if extra else ""
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><size nuserdata="{N_USERDATA + (3 if extra else 0)}"/><worldbody>{mocap}<body>'
        '<joint name="j" type="slide"/><geom size=".1" mass="1"/></body></worldbody>'
        f'<actuator><general joint="j"{act}/></actuator></mujoco>'
    )


def _reads(data: mujoco.MjData, slot: int, field: str) -> bool:
    """True if MuJoCo reads ``field`` through the pointer at ``slot`` (throwaway probe data only).

    The slot is pointed at a scratch buffer with other values for one mj_forward, then restored.
    A wrong candidate is a zero-length array's pointer, which MuJoCo never dereferences.
    """
    size = {"qpos": data.qpos.size, "ctrl": data.ctrl.size}[field]
    scratch = np.full(size, 0.75)
    cell = ctypes.c_uint64.from_address(data._address + slot)
    saved = cell.value
    data.qpos[:] = 0.0
    data.ctrl[:] = 0.0
    try:
        cell.value = scratch.ctypes.data
        mujoco.mj_forward(data.model if hasattr(data, "model") else _PROBE[0], data)
    finally:
        cell.value = saved
    if field == "qpos":
        return bool(abs(data.geom_xpos[0, 2] - 0.75) < 1e-12)  # the slide joint (axis z) moved the geom
    return bool(abs(data.actuator_force[0] - 0.75) < 1e-12)


_PROBE: list[mujoco.MjModel] = []


@functools.cache
def offsets() -> dict[str, int] | None:
    """Byte offsets of the fields in ``struct mjData`` (or None if they cannot be resolved)."""
    try:
        found: dict[str, set[int]] | None = None
        for extra in (False, True):
            h = _hits(mujoco.MjData(_probe_model(extra)))
            found = h if found is None else {k: found[k] & h[k] for k in found}
        _PROBE[:] = [_probe_model(False)]
        for field in ("qpos", "ctrl"):
            if len(found[field]) > 1:
                found[field] = {c for c in found[field] if _reads(mujoco.MjData(_PROBE[0]), c, field)}
    except (AttributeError, OSError, ValueError, mujoco.FatalError):
        # a binding without ``_address``, unreadable memory, or a probe model this build rejects
        return None
    if any(len(v) != 1 for v in found.values()):
        return None
    return {k: next(iter(v)) for k, v in found.items()}


def verify(data: mujoco.MjData) -> bool:
    """True when the offsets hold this ``data``'s own array addresses (checked before attaching)."""
    off = offsets()
    if off is None or len(data.userdata) < N_USERDATA:
        return False
    words = np.frombuffer(ctypes.string_at(data._address, max(off.values()) + 8), dtype=np.uint64)
    want = _targets(data, float(data.time))
    return all(int(words[off[k] // 8]) == v for k, v in want.items())


@functools.cache
def _compiled():
    """Compile the cfunc for the discovered offsets (once per process)."""
    off = offsets()
    o_time, o_qpos, o_qvel = np.uint64(off["time"]), np.uint64(off["qpos"]), np.uint64(off["qvel"])
    o_ctrl, o_ud = np.uint64(off["ctrl"]), np.uint64(off["userdata"])
    n_cmd, n_prm, n_diag, n_count = K.N_CMD, K.N_PRM, K.N_DIAG, K.N_COUNT
    law_stage = K.law_stage

    @numba.cfunc(types.void(types.voidptr, types.voidptr), error_model="numpy")
    def control(m, d):
        base = _addr(d)
        t = carray(_f64_ptr(base + o_time), 1)[0]
        qpos = carray(_f64_ptr(_load_u64(base + o_qpos)), 7)
        qvel = carray(_f64_ptr(_load_u64(base + o_qvel)), 6)
        ctrl = carray(_f64_ptr(_load_u64(base + o_ctrl)), 4)
        ud = carray(_f64_ptr(_load_u64(base + o_ud)), 4)
        cmd = carray(_f64_ptr(np.uint64(ud[0])), n_cmd)
        prm = carray(_f64_ptr(np.uint64(ud[1])), n_prm)
        diag = carray(_f64_ptr(np.uint64(ud[2])), n_diag)
        counters = carray(_f64_ptr(np.uint64(ud[3])), n_count)
        law_stage(t, qpos, qvel, cmd, prm, ctrl, diag, counters)

    return control


def available(data: mujoco.MjData | None = None) -> bool:
    """True when the native callback can be used with this MuJoCo (and this ``data``)."""
    return offsets() is not None and (data is None or verify(data))


def callback() -> ctypes._CFuncPtr:
    """The ctypes function pointer to hand to ``mujoco.set_mjcb_control``."""
    return _compiled().ctypes


def attach(data: mujoco.MjData, cmd: np.ndarray, prm: np.ndarray, diag: np.ndarray, counters: np.ndarray) -> None:
    """Point ``data.userdata`` at the arrays the callback uses (they must outlive ``data``'s use)."""
    for arr, n in ((cmd, K.N_CMD), (prm, K.N_PRM), (diag, K.N_DIAG), (counters, K.N_COUNT)):
        if arr.dtype != np.float64 or not arr.flags.c_contiguous or arr.size != n:
            raise ValueError("native law arrays must be C-contiguous float64 of the kernel's sizes")
    if len(data.userdata) < N_USERDATA:
        raise ValueError(f"the model needs <size nuserdata='{N_USERDATA}'/>")
    data.userdata[:N_USERDATA] = [float(a.ctypes.data) for a in (cmd, prm, diag, counters)]


@functools.cache
def mj_step_address() -> int | None:
    """Address of ``mj_step`` in the MuJoCo library these bindings use (None if not found).

    Compiled code calls it directly (:func:`_call_vv`), so the vector env can step and evaluate
    its envs in one GIL-free compiled loop per thread. It must be the very library the bindings
    loaded, or ``mjcb_control`` (a global of that library) would not be the one the bindings set:
    the check sets a callback through the bindings and reads it back through this handle.
    """
    import glob
    import os

    here = os.path.dirname(mujoco.__file__)
    names = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
    paths = sorted(p for pat in names for p in glob.glob(os.path.join(here, pat)))
    cb = callback() if offsets() is not None else None
    if cb is None:
        return None
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
            step = ctypes.cast(lib.mj_step, ctypes.c_void_p).value
            slot = ctypes.c_void_p.in_dll(lib, "mjcb_control")
        except (OSError, AttributeError, ValueError):
            continue
        with installed_control(cb):
            same = slot.value == ctypes.cast(cb, ctypes.c_void_p).value
        if same and step:
            return int(step)
    return None
