"""Train a PPO agent (direct or residual) on a quad_env task.

    python scripts/train.py --mode residual --scenario randomized --timesteps 200000 --seed 0
    python scripts/train.py --mode direct --env-id quad_env/Hover-v1 --timesteps 50000
    python scripts/train.py --resume runs/<run>/checkpoints/rl_model_100000_steps.zip --timesteps 100000

Each run writes runs/{env}__{mode}__{seed}__{time}/ (see agents/train.py); TensorBoard:
``tensorboard --logdir runs``.
"""

from __future__ import annotations

import argparse
import sys

from agents.config import TrainConfig
from agents.train import train


def main(argv: list[str] | None = None) -> None:
    d = TrainConfig()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env-id", default=d.env_id)
    ap.add_argument("--mode", choices=["residual", "direct"], default=d.mode)
    ap.add_argument("--scenario", default=None, help="training scenario (default per mode: MODE_DEFAULTS)")
    ap.add_argument("--timesteps", type=int, default=d.total_timesteps)
    ap.add_argument("--seed", type=int, default=d.seed)
    ap.add_argument("--n-envs", type=int, default=None, help="envs (default per mode)")
    ap.add_argument("--vec-env", choices=["dummy", "subproc", "quad"], default=None, help="(default per mode)")
    ap.add_argument("--env-threads", type=int, default=None, help="threads of the batched env (default per mode)")
    ap.add_argument("--integral", action=argparse.BooleanOptionalAction, default=None,
                    help="position-error integral in the observation (default per mode)")  # fmt: skip
    ap.add_argument(
        "--observer-taus",
        type=float,
        nargs="*",
        default=None,
        help="time constants [s] of the disturbance estimates in the observation (none given: off; default per mode)",
    )
    ap.add_argument(
        "--actor-inputs",
        choices=["auto", "disturbance", "all"],
        default=d.actor_inputs,
        help="what the actor reads (auto: the estimates for residual agents, all for direct)",
    )
    ap.add_argument(
        "--actor-net",
        type=int,
        nargs="*",
        default=None,
        help="actor hidden widths (none given: a linear actor; option absent: the YAML's)",
    )
    ap.add_argument("--log-std-init", type=float, default=None, help="initial log std of the policy")
    ap.add_argument("--residual-penalty", type=float, default=d.residual_penalty)
    ap.add_argument("--eval-freq", type=int, default=d.eval_freq)
    ap.add_argument("--eval-episodes", type=int, default=d.eval_episodes)
    ap.add_argument("--checkpoint-freq", type=int, default=d.checkpoint_freq)
    ap.add_argument("--runs-dir", default=d.runs_dir)
    ap.add_argument("--resume", default=None, help="checkpoint .zip to continue from (same run directory)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    taus = None if args.observer_taus is None else tuple(args.observer_taus)
    config = TrainConfig(
        env_id=args.env_id, mode=args.mode, scenario=args.scenario, total_timesteps=args.timesteps, seed=args.seed,
        n_envs=args.n_envs, vec_env=args.vec_env, env_threads=args.env_threads, integral=args.integral,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes, checkpoint_freq=args.checkpoint_freq, runs_dir=args.runs_dir,
        progress_bar=not args.no_progress, observer_taus=taus, actor_inputs=args.actor_inputs,
        log_std_init=args.log_std_init, actor_net=None if args.actor_net is None else tuple(args.actor_net),
        residual_penalty=args.residual_penalty,
    )  # fmt: skip
    run_dir = train(config, resume=args.resume, command=[sys.executable, *(argv if argv is not None else sys.argv)])
    print(run_dir)


if __name__ == "__main__":
    main()
