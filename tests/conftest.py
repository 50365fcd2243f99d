"""Test configuration: headless rendering and one torch thread (the 2-core CI machine)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")
