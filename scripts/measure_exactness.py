"""Measure how exactly the env reproduces the linearised plant (the numbers in docs/theory.md).

    quad-env exactness

Table 1: random piecewise-constant v (2 s, tilts > 30 deg) flown open loop, deviation from the
exact integrator-chain prediction, for the exact law (v_z filtered or held) at several sim_dt and
for the sampled law at several periods. Table 2: the paper's error laws inside the exact loop
against the designed linear error ODE over 10 s (quad_env.bench.exactness).
"""

from __future__ import annotations

from quad_env.bench.cli import parser
from quad_env.bench.exactness import in_loop_rows, open_loop_rows, plot


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--sequences", type=int, default=3, help="random input sequences per row (max over them)")
    ap.add_argument("--plot", default=None, help="also write the convergence figure to this PNG")
    args = ap.parse_args(argv)
    table = open_loop_rows(list(range(args.sequences)))
    in_loop_rows()
    if args.plot:
        plot(table, args.plot)


if __name__ == "__main__":
    main()
