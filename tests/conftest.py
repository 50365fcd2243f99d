"""Test configuration: headless rendering and one torch thread (the 2-core CI machine)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")


def require(module: str):
    """Import a dev-extra tool (rl-zoo3, Ray). Under CI (``CI`` set, as ``.ci/run`` runs) a missing
    one is an error, not a skip: the dev extra is part of the tested install."""
    import importlib

    import pytest

    if os.environ.get("CI"):
        return importlib.import_module(module)
    return pytest.importorskip(module)
