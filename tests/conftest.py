"""Test configuration and the helpers the test files share.

Headless rendering (``MUJOCO_GL=egl``) and one torch thread (the 2-core CI machine). Tiers:
``pytest -m "not slow"`` is the fast tier (no training, no CLI subprocess); the default run is
everything.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]


def require(module: str) -> ModuleType:
    """Import a dev-extra tool (rl-zoo3, Ray). Under CI (``CI`` set, as ``.ci/run`` runs) a missing
    one is an error, not a skip: the dev extra is part of the tested install."""
    import pytest

    if os.environ.get("CI"):
        return importlib.import_module(module)
    return pytest.importorskip(module)


def run(*args: str, timeout: int = 900) -> subprocess.CompletedProcess:
    """Run ``python *args`` in the repository root (one torch thread); assert it exits 0."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


def quad_env_command(*args: str, timeout: int = 900) -> subprocess.CompletedProcess:
    """Run the installed console script ``quad-env *args`` (beside this interpreter) in the
    repository root; assert it exits 0."""
    exe = Path(sys.executable).with_name("quad-env")
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([str(exe), *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


def script(name: str) -> ModuleType:
    """Import ``scripts/<name>.py`` as a module (the CLIs' functions, without a subprocess)."""
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.pop(0)
