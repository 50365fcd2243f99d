"""Timing of the peer quadrotor envs (RotorPy, crazyflow) where they install (``quad-env bench-peers``).

The peers are not dependencies of quad_env (crazyflow pulls in JAX; RotorPy pins its own torch and
gymnasium): they run in a separate virtual environment. Each figure is the median over ``repeats``
timed runs of env steps per second (steps of the batch times its size), one process, after a
warm-up that absorbs JIT compilation; actions are a constant hover-ish command.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np

os.environ.setdefault("SCIPY_ARRAY_API", "1")  # crazyflow refuses to load after scipy without it


def median_rate(step: Callable[[], None], n_per_call: int, calls: int, repeats: int) -> float:
    """Median env steps/s of ``step`` (``n_per_call`` env steps each) over ``repeats`` runs of ``calls``."""
    for _ in range(max(3, calls // 10)):  # warm up (JIT, caches)
        step()
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            step()
        rates.append(n_per_call * calls / (time.perf_counter() - t0))
    return statistics.median(rates)


def rotorpy_rows(sizes: list[int], calls: int, repeats: int) -> list[tuple[str, int, float]]:
    import torch
    from rotorpy.learning.quadrotor_environments import QuadrotorEnv
    from rotorpy.vehicles.crazyflie_params import quad_params

    torch.set_num_threads(1)
    rows = []
    for n in sizes:
        x0 = {
            "x": torch.zeros(n, 3).double(),
            "v": torch.zeros(n, 3).double(),
            "q": torch.tensor([0, 0, 0, 1]).repeat(n, 1).double(),
            "w": torch.zeros(n, 3).double(),
            "wind": torch.zeros(n, 3).double(),
            "rotor_speeds": torch.full((n, 4), 1788.53).double(),
        }
        env = QuadrotorEnv(
            n,
            initial_states=x0,
            control_mode="cmd_motor_speeds",
            quad_params=quad_params,
            max_time=(calls * (repeats + 1)) / 100 + 1.0,
            sim_rate=100,
            render_mode="None",
        )  # fmt: skip  (an episode outlasts the timing)
        env.reset()
        action = np.zeros((n, 4), dtype=np.float32)

        def step(env=env, action=action) -> None:
            env.step(action)

        rows.append(("RotorPy QuadrotorEnv (100 Hz, cmd_motor_speeds)", n, median_rate(step, n, calls, repeats)))
        env.close()
    return rows


def crazyflow_rows(sizes: list[int], calls: int, repeats: int) -> list[tuple[str, int, float]]:
    import crazyflow  # noqa: F401 - registers the ids
    import gymnasium as gym
    import jax
    from crazyflow.sim import Sim

    rows = []
    sim = Sim(freq=500)
    sim.reset()
    cmd = np.zeros((1, 1, 4), dtype=np.float32)
    cmd[..., 3] = 0.3  # collective thrust-ish command; the figure is the sim's speed, not its flight

    def sim_step() -> None:
        sim.attitude_control(cmd)  # the default control mode (roll, pitch, yaw, thrust)
        sim.step(10)  # 500 Hz physics, 50 Hz env step
        jax.block_until_ready(sim.data.states.pos)

    try:
        rows.append(("crazyflow Sim, bare single world (500 Hz, 10 substeps)", 1,
                     median_rate(sim_step, 1, calls, repeats)))  # fmt: skip
    except Exception as exc:
        print(f"crazyflow Sim: {type(exc).__name__}: {exc}")
    for n in sizes:
        env = gym.make_vec("DroneReachPos-v0", num_envs=n, freq=50)
        env.reset(seed=0)
        action = np.zeros(env.action_space.shape, dtype=np.float32)

        def step(env=env, action=action) -> None:
            obs, *_ = env.step(action)
            jax.block_until_ready(obs) if not isinstance(obs, np.ndarray | dict) else None

        rows.append(("crazyflow DroneReachPos-v0 make_vec (50 Hz)", n, median_rate(step, n, calls, repeats)))
        env.close()
    return rows


def peer_rows(
    sizes: Sequence[int], crazyflow_sizes: Sequence[int], calls: int, repeats: int
) -> list[tuple[str, int, float]]:
    """(peer, N, env steps/s) of every peer that installs; one that does not, or fails, is said and skipped."""
    rows: list[tuple[str, int, float]] = []
    for name, fn, n in (("rotorpy", rotorpy_rows, sizes), ("crazyflow", crazyflow_rows, crazyflow_sizes)):
        try:
            rows += fn(list(n), calls, repeats)
        except ImportError as exc:
            print(f"{name}: not installed ({exc})")
        except Exception as exc:  # report and go on with the other peer
            print(f"{name}: failed ({type(exc).__name__}: {exc})")
    return rows
