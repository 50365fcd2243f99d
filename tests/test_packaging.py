"""The two layers: the env installs and flies without the benchmark's or the agents' dependencies.

``quad_env`` (model, layer, tasks, scenarios, references, vector env) and ``baselines`` need only
the core dependencies; ``quad_env.bench`` and ``agents`` bring their extras. Checked three ways:
statically (no env module imports the benchmark), with the extras' modules blocked in a
subprocess (fast), and by ``pip install .`` into a fresh venv (slow; what a user gets).
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Modules of the extras: none may be needed to make, step and control the env.
EXTRAS = ("matplotlib", "tqdm", "torch", "stable_baselines3", "optuna", "yaml", "tensorboard")

#: What a user without the extras runs: make and step every id, fly a tuned design batched and single.
FLY = textwrap.dedent(
    """
    import importlib.util, sys
    import gymnasium as gym
    import numpy as np
    import quad_env
    from baselines import make_controller
    for env_id in quad_env.ENV_IDS:
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        obs, *_ = env.step(np.zeros(3, dtype=np.float32))
        assert np.isfinite(obs).all(), env_id
    ctrl = make_controller("kalman_adaptive")
    env = gym.make("quad_env/Track-v2", scenario="wind_dryden_8.5", **ctrl.env_kwargs())
    obs, _ = env.reset(seed=0)
    for _ in range(100):
        obs, r, term, trunc, info = env.step(ctrl.predict(obs)[0])
    assert not term and np.linalg.norm(info["position"] - info["reference_position"]) < 0.1
    assert make_controller("kalman_adaptive", params="crazyflie").params.name == "crazyflie"  # its setting ships
    venv = gym.make_vec("quad_env/Track-v2", num_envs=4, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    venv.step(np.zeros((4, 3), dtype=np.float32))
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in {EXTRAS!r} or m.startswith("quad_env.bench"))
    assert not loaded, loaded
    print("flies")
    """
).replace("{EXTRAS!r}", repr(set(EXTRAS)))

BLOCK = textwrap.dedent(
    f"""
    import sys
    class Block:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in {set(EXTRAS)!r}:
                raise ImportError("blocked: " + name)
    sys.meta_path.insert(0, Block())
    """
)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


@pytest.mark.parametrize("package", ["quad_env", "baselines"])
def test_no_env_or_design_module_imports_the_benchmark_or_the_agents(package):
    """Not even lazily: the env and the designs sit below the benchmark and the agents."""
    for path in sorted((ROOT / package).glob("*.py")):
        bad = {m for m in _imports(path) if m.startswith(("quad_env.bench", "agents")) or m.split(".")[0] in EXTRAS}
        assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


def test_the_env_flies_with_the_extras_blocked():
    out = subprocess.run([sys.executable, "-c", BLOCK + FLY], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().endswith("flies")


@pytest.mark.slow
def test_pip_install_in_a_fresh_venv_gives_an_env_without_the_extras(tmp_path):
    """``pip install .`` (the tested versions of the core dependencies) into a new venv: none of the
    extras' modules is installed, and every id makes, steps and flies a tuned design."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", "-c", str(ROOT / "constraints.txt")]
    # a copy of the tree, so the build leaves nothing in the checkout
    src = tmp_path / "src"
    files = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard"], capture_output=True,
                           text=True, check=True).stdout.split()  # fmt: skip
    for rel in files:
        if (ROOT / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            (src / rel).write_bytes((ROOT / rel).read_bytes())
    out = subprocess.run([*pip, str(src)], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    check = f"import importlib.util; print([m for m in {EXTRAS!r} if importlib.util.find_spec(m)])"
    found = subprocess.run([str(py), "-c", check], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert found.stdout.strip() == "[]", found.stdout
    fly = subprocess.run([str(py), "-c", FLY], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert fly.returncode == 0, fly.stderr[-3000:]
    assert fly.stdout.strip().endswith("flies")
