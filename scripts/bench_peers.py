"""Time the peer quadrotor envs where they install, for ``quad-env bench-speed --peers PYTHON``.

The peers are not dependencies of quad_env (crazyflow pulls in JAX; RotorPy pins its own torch
and gymnasium); put them in a separate virtual environment with quad_env and run this there::

    python3 -m venv /tmp/peers && /tmp/peers/bin/pip install -e . rotorpy crazyflow torch torchdiffeq roma \\
        stable-baselines3
    /tmp/peers/bin/quad-env bench-peers            # prints a markdown table
    quad-env bench-speed --peers /tmp/peers/bin/python   # the same, beside quad_env's

(RotorPy 3.0's batched env imports torch, torchdiffeq, roma and stable-baselines3 without
declaring them.) Each figure is the median over ``--repeats`` timed runs (quad_env.bench.peers).
"""

from __future__ import annotations

from quad_env.bench.cli import parser
from quad_env.bench.peers import peer_rows


def main(argv: list[str] | None = None) -> list[tuple[str, int, float]]:
    ap = parser(__doc__)
    ap.add_argument("--calls", type=int, default=200, help="batch steps per timed run")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per figure (median)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64], help="RotorPy vector sizes N")
    ap.add_argument("--crazyflow-sizes", type=int, nargs="+", default=[1, 64, 1024], help="crazyflow vector sizes N")
    args = ap.parse_args(argv)
    rows = peer_rows(args.sizes, args.crazyflow_sizes, args.calls, args.repeats)
    print("| peer | N | env steps/s |")
    print("|---|---:|---:|")
    for name, n, rate in rows:
        print(f"| {name} | {n} | {rate:,.0f} |")
    return rows


if __name__ == "__main__":
    main()
