"""Train a PPO agent: a default agent kind, or a configuration file.

    quad-env train --kind residual                       # the default residual agent (2M timesteps)
    quad-env train --kind direct                         # the default direct agent (3M timesteps)
    quad-env train --kind residual_general --seed 1      # another default kind (agents.registry.AGENTS)
    quad-env train --config experiments/agents/direct-mlp.yaml   # a recorded configuration
    quad-env train --kind direct --set ppo.gamma=0.995 --set n_envs=256
    quad-env train --kind residual --print-config        # the resolved setting as a config file
    quad-env train --resume runs/<run>/checkpoints/rl_model_100000_steps.zip --timesteps 100000

Options left unset take the agent kind's settings (or the config file's). Every argument is checked
before anything is built: a wrong kind, field, ``--set`` key or scenario fails at once and leaves
no run folder. PPO trains whole rollouts of n_steps x n_envs timesteps: ``--timesteps`` is rounded
up to them, and the run says so. Each run writes runs/{env}__{kind}__{seed}__{time}/ with its
resolved config.yaml and command.txt (a command that reruns it; see agents/train.py);
TensorBoard: ``tensorboard --logdir runs``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from agents.config import TrainConfig, apply_override, check, resolve
from agents.registry import ACTORS, AGENTS
from agents.train import train
from quad_env.bench.cli import parser

_KIND = "the agent kind's"


def main(argv: list[str] | None = None) -> None:
    d = TrainConfig.__dataclass_fields__
    ap = parser(__doc__)
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--kind", choices=list(AGENTS), default=None,
                     help=f"train this default agent kind (default: {d['kind'].default})")  # fmt: skip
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
    ap.add_argument("--resume", default=None, metavar="ZIP",
                    help="continue a run from this model or checkpoint with the run's own config.yaml (into the same "
                         "run folder; --timesteps: how many more)")  # fmt: skip
    ap.add_argument("--no-progress", action="store_true", help="no progress lines")
    ap.add_argument("--print-config", action="store_true", help="print the resolved configuration (YAML) and exit")
    args = ap.parse_args(argv)
    fields: dict = {}
    try:
        if args.resume is not None:
            from agents.runs import config_from_run, run_dir_of

            if not Path(args.resume).is_file():
                ap.error(f"no saved model at {args.resume}")
            if args.kind or args.config:
                ap.error("--resume continues the run's own configuration: no --kind or --config with it")
            fields = config_from_run(run_dir_of(args.resume)).to_dict()
        elif args.config is not None:
            if not Path(args.config).is_file():
                ap.error(f"no configuration file {args.config}")
            fields = TrainConfig.from_file(args.config).to_dict()
        elif args.kind:
            fields["kind"] = args.kind
    except (TypeError, ValueError, KeyError, FileNotFoundError) as e:
        ap.error(str(e))
    given = {"env_id": args.env_id, "total_timesteps": args.timesteps, "seed": args.seed,
             "scenario": args.train_scenario, "actor": args.actor, "n_envs": args.n_envs, "eval_freq": args.eval_freq,
             "checkpoint_freq": args.checkpoint_freq, "runs_dir": args.runs_dir,
             "observer_taus": None if args.observer_taus is None else tuple(args.observer_taus)}  # fmt: skip
    fields.update({k: v for k, v in given.items() if v is not None})
    if args.no_progress:
        fields["progress_bar"] = False
    for assignment in args.set:
        apply_override(fields, assignment)
    try:
        config = resolve(TrainConfig.from_dict(fields))
        check(config)
    except (TypeError, ValueError, KeyError) as e:
        ap.error(str(e))
    if args.print_config:
        print(yaml.safe_dump(config.to_dict(), sort_keys=False), end="")
        return
    asked = fields.get("total_timesteps")
    if asked is not None and asked != config.total_timesteps:
        print(
            f"--timesteps {asked:,}: PPO trains whole rollouts of {config.ppo['n_steps']} steps x {config.n_envs} "
            f"envs, so this run trains {config.total_timesteps:,} timesteps (config.yaml says so)",
            flush=True,
        )
    command = ["quad-env", "train", *(sys.argv[1:] if argv is None else argv)]
    run_dir = train(config, resume=args.resume, command=command)
    print(run_dir)


if __name__ == "__main__":
    main()
