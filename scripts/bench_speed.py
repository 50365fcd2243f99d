"""Speed benchmark: env steps/s and the cost of env.step against bare mj_step of the same model.

    quad-env bench-speed            # quick (a few seconds per row)
    quad-env bench-speed --steps 20000 --repeats 7

Every figure is the median over ``--repeats`` runs, measured in this process on this machine.
Per physics step ratio = (seconds per env.step / physics steps per env step) / (seconds per bare
``mj_step`` of the same model with the same integrator and no callback).
"""

from __future__ import annotations

from quad_env.bench.cli import parser
from quad_env.bench.speed import RESIDUAL_PPO_CONFIGS, physics_share, ppo_rows, single_rows, vector_vs_floor

PEERS = """Peers (RotorPy, crazyflow) are timed in the same run only with `--peers PYTHON`
(a separate virtual environment, see scripts/bench_peers.py); gym-pybullet-drones is not on PyPI.
"""


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--steps", type=int, default=3000, help="env steps per timed run")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per figure (median)")
    ap.add_argument("--vector", nargs="*", type=int, default=[1, 64, 1024], help="vector env sizes N")
    ap.add_argument("--threads", type=int, default=2, help="threads of the vector env and of mujoco.rollout")
    ap.add_argument("--vector-budget", type=int, default=200_000, help="env steps per timed vector/floor run")
    ap.add_argument("--ppo", type=int, default=0, help="also time PPO: timesteps per PPO_CONFIGS row")
    ap.add_argument("--ppo-only", action="store_true", help="only the PPO tables (with --ppo)")
    ap.add_argument("--peers", default=None, metavar="PYTHON",
                    help="a Python with rotorpy / crazyflow: time them here (bench_peers.py)")  # fmt: skip
    args = ap.parse_args(argv)
    if args.ppo_only:
        ppo_rows(args.ppo or 150_000)
        ppo_rows(args.ppo or 150_000, "residual", RESIDUAL_PPO_CONFIGS, "randomized")
        return
    print(PEERS)
    peers = run_peers(args.peers, args.repeats) if args.peers else []

    single = single_rows(args.steps, args.repeats)
    if args.vector:
        print(f"\n| vector env (exact law, {args.threads} threads; round-robin medians) | N | env steps/s | "
              "floor, one rollout call [env steps/s] | ratio | "
              "floor, one call per env step [env steps/s] | ratio |")  # fmt: skip
        print("|---|---:|---:|---:|---:|---:|---:|")
        rest = []
        for n in args.vector:
            r = vector_vs_floor(n, args.threads, args.repeats, args.vector_budget)
            print(f"| QuadVectorEnv | {n} | {r['vec']:,.0f} | {r['long']:,.0f} | {r['ratio_long']:.0%} | "
                  f"{r['per_step']:,.0f} | {r['ratio_per_step']:.0%} |")  # fmt: skip
            rest.append(f"N = {n}: {r['per_step_rest']:,.0f} ({r['ratio_per_step_rest']:.0%})")
        print(
            "\nfloors start from the env's reset states; the per-step floor started at exact rest (hover, zero "
            "rates; cheaper for MuJoCo) and the env's ratio to it: " + ", ".join(rest)
        )
        n = max(args.vector)
        path, share = physics_share(n, args.threads)
        print(f"\nQuadVectorEnv N = {n}: physics path {path!r}; {share:.0%} of step time in its physics section "
              "(cProfile, 40 steps); the rest is the Python around it (info, endings, autoreset)")  # fmt: skip
    if peers:
        print("\n| peer, measured in this run | N | env steps/s | quad_env Track-v2 default (N = 1) / peer |")
        print("|---|---:|---:|---:|")
        for name, n, rate in peers:
            print(
                f"| {name} | {n} | {rate:,.0f} | {single / rate:.1f}x |"
                if n == 1
                else f"| {name} | {n} | {rate:,.0f} | |"
            )
    if args.ppo:
        ppo_rows(args.ppo)
        ppo_rows(args.ppo, "residual", RESIDUAL_PPO_CONFIGS, "randomized")


def run_peers(python: str, repeats: int) -> list[tuple[str, int, float]]:
    """Rows (name, N, env steps/s) from ``scripts/bench_peers.py`` run by another Python."""
    import subprocess
    from pathlib import Path

    script = Path(__file__).with_name("bench_peers.py")
    proc = subprocess.run([python, str(script), "--repeats", str(repeats)], capture_output=True, text=True, check=False)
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


if __name__ == "__main__":
    main()
