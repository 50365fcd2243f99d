"""Train a PPO agent: a default agent kind, or a recorded configuration file.

    quad-env train --mode residual                    # the default residual agent (2M timesteps)
    quad-env train --mode direct                      # the default direct agent (3M timesteps)
    quad-env train --kind residual_mlp --seed 1       # another default kind (agents.registry.AGENTS)
    quad-env train --config agents/configs/direct-mlp.yaml   # a recorded configuration
    quad-env train --mode direct --set ppo.gamma=0.995 --set n_envs=256
    quad-env train --resume runs/<run>/checkpoints/rl_model_100000_steps.zip --timesteps 100000

Options left unset take the agent kind's settings (or the config file's). Each run writes
runs/{env}__{mode}__{seed}__{time}/ with its resolved config.yaml and command.txt (see
agents/train.py); TensorBoard: ``tensorboard --logdir runs``.
"""

from __future__ import annotations

import sys

from agents.config import TrainConfig, apply_override
from agents.registry import ACTORS, AGENTS
from agents.train import train
from quad_env.bench.cli import parser

_KIND = "the agent kind's"


def main(argv: list[str] | None = None) -> None:
    d = TrainConfig.__dataclass_fields__
    ap = parser(__doc__)
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--mode", choices=["residual", "direct"], default=None,
                     help="train the default agent of this mode (the kind of the same name)")  # fmt: skip
    src.add_argument("--kind", choices=list(AGENTS), default=None, help="train this default agent kind")
    src.add_argument("--config", default=None, metavar="FILE", help="train the resolved configuration in FILE")
    ap.add_argument("--env-id", default=None, help=f"registered env id (default {d['env_id'].default})")
    ap.add_argument("--timesteps", type=int, default=None, help=f"PPO timesteps (default: {_KIND} budget)")
    ap.add_argument("--seed", type=int, default=None, help="training seed (default 0)")
    ap.add_argument("--train-scenario", default=None, help=f"training scenario (default: {_KIND})")
    ap.add_argument("--actor", choices=list(ACTORS), default=None, help=f"actor architecture (default: {_KIND})")
    ap.add_argument("--n-envs", type=int, default=None, help=f"envs per rollout (default: {_KIND})")
    ap.add_argument("--observer-taus", type=float, nargs="*", default=None,
                    help=f"time constants [s] of the disturbance estimates (none given: no observer; "
                         f"default: {_KIND})")  # fmt: skip
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="any other TrainConfig field (YAML value; ppo.<arg> and env_kwargs.<arg> reach into "
                         "those mappings); may be repeated")  # fmt: skip
    ap.add_argument("--eval-freq", type=int, default=None,
                    help=f"timesteps between evaluations, 0: none (default {d['eval_freq'].default})")  # fmt: skip
    ap.add_argument(
        "--checkpoint-freq",
        type=int,
        default=None,
        help=f"timesteps between checkpoints, 0: none (default {d['checkpoint_freq'].default})",
    )
    ap.add_argument("--runs-dir", default=None, help=f"parent of the run directories (default {d['runs_dir'].default})")
    ap.add_argument("--resume", default=None, metavar="ZIP", help="checkpoint to continue from (same run directory)")
    ap.add_argument("--no-progress", action="store_true", help="no progress lines")
    args = ap.parse_args(argv)
    fields: dict = {}
    if args.config is not None:
        fields = TrainConfig.from_file(args.config).to_dict()
    elif args.kind or args.mode:
        fields["agent"] = args.kind or args.mode
    given = {"env_id": args.env_id, "total_timesteps": args.timesteps, "seed": args.seed,
             "scenario": args.train_scenario, "actor": args.actor, "n_envs": args.n_envs, "eval_freq": args.eval_freq,
             "checkpoint_freq": args.checkpoint_freq, "runs_dir": args.runs_dir,
             "observer_taus": None if args.observer_taus is None else tuple(args.observer_taus)}  # fmt: skip
    fields.update({k: v for k, v in given.items() if v is not None})
    if args.no_progress:
        fields["progress_bar"] = False
    for assignment in args.set:
        apply_override(fields, assignment)
    config = TrainConfig.from_dict(fields)
    run_dir = train(config, resume=args.resume, command=[sys.executable, *(argv if argv is not None else sys.argv)])
    print(run_dir)


if __name__ == "__main__":
    main()
