"""The exactness measurement's tables (``quad-env exactness``; the numbers in docs/theory.md).

Table 1: random piecewise-constant v (2 s, tilts > 30 deg) flown open loop, deviation from the
exact integrator-chain prediction, for the exact law (v_z filtered or held) at several sim_dt and
for the sampled law at several periods. Table 2: the paper's error laws inside the exact loop
against the designed linear error ODE over 10 s. The measurement itself: quad_env.verification.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from scipy.linalg import expm

import quad_env  # noqa: F401
from baselines import LinearErrorController
from quad_env.verification import aggressive_snap_sequence, open_loop_deviation


def open_loop_rows(seeds: list[int]) -> list[tuple]:
    """Print table 1 (max over ``seeds`` per row); returns its rows for :func:`plot`."""
    header = "| law | v_z | sim_dt [ms] | law_dt [ms] | v_z std [m/s^2] | max xy dev / displacement"
    print(header + " | max z dev [m] | max tilt [deg] |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")  # fmt: skip
    cases = []
    for vz_std in (0.0, 1.0):
        for transition in ("filter", "hold"):
            for sim_dt in (0.02, 0.01, 0.005, 0.0025):
                cases.append(("exact", transition, sim_dt, None, vz_std))
    for law_dt in (0.001, 0.002, 0.004, 0.01):
        cases.append(("sampled", "filter", 0.0005, law_dt, 0.0))
    table = []
    for law, transition, sim_dt, law_dt, vz_std in cases:
        rel, z, tilt = [], [], []
        for seed in seeds:
            actions = aggressive_snap_sequence(seed, 100, 0.02, vz_std=vz_std)
            opts = {"vz_transition": transition}
            if law == "sampled":
                opts.update(law="sampled", law_dt=law_dt)
            env = gym.make("quad_env/Hover-v1", reset_noise_scale=0.0, sim_dt=sim_dt, layer_options=opts)
            d = open_loop_deviation(env, actions)
            rel.append(d.xy_relative)
            z.append(d.z_absolute)
            tilt.append(d.max_tilt_deg)
        ld = "-" if law_dt is None else f"{law_dt * 1e3:g}"
        print(f"| {law} | {transition} | {sim_dt * 1e3:g} | {ld} | {vz_std:g} | {max(rel):.2e} | {max(z):.2e} | "
              f"{min(tilt):.0f}-{max(tilt):.0f} |")  # fmt: skip
        table.append((law, transition, sim_dt, law_dt, vz_std, max(rel)))
    return table


def plot(table: list[tuple], path: str) -> None:
    """The convergence figure of table 1."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for transition, vz_std, style in (("filter", 0.0, "o-"), ("filter", 1.0, "s-"), ("hold", 1.0, "x--")):
        rows = [r for r in table if r[0] == "exact" and r[1] == transition and r[4] == vz_std]
        ax.loglog([r[2] * 1e3 for r in rows], [r[5] for r in rows], style,
                  label=f"exact law, v_z {transition}, v_z std {vz_std:g}")  # fmt: skip
    rows = [r for r in table if r[0] == "sampled"]
    ax.loglog([r[3] * 1e3 for r in rows], [r[5] for r in rows], "d-", label="sampled law (x-axis: law period)")
    ax.set(xlabel="sim_dt (exact) or law period (sampled) [ms]", ylabel="max xy deviation / displacement",
           title="flown vs integrator-chain prediction, 2 s, tilts > 30 deg")  # fmt: skip
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def in_loop_rows() -> None:
    """Print table 2."""
    print("\n| reference | max abs(e - e_designed) over 10 s [m] | initial speed error [m/s] |")
    print("|---|---:|---:|")
    c = LinearErrorController()
    b0, b1, b2, b3 = c.b
    a0, a1 = c.a
    Ax = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-b0, -b1, -b2, -b3]])
    Az = np.array([[0, 1], [-a0, -a1]])
    for reference in ("figure8", "circle", "lemniscate"):
        env = gym.make("quad_env/Track-v2", reference=reference, reset_noise_scale=0.0, action_layer=c.in_loop_layer())
        obs, _ = env.reset(seed=0)
        e0 = -obs.astype(np.float64)
        worst = 0.0
        for k in range(1, 501):
            _, _, _, _, info = env.step(np.zeros(3, np.float32))
            Ex, Ez = expm(Ax * k * 0.02), expm(Az * k * 0.02)
            pred = [Ex[0] @ e0[[0, 3, 6, 9]], Ex[0] @ e0[[1, 4, 7, 10]], Ez[0] @ e0[[2, 5]]]
            worst = max(worst, float(np.abs(info["reference_position"] - info["position"] - pred).max()))
        print(f"| {reference} | {worst:.1e} | {np.linalg.norm(e0[3:6]):.2f} |")
