"""Record (or compare) 500-step trajectories of the default env, ``hard``, ``payload`` and the vector env
(default and ``hard``, observations, rewards and info arrays).

A refactor that must not change behaviour is checked with it: record on the old code, compare on the
new one (bit for bit: the maximum absolute difference is printed and must be 0).

    quad-env fingerprint --write /tmp/before.npz
    quad-env fingerprint --compare /tmp/before.npz

The cases and actions: quad_env.bench.fingerprint.
"""

from __future__ import annotations

import sys

import numpy as np

from quad_env.bench.cli import parser
from quad_env.bench.fingerprint import compare, record


def main(argv: list[str] | None = None) -> int:
    p = parser(__doc__)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="FILE", help="write the recording to this .npz file")
    g.add_argument("--compare", help="compare with this recording; exit 1 on any difference")
    args = p.parse_args(argv)
    rec = record()
    if args.write:
        np.savez_compressed(args.write, **rec)
        print(f"wrote {args.write}: " + ", ".join(f"{k} {v.shape}" for k, v in rec.items()))
        return 0
    ref = np.load(args.compare)
    worst = compare({k: ref[k] for k in ref.files}, rec)
    print("bit-identical" if worst == 0.0 else f"DIFFERENT (max {worst:.3g})")
    return 0 if worst == 0.0 else 1


if __name__ == "__main__":
    sys.exit(main())
