"""Speed benchmark: env steps/s and the cost of env.step against bare mj_step of the same model.

    python scripts/bench_speed.py            # quick (a few seconds per row)
    python scripts/bench_speed.py --steps 20000 --repeats 7

Every figure is the median over ``--repeats`` runs, measured in this process on this machine.
Per physics step ratio = (seconds per env.step / physics steps per env step) / (seconds per bare
``mj_step`` of the same model with the same integrator and no callback).
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import quad_env
from baselines import LinearErrorController


def bare_mj_step_seconds(model: mujoco.MjModel, n: int, repeats: int) -> float:
    data = mujoco.MjData(model)
    data.qpos[2] = 1.5
    data.qpos[3] = 1.0
    data.ctrl[:] = 0.25 * 0.5 * 9.81
    times = []
    for _ in range(repeats):
        mujoco.mj_resetData(model, data)
        data.qpos[3] = 1.0
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(model, data)
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def env_step_seconds(env: gym.Env, n: int, repeats: int, policy=None) -> float:
    times = []
    rng = np.random.default_rng(0)
    actions = (rng.uniform(-1, 1, (n, *env.action_space.shape)) * 0.02 * env.action_space.high).astype(np.float32)
    if env.unwrapped.layer.name in ("wrench", "rotors"):
        actions = np.repeat(env.unwrapped._neutral[None].astype(np.float32), n, 0)
    for _ in range(repeats):
        obs, _ = env.reset(seed=0)
        t0 = time.perf_counter()
        for k in range(n):
            a = actions[k] if policy is None else policy.predict(obs)[0]
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                obs, _ = env.reset()
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


CASES = {
    "Track-v0, default (exact law at every RK4 stage, sim_dt 5 ms)": {},
    "Track-v0, sampled law (law_dt = sim_dt = 5 ms)": {"layer_options": {"law": "sampled"}},
    "Track-v0, rotors layer (no law)": {"action_layer": "rotors"},
    "Track-v0, exact, sim_dt 10 ms": {"sim_dt": 0.01},
    "Track-v0, exact, scenario hard": {"scenario": "hard"},
}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000, help="env steps per timed run")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per figure (median)")
    args = ap.parse_args(argv)

    base_env = gym.make("quad_env/Track-v0")
    model = base_env.unwrapped.model
    rk4 = bare_mj_step_seconds(model, args.steps * 4, args.repeats)
    m_euler = mujoco.MjModel.from_xml_string(quad_env.physics.build_mjcf(quad_env.QuadParams(), 0.005))
    m_euler.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    euler = bare_mj_step_seconds(m_euler, args.steps * 4, args.repeats)
    print(f"bare mj_step, same model, RK4:   {1 / rk4:>10,.0f} physics steps/s ({rk4 * 1e6:.2f} us)")
    print(f"bare mj_step, same model, Euler: {1 / euler:>10,.0f} physics steps/s ({euler * 1e6:.2f} us)")
    print()
    print("| case | env steps/s | physics steps/env step | per-physics-step cost / bare RK4 mj_step |")
    print("|---|---:|---:|---:|")
    for name, kwargs in CASES.items():
        env = gym.make("quad_env/Track-v0", **kwargs)
        sec = env_step_seconds(env, args.steps, args.repeats)
        n_sub = env.unwrapped.n_substeps
        print(f"| {name} | {1 / sec:,.0f} | {n_sub} | {sec / n_sub / rk4:.2f} |")
    env = gym.make("quad_env/Track-v0")
    sec = env_step_seconds(env, args.steps, args.repeats, policy=LinearErrorController())
    print(f"| Track-v0, default + LinearErrorController.predict per step | {1 / sec:,.0f} | 4 | "
          f"{sec / 4 / rk4:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
