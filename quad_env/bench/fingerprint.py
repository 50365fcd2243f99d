"""Trajectory fingerprints (``quad-env fingerprint``): 500-step recordings of the default env,
``hard``, ``payload`` and the vector env (default and ``hard``; observations, rewards and info
arrays), so a refactor that must not change behaviour is checked bit for bit against the code
before it. Actions are the analytic controller's plus a seeded random perturbation (so the law
sees varied inputs, the clip bounds included); episodes that end are reset with the next seed."""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np

import quad_env  # noqa: F401
from baselines import LinearErrorController
from quad_env.tasks import REWARD_TERMS
from quad_env.vector import QuadVectorEnv

CASES = {"default": {}, "hard": {"scenario": "hard"}, "payload": {"scenario": "payload"}}
N_STEPS = 500
N_VEC = 8
VECTOR_CASES = {"vector": {}, "vector_hard": {"scenario": "hard"}}
#: Numeric info keys compared for the vector env.
INFO_FLOAT = (
    "time",
    "position",
    "reference_position",
    "velocity",
    "thrust",
    "gamma",
    "q_p",
    "tilt",
    "rotor_thrusts",
    "saturation",
    "linearization_valid",
    "action_clipped",
    "effort",
    *(f"reward_{k}" for k in REWARD_TERMS),
)


def _actions(ctrl: LinearErrorController, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    v = ctrl.act(np.atleast_2d(np.asarray(obs, dtype=np.float64)))
    return (v + rng.normal(0.0, 1.0, v.shape) * np.array([20.0, 20.0, 1.0])).astype(np.float32)


def record() -> dict[str, np.ndarray]:
    """Observations and rewards of every case (arrays keyed ``<case>_obs`` / ``<case>_rew``)."""
    out: dict[str, np.ndarray] = {}
    for name, kwargs in CASES.items():
        env = gym.make("quad_env/Track-v0", **kwargs)
        ctrl, rng, seed = LinearErrorController(), np.random.default_rng(7), 1000
        obs, _ = env.reset(seed=seed)
        rows, rews = [obs], []
        for _ in range(N_STEPS):
            obs, r, term, trunc, _ = env.step(_actions(ctrl, obs, rng)[0])
            rows.append(obs)
            rews.append(r)
            if term or trunc:
                seed += 1
                obs, _ = env.reset(seed=seed)
                rows.append(obs)
        out[f"{name}_obs"], out[f"{name}_rew"] = np.array(rows), np.array(rews)
        env.close()
    for name, kwargs in VECTOR_CASES.items():
        venv = QuadVectorEnv(N_VEC, threads=2, **kwargs)
        ctrl, rng = LinearErrorController(), np.random.default_rng(11)
        obs, _ = venv.reset(seed=2000)
        rows, rews, infos = [obs], [], []
        for _ in range(N_STEPS):
            obs, r, term, trunc, info = venv.step(_actions(ctrl, obs, rng))
            rows.append(obs)
            rews.append(r)
            infos.append(np.concatenate([np.asarray(info[k], dtype=np.float64).reshape(N_VEC, -1)
                                         for k in INFO_FLOAT], axis=1))  # fmt: skip
        out[f"{name}_obs"], out[f"{name}_rew"], out[f"{name}_info"] = np.array(rows), np.array(rews), np.array(infos)
        venv.close()
    return out


def compare(reference: Mapping[str, np.ndarray], recording: Mapping[str, np.ndarray]) -> float:
    """Print the largest absolute difference per array of two recordings; returns the largest of
    all (inf where a shape differs or an array is missing)."""
    worst = 0.0
    for key in sorted(reference):
        a, b = reference[key], recording.get(key)
        diff = np.inf if b is None or a.shape != b.shape else float(np.max(np.abs(a.astype(np.float64) - b)))
        worst = max(worst, diff)
        print(f"{key:12s} shape {None if b is None else b.shape}  max |diff| = {diff:.3g}")
    return worst
