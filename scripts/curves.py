r"""Learning curves of training runs, with hand designs on the same evaluation seeds.

    quad-env curves runs/<run> [runs/<run> ...] --out results/curves

Reads each run's ``eval.csv`` (its periodic evaluations on the fixed evaluation seeds: ``run.eval_freq``
timesteps apart, ``run.eval_episodes`` seeds per scenario of ``run.eval_scenarios``), evaluates the
``--designs`` on the same seeds and scenarios, and writes ``curves.png`` (RMSE against timesteps and
against the training's wall time, one row per scenario, each kind's mean over its runs), ``curves.csv``
and ``command.txt``.
"""

from __future__ import annotations

from pathlib import Path

from agents.curves import CURVE_DESIGNS, design_lines, plot_curves, read_curve, write_curves_csv
from quad_env.bench.cli import check_controllers, command_line, parser
from quad_env.bench.reports import atomic_open


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("runs", nargs="+", metavar="RUN", help="training run folders (each with eval.csv)")
    ap.add_argument("--designs", nargs="*", default=list(CURVE_DESIGNS), metavar="NAME",
                    help="hand designs drawn as lines")  # fmt: skip
    ap.add_argument("--out", default="results/curves", help="output directory")
    args = ap.parse_args(argv)
    check_controllers(ap, args.designs)
    try:
        curves = [read_curve(r) for r in args.runs]
    except (FileNotFoundError, KeyError) as e:
        ap.error(str(e))
    import yaml

    episodes = {yaml.safe_load((Path(r) / "config.yaml").read_text())["run"]["eval_episodes"] for r in args.runs}
    if len(episodes) != 1:
        ap.error(f"the runs were evaluated on different numbers of seeds {sorted(episodes)}; give runs of one")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = design_lines(args.designs, curves, episodes.pop())
    plot_curves(curves, lines, out / "curves.png")
    write_curves_csv(curves, lines, out / "curves.csv")
    with atomic_open(out / "command.txt") as f:
        f.write(command_line("curves", argv) + "\n")
    print(f"wrote {out}/curves.png, curves.csv")


if __name__ == "__main__":
    main()
