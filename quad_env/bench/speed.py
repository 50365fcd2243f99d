"""Speed measurements of the env against bare MuJoCo (``quad-env bench-speed`` prints them):
the bare ``mj_step`` floors, the single env on both of its step paths, the vector env against
``mujoco.rollout`` floors, the law's own cost, PPO's training rate.

Every figure is the median over runs measured in this process on this machine; ratios are
taken round by round against a floor timed in the same round, so all see the same machine state.
"""

from __future__ import annotations

import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import quad_env
from baselines import LinearErrorController
from quad_env.physics import installed_control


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
        actions = np.repeat(env.unwrapped.layer.neutral_action()[None].astype(np.float32), n, 0)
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


def single_vs_floor(steps: int, rounds: int) -> dict[str, float]:
    """Per-round ratios (cost per physics step / bare RK4 ``mj_step``) of the default single env
    through gymnasium's wrappers, on its compiled step program and on its Python path (a twin
    whose program is released), interleaved with the floor so all see the same machine state."""
    envs = {"program": gym.make("quad_env/Track-v2"), "python": gym.make("quad_env/Track-v2")}
    envs["python"].unwrapped.release_program()
    model = envs["program"].unwrapped.model
    out: dict[str, list[float]] = {k: [] for k in envs}
    for _ in range(rounds):
        floor = bare_mj_step_seconds(model, 4 * steps, 1)
        for name, env in envs.items():
            out[name].append(env_step_seconds(env, steps, 1) / env.unwrapped.n_substeps / floor)
    return {k: statistics.median(v) for k, v in out.items()}


def _start_states(model: mujoco.MjModel, n: int, start: str) -> np.ndarray:
    """(n, nstate) full-physics start states of the floor's rollouts.

    ``"env"``: the vector env's own reset states (Track-v2, seeds 0..n-1, as ``_vector_timer``
    resets it): small tilts, velocities and body rates. ``"rest"``: exact hover attitude at zero
    velocity and zero body rates, where MuJoCo's step is usually cheaper (5-18 % faster in six of
    seven runs here, 2 % slower in one), so a floor started there overstates the bare physics speed
    of the states an env visits.
    """
    from quad_env.env import QuadEnv

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = np.zeros((n, mujoco.mj_stateSize(model, spec)))
    if start == "rest":
        d = mujoco.MjData(model)
        d.qpos[2], d.qpos[3] = 1.5, 1.0
        mujoco.mj_getState(model, d, out[0], spec)
        out[1:] = out[0]
        return out
    env = QuadEnv()
    for i in range(n):
        env.reset(seed=i)
        mujoco.mj_getState(env.model, env.data, out[i], spec)
    return out


def _floor_timer(n: int, n_steps: int, threads: int, per_call: int | None = None, start: str = "env"):
    """A timer of bare ``mujoco.rollout``: n copies of the same model, no callback, the rotors
    at constant hover thrust, started from :func:`_start_states` (``start``).

    ``per_call=None``: one call of ``n_steps`` physics steps; otherwise calls of ``per_call`` steps
    (the env's granularity: one call per env step), each starting from the last call's states.
    Every timed run starts from the same states, so each does the same work.
    """
    from mujoco import rollout

    from quad_env.params import QuadParams

    model = gym.make("quad_env/Track-v2").unwrapped.model
    datas = [mujoco.MjData(model) for _ in range(threads)]
    init = _start_states(model, n, start)
    ctrl = np.full((n, n_steps, model.nu), QuadParams().hover_thrust / 4.0)
    r = rollout.Rollout(nthread=threads)
    models = [model] * n
    spec = int(mujoco.mjtState.mjSTATE_CTRL)

    def timed() -> float:
        t0 = time.perf_counter()
        if per_call is None:
            r.rollout(models, datas, init, ctrl)
        else:
            x, c = init.copy(), np.ascontiguousarray(ctrl[:, :per_call])
            out = np.zeros((n, per_call, init.shape[1]))
            for _ in range(n_steps // per_call):
                r.rollout(models, datas, x, c, control_spec=spec, nstep=per_call, state=out, skip_checks=True)
                x[:] = out[:, -1]
        return n * n_steps / (time.perf_counter() - t0)

    return timed, r


def _vector_timer(n: int, steps: int, threads: int):
    from quad_env.vector import QuadVectorEnv

    venv = QuadVectorEnv(n, threads=threads)
    venv.reset(seed=0)
    acts = np.zeros((n, 3), np.float32)

    def timed() -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            venv.step(acts)
        return n * steps / (time.perf_counter() - t0)

    return timed, venv


def vector_vs_floor(n: int, threads: int, repeats: int, budget: int = 200_000) -> dict[str, float]:
    """Round-robin medians of the vector env against bare-rollout floors (env steps/s).

    Each round times the floors and then the vector env over ~``budget`` env steps each, so all
    see the same machine state; the floors run 4 physics steps per env step like the env and start
    from the env's own reset states: ``long`` as one rollout call over the whole budget,
    ``per_step`` as one call per env step (the granularity an env stepped by an agent has; its
    per-call cost is part of the floor). ``per_step_rest`` is the per-step floor started at exact
    rest (the floor of earlier runs; see :func:`_start_states`). Returns the medians ``vec``,
    ``long``, ``per_step``, ``per_step_rest`` and the per-round ratio medians ``ratio_long``,
    ``ratio_per_step``, ``ratio_per_step_rest``.
    """
    steps = max(20, min(20_000, budget // n))
    timers = {
        "long": _floor_timer(n, 4 * steps, threads),
        "per_step": _floor_timer(n, 4 * steps, threads, per_call=4),
        "per_step_rest": _floor_timer(n, 4 * steps, threads, per_call=4, start="rest"),
        "vec": _vector_timer(n, steps, threads),
    }
    for timed, _ in timers.values():
        timed()  # warm up (compilation, caches)
    rates: dict[str, list[float]] = {k: [] for k in timers}
    for _ in range(repeats):
        for k, (timed, _) in timers.items():
            rates[k].append(timed() / (1 if k == "vec" else 4))
    for _, closer in timers.values():
        closer.close()
    med = statistics.median
    out = {k: med(v) for k, v in rates.items()}
    for k in ("long", "per_step", "per_step_rest"):
        out[f"ratio_{k}"] = med([a / b for a, b in zip(rates["vec"], rates[k], strict=True)])
    return out


#: PPO configurations timed by ``--ppo``: (vec env kind, N envs, n_steps, batch size, epochs, env threads,
#: torch threads). The first row is the old default path (DummyVecEnv over 4 envs).
PPO_CONFIGS = [
    ("dummy", 4, 1024, 512, 10, 1, 1),
    ("quad", 64, 64, 2048, 5, 1, 1),
    ("quad", 256, 64, 4096, 5, 1, 1),
    ("quad", 256, 32, 8192, 4, 2, 1),
    ("quad", 256, 32, 8192, 4, 2, 2),
    ("quad", 512, 32, 16384, 4, 2, 2),
    ("quad", 512, 32, 16384, 4, 2, 1),
    ("quad", 256, 32, 2048, 5, 2, 1),
    ("quad", 512, 32, 2048, 5, 2, 1),  # the direct agents' default (agents/kinds/direct.yml)
]
#: The same for residual agents on domain randomisation (wind, lag, drag, noise, delay per episode).
RESIDUAL_PPO_CONFIGS = [
    ("dummy", 4, 1024, 512, 10, 1, 1),  # one process, four envs stepped one by one
    ("quad", 256, 32, 2048, 5, 2, 1),  # the residual agents' default (agents/kinds/residual.yml)
]


def _timed(fn, name: str, spent: dict):
    """``fn`` that adds its wall time to ``spent[name]``."""

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[name] += time.perf_counter() - t0

    return timed


def ppo_rows(timesteps: int, mode: str = "direct", configs: list | None = None, scenario: str = "nominal") -> None:
    """PPO timesteps/s end to end per configuration, with the shares of collection and update."""
    import torch

    from agents.config import TrainConfig
    from agents.runs import make_io, make_vec_env
    from agents.train import new_model

    print(
        f"\n| PPO ({mode}, Track-v2 {scenario}) | N | n_steps | batch | epochs | env / torch threads | timesteps/s | "
        "collection share | update share |"
    )
    print("|---|---:|---:|---:|---:|---|---:|---:|---:|")
    for kind, n, n_steps, batch, epochs, env_threads, torch_threads in configs or PPO_CONFIGS:
        torch.set_num_threads(torch_threads)
        cfg = TrainConfig.of(mode, {"ppo.n_envs": n, "env.vec_env": kind, "env.scenario": scenario,
                                    "env.threads": env_threads, "ppo.n_steps": n_steps, "ppo.batch_size": batch,
                                    "ppo.n_epochs": epochs})  # fmt: skip
        _, meta = make_io(cfg)
        model, venv = new_model(cfg, make_vec_env(cfg), meta)
        spent = {"collect_rollouts": 0.0, "train": 0.0}
        for name in spent:
            setattr(model, name, _timed(getattr(model, name), name, spent))
        model.learn(total_timesteps=n * n_steps)  # warm-up: compilation, first allocations
        spent.update(dict.fromkeys(spent, 0.0))
        start, t0 = model.num_timesteps, time.perf_counter()
        model.learn(total_timesteps=max(timesteps, 2 * n * n_steps), reset_num_timesteps=False)
        wall = time.perf_counter() - t0
        venv.close()
        rate = (model.num_timesteps - start) / wall
        print(
            f"| {kind} | {n} | {n_steps} | {batch} | {epochs} | {env_threads} / {torch_threads} | {rate:,.0f} | "
            f"{spent['collect_rollouts'] / wall:.0%} | {spent['train'] / wall:.0%} |"
        )
    torch.set_num_threads(1)


def law_costs(n: int, rounds: int = 31) -> tuple[float, float]:
    """(us per compiled law evaluation in a numba loop, us of native callback per physics step).

    The loop figure is the best of 5 runs of ``n`` evaluations. The callback figure is the median
    over ``rounds`` of the difference between ``mj_step`` with and without the native callback,
    timed back to back from the same reset state (short runs, so the law stays in its envelope);
    one pair is too noisy on a shared machine (a single pair has come out negative).
    """
    import numba

    from quad_env import kernel as K
    from quad_env import native
    from quad_env.env import QuadEnv

    env = QuadEnv()
    env.reset(seed=0)
    layer, ph = env.layer, env.physics

    @numba.njit
    def loop(m, qpos, qvel, cmd, prm, ctrl, diag, counters):
        for i in range(m):
            K.law_stage(1e-3 * i, qpos, qvel, cmd, prm, ctrl, diag, counters)

    args = (ph.qpos.copy(), ph.qvel.copy(), layer.cmd.copy(), layer.ctx.prm, np.zeros(4), np.zeros(K.N_DIAG),
            np.zeros(K.N_COUNT))  # fmt: skip
    loop(10, *args)
    best = []
    for _ in range(5):
        t0 = time.perf_counter()
        loop(n, *args)
        best.append((time.perf_counter() - t0) / n * 1e6)

    steps = 2000

    def timed(cb) -> float:
        env.reset(seed=0)
        with installed_control(cb):
            t0 = time.perf_counter()
            mujoco.mj_step(env.model, env.data, steps)
        return (time.perf_counter() - t0) / steps * 1e6

    cb = native.callback()
    timed(cb)
    diffs = [timed(cb) - timed(None) for _ in range(rounds)]
    return min(best), statistics.median(diffs)


CASES = {
    "Track-v2, default (exact law at every RK4 stage, sim_dt 5 ms)": {},
    "Track-v2, sampled law (law_dt = sim_dt = 5 ms)": {"layer_options": {"law": "sampled"}},
    "Track-v2, rotors layer (no law)": {"action_layer": "rotors"},
    "Track-v2, exact, sim_dt 10 ms": {"sim_dt": 0.01},
    "Track-v2, exact, scenario hard": {"scenario": "hard"},
}


def single_rows(steps: int, repeats: int) -> float:
    """Print the bare floors, the law's cost and the single env's table; returns the default id's
    env steps/s (the peers' reference)."""
    base_env = gym.make("quad_env/Track-v2")
    model = base_env.unwrapped.model
    rk4 = bare_mj_step_seconds(model, steps * 4, repeats)
    m_euler = mujoco.MjModel.from_xml_string(quad_env.physics.build_mjcf(quad_env.QuadParams(), 0.005))
    m_euler.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    euler = bare_mj_step_seconds(m_euler, steps * 4, repeats)
    print(f"bare mj_step, same model, RK4:   {1 / rk4:>10,.0f} physics steps/s ({rk4 * 1e6:.2f} us)")
    print(f"bare mj_step, same model, Euler: {1 / euler:>10,.0f} physics steps/s ({euler * 1e6:.2f} us)")
    law, cb = law_costs(200_000)
    print(f"compiled law, one evaluation (numba loop): {law:.3f} us; native callback, per physics step "
          f"(4 evaluations + dispatch): {cb:.2f} us")  # fmt: skip
    print()
    print("| case | env steps/s | physics steps/env step | per-physics-step cost / bare RK4 mj_step |")
    print("|---|---:|---:|---:|")
    for name, kwargs in CASES.items():
        env = gym.make("quad_env/Track-v2", **kwargs)
        sec = env_step_seconds(env, steps, repeats)
        n_sub = env.unwrapped.n_substeps
        print(f"| {name} | {1 / sec:,.0f} | {n_sub} | {sec / n_sub / rk4:.2f} |")
        if name.startswith("Track-v2, default"):
            single = 1 / sec
    env = gym.make("quad_env/Track-v2")
    sec = env_step_seconds(env, steps, repeats, policy=LinearErrorController())
    print(f"| Track-v2, default + LinearErrorController.predict per step | {1 / sec:,.0f} | 4 | "
          f"{sec / 4 / rk4:.2f} |")  # fmt: skip
    ratios = single_vs_floor(steps, max(repeats, 5))
    print(
        f"\nThe single env's step, interleaved with the bare floor (median of per-round ratios, cost per physics "
        f"step / bare RK4 mj_step): compiled program {ratios['program']:.2f}, Python path "
        f"{ratios['python']:.2f} (the program is {1 - ratios['program'] / ratios['python']:.0%} faster)"
    )
    return single


def physics_share(n: int, threads: int, steps: int = 40) -> tuple[str, float]:
    """(physics path, fraction of QuadVectorEnv.step's time in its physics section) by cProfile.

    The physics section is ``_step_native`` on the native path (the compiled per-thread loops,
    which also hold the passes before and after the physics) or ``_physics_threads`` on the thread
    path (the pool's ``mj_step`` calls).
    """
    import cProfile
    import pstats

    from quad_env.vector import QuadVectorEnv

    venv = QuadVectorEnv(n, threads=threads)
    venv.reset(seed=0)
    acts = np.zeros((n, 3), np.float32)
    for _ in range(5):
        venv.step(acts)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(steps):
        venv.step(acts)
    prof.disable()
    path = venv.physics_path
    venv.close()
    stats = pstats.Stats(prof).stats  # {(file, line, name): (cc, nc, tottime, cumtime, callers)}
    key = "_step_native" if path == "native" else "_physics_threads"
    inside = sum(v[3] for k, v in stats.items() if key in k[2])
    total = sum(v[3] for k, v in stats.items() if k[2] == "step" and k[0].endswith("vector.py"))
    return path, inside / total


def vector_table(sizes: list[int], threads: int, repeats: int, budget: int) -> None:
    """Print the vector env against its floors per N, and the physics share at the largest N."""
    print(
        f"\n| vector env (exact law, {threads} threads; round-robin medians) | N | env steps/s | "
        "floor, one rollout call [env steps/s] | ratio | floor, one call per env step [env steps/s] | ratio |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    rest = []
    for n in sizes:
        r = vector_vs_floor(n, threads, repeats, budget)
        print(f"| QuadVectorEnv | {n} | {r['vec']:,.0f} | {r['long']:,.0f} | {r['ratio_long']:.0%} | "
              f"{r['per_step']:,.0f} | {r['ratio_per_step']:.0%} |")  # fmt: skip
        rest.append(f"N = {n}: {r['per_step_rest']:,.0f} ({r['ratio_per_step_rest']:.0%})")
    print("\nfloors start from the env's reset states; the per-step floor started at exact rest (hover, zero "
          "rates; cheaper for MuJoCo) and the env's ratio to it: " + ", ".join(rest))  # fmt: skip
    path, share = physics_share(max(sizes), threads)
    print(f"\nQuadVectorEnv N = {max(sizes)}: physics path {path!r}; {share:.0%} of step time in its physics section "
          "(cProfile, 40 steps); the rest is the Python around it (info, endings, autoreset)")  # fmt: skip


def run_peers(python: str, repeats: int) -> list[tuple[str, int, float]]:
    """Rows (name, N, env steps/s) of ``quad-env bench-peers`` run by another Python (one with the
    peers and quad_env installed: :mod:`quad_env.bench.peers`)."""
    import subprocess

    code = "from quad_env_scripts.bench_peers import main; main()"
    proc = subprocess.run([python, "-c", code, "--repeats", str(repeats)], capture_output=True, text=True,
                          check=False)  # fmt: skip
    rows = []
    for line in proc.stdout.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[1].isdigit():
            rows.append((cells[0], int(cells[1]), float(cells[2].replace(",", ""))))
        elif line and not line.startswith("|") and "warp" not in line:  # crazyflow's optional GPU backend
            print(f"peers: {line}")
    if proc.returncode != 0:
        print(f"peers: {python} exited {proc.returncode}: {proc.stderr[-500:]}")
    return rows


def peer_table(peers: list[tuple[str, int, float]], single: float) -> None:
    """Print the peers' rates beside quad_env's single env (``single`` env steps/s)."""
    print("\n| peer, measured in this run | N | env steps/s | quad_env Track-v2 default (N = 1) / peer |")
    print("|---|---:|---:|---:|")
    for name, n, rate in peers:
        print(
            f"| {name} | {n} | {rate:,.0f} | {single / rate:.1f}x |" if n == 1 else f"| {name} | {n} | {rate:,.0f} | |"
        )
