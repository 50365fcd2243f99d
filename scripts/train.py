"""Train a PPO agent: an agent kind (agents/kinds/*.yml, or a kind file's path), or a configuration file.

    quad-env train --kind residual                       # the default residual agent (2M timesteps)
    quad-env train --kind direct --seed 1                # the default direct agent (3M timesteps)
    quad-env train --config experiments/agents/direct-mlp.yaml   # a recorded configuration
    quad-env train --kind direct --set ppo.gamma=0.995 --set env.scenario=hard
    quad-env train --kind residual --print-config        # the kind's configuration as a file
    quad-env train --resume runs/<run>/checkpoints/rl_model_100000_steps.zip --timesteps 100000

Options left unset take the kind's (or the file's) values; ``--set section.key=value`` changes any
key of the sections env, actor, residual, ppo, run (docs/agents.md): a kind file sets the first four
in full, a configuration file (--config; what --print-config prints) is a kind and the keys it
changes. Everything is checked before
anything is built. ``--timesteps`` is rounded up to whole PPO rollouts (n_steps x n_envs), and the
run says so. A run writes runs/{env}__{kind}__{seed}__{time}/ (layout: agents/train.py).
"""

from __future__ import annotations

import sys

import yaml

from agents.command import FLAG_KEYS, configure, rounding_note
from agents.config import RunConfig
from agents.train import train
from quad_env.bench.cli import parser


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--kind", help="an agent kind of agents/kinds/ or a kind file (default: residual)")
    src.add_argument("--config", metavar="FILE", help="train the configuration in FILE")
    src.add_argument("--resume", metavar="ZIP", help="continue a run from this model or checkpoint, in its "
                     "folder with its config.yaml (--timesteps: how many more)")  # fmt: skip
    run = RunConfig()
    for flag, key in FLAG_KEYS.items():
        own = f"{getattr(run, key[4:])}, a run's own" if key.startswith("run.") else "the kind's"
        ap.add_argument(f"--{flag.replace('_', '-')}", type=str if key.startswith("env.") or flag == "runs_dir"
                        else int, help=f"sets {key} (default: the file's, else {own})")  # fmt: skip
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="any other key (a YAML value), e.g. ppo.gamma=0.995; may be repeated")  # fmt: skip
    ap.add_argument("--no-progress", action="store_true", help="no progress lines")
    ap.add_argument("--print-config", action="store_true", help="print the configuration (YAML) and exit")
    args = ap.parse_args(argv)
    sets = [*args.set, *(["run.progress_bar=false"] if args.no_progress else [])]
    try:
        config = configure(args.kind, args.config, args.resume, {k: getattr(args, k) for k in FLAG_KEYS}, sets)
    except (TypeError, ValueError, KeyError) as e:
        ap.error(str(e))
    if args.print_config:
        print(yaml.safe_dump(config.to_dict(), sort_keys=False), end="")
        return
    note = rounding_note(args.timesteps, config)
    if note:
        print(note, flush=True)
    print(train(config, resume=args.resume, command=["quad-env", "train", *(sys.argv[1:] if argv is None else argv)]))


if __name__ == "__main__":
    main()
