"""Speed benchmark: env steps/s and the cost of env.step against bare mj_step of the same model.

    quad-env bench-speed            # quick (a few seconds per row)
    quad-env bench-speed --steps 20000 --repeats 7

Every figure is the median over ``--repeats`` runs, measured in this process on this machine.
Per physics step ratio = (seconds per env.step / physics steps per env step) / (seconds per bare
``mj_step`` of the same model with the same integrator and no callback). Peers (RotorPy,
crazyflow) are timed in the same run only with ``--peers PYTHON`` (a separate virtual environment:
``quad-env bench-peers``); gym-pybullet-drones is not on PyPI.
"""

from __future__ import annotations

from quad_env.bench import speed
from quad_env.bench.cli import parser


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
                    help="a Python with rotorpy / crazyflow and quad_env: time them here (bench-peers)")  # fmt: skip
    args = ap.parse_args(argv)
    if not args.ppo_only:
        peers = speed.run_peers(args.peers, args.repeats) if args.peers else []
        single = speed.single_rows(args.steps, args.repeats)
        if args.vector:
            speed.vector_table(args.vector, args.threads, args.repeats, args.vector_budget)
        if peers:
            speed.peer_table(peers, single)
    if args.ppo or args.ppo_only:
        speed.ppo_rows(args.ppo or 150_000)
        speed.ppo_rows(args.ppo or 150_000, "residual", speed.RESIDUAL_PPO_CONFIGS, "randomized")


if __name__ == "__main__":
    main()
