"""Named learning experiments: train, evaluate on the fixed evaluation seeds, print one table row.

    python scripts/experiments.py direct-linear --seeds 1
    python scripts/experiments.py direct-linear --timesteps 3000000 --set ppo.learning_rate=1e-3
    python scripts/experiments.py --list

Each experiment is a set of :class:`agents.config.TrainConfig` overrides on top of
:data:`BASE` (the direct-mode defaults); ``--set key=value`` (YAML values, ``ppo.`` and
``env_kwargs.`` prefixes reach into those mappings) changes one more thing. Results go to
``runs/experiments/<name>.jsonl`` (one line per training seed) and the row printed at the end is
the one that goes into ``docs/agent-experiments.md``. Direct experiments are evaluated on the
nominal figure-8, residual ones (``"mode": "residual"``: trained on ``randomized``) on the
headline suite; ``--jobs 2`` trains two seeds at a time.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from benchmark import AGENT_KINDS

from agents.config import TrainConfig
from agents.policy import load_policy
from agents.train import train
from quad_env.evaluation import evaluate, mean_ci95

#: What every experiment shares: Track-v1 and the direct-mode defaults of agents.config.MODE_DEFAULTS
#: (nominal, the batched env with N = 256 and 2 env threads, no observer, no integral) and
#: agents/hyperparams/ppo_direct.yml; an experiment overrides from there.
BASE = {"env_id": "quad_env/Track-v1", "mode": "direct", "eval_freq": 0, "checkpoint_freq": 0}
# 4 Adam steps per rollout; the entropy bonus below
_OLD_PPO = {"n_steps": 32, "batch_size": 8192, "n_epochs": 4, "learning_rate": 3e-4, "ent_coef": 0.005}
#: What the direct experiments recorded before the isotropic default ran with: N = 256 and the
#: entropy bonus 0.005 (the rows recorded before that bonus say to add --set ppo.ent_coef=0).
_PREV = {"n_envs": 256, "ppo": {"ent_coef": 0.005}}
#: The isotropic residual actor on a fast and a slow estimate (the round of docs/agent-experiments.md
#: "Four estimate gains"); its experiments add what they change.
_TWO = {"mode": "residual", "total_timesteps": 2_000_000, "actor_inputs": "isotropic", "observer_taus": (0.5, 1.5)}
EXPERIMENTS: dict[str, dict] = {
    # Direct agents. The rows recorded before the isotropic default pin what they ran with (_PREV,
    # and the odd actor where it was the default), so they reproduce as recorded.
    # v1 reward, SB3's MlpPolicy with a 128 x 128 actor, 4 Adam steps per 8192-sample rollout
    "direct-mlp": {
        "total_timesteps": 3_000_000,
        "actor_inputs": "all",
        "actor_net": (128, 128),
        **_PREV,
        "ppo": _OLD_PPO,
    },
    # the same with a linear actor (MlpPolicy, pi = [])
    "direct-linear": {"total_timesteps": 3_000_000, "actor_inputs": "all", "actor_net": (), **_PREV, "ppo": _OLD_PPO},
    # linear actor, 20 Adam steps per rollout (4 minibatches x 5 epochs) at lr 1e-3
    "direct-linear-lr": {"total_timesteps": 3_000_000, "actor_inputs": "all", "actor_net": (), **_PREV},
    # bias-free linear actor on the RMS-scaled observation (zero in, zero out; the previous default)
    "direct-odd": {"total_timesteps": 3_000_000, "actor_inputs": "odd", **_PREV},
    # the odd actor with one x/y gain and one z gain per observation block (the plant's symmetry)
    "direct-odd-isotropic": {"total_timesteps": 3_000_000, "actor_inputs": "odd_isotropic", **_PREV},
    # the odd actor on Hover-v1 (reach and hold the set point from the perturbed start)
    "direct-odd-hover": {"total_timesteps": 3_000_000, "env_id": "quad_env/Hover-v1", "actor_inputs": "odd", **_PREV},
    # the odd actor trained on domain randomisation, with the observer's 1.5 s estimate in its observation
    "direct-odd-randomized": {
        "total_timesteps": 6_000_000,
        "scenario": "randomized",
        "observer_taus": (1.5,),
        "actor_inputs": "odd",
        **_PREV,
    },
    # the direct default: the isotropic actor with N = 512 (16384-sample rollouts), entropy bonus 0.01
    "direct-isotropic": {"total_timesteps": 3_000_000},
    # the same on Hover-v1
    "direct-isotropic-hover": {"total_timesteps": 3_000_000, "env_id": "quad_env/Hover-v1"},
    # Residual agents (mode residual: trained on `randomized`, evaluated on the headline suite; the
    # rows of docs/agent-experiments.md name the batched-env settings they ran with).
    # the structured default: linear map on the 1.5 s estimate, zero-initialised
    "residual-linear": {"mode": "residual", "total_timesteps": 500_000},
    # the same, starting from the hand observer's gains (the untrained agent is the hand observer)
    "residual-linear-hand": {"mode": "residual", "total_timesteps": 500_000, "actor_init": "hand"},
    # linear map on a fast and a slow estimate, starting from the hand observer
    "residual-linear-hand-fast": {
        "mode": "residual",
        "total_timesteps": 500_000,
        "actor_init": "hand",
        "observer_taus": (0.5, 1.5),
    },
    # the general actor: linear on the estimates + 64x64 MLP on everything (incl. 4 steps of history)
    "residual-general": {
        "mode": "residual",
        "total_timesteps": 500_000,
        "actor_inputs": "general",
        "observer_taus": (0.5, 1.5),
    },
    # the same, starting from the hand observer
    "residual-general-hand": {
        "mode": "residual",
        "total_timesteps": 500_000,
        "actor_inputs": "general",
        "observer_taus": (0.5, 1.5),
        "actor_init": "hand",
    },
    # linear map on the estimates and the last 8 raw measurements (a learned FIR observer), hand start
    "residual-linear-fir-hand": {
        "mode": "residual",
        "total_timesteps": 500_000,
        "actor_init": "hand",
        "observer_taus": (0.5, 1.5),
        "history": 8,
    },
    # the linear actor with the x/y symmetry built in (one x/y gain and one z gain, no cross terms)
    "residual-isotropic": {"mode": "residual", "total_timesteps": 2_000_000, "actor_inputs": "isotropic"},
    # the gain-scheduled actor: dv = (W + G(phi)) d_hat, phi = 64x64 MLP of everything (history 4)
    "residual-scheduled": {
        "mode": "residual",
        "total_timesteps": 500_000,
        "actor_inputs": "scheduled",
        "observer_taus": (0.5, 1.5),
    },
    # isotropic gains scheduled by the observer's columns only (estimates, raw and applied history):
    # which of a fast and a slow estimate to trust, from how the plant answers the inputs
    "residual-scheduled-isotropic": {
        "mode": "residual",
        "total_timesteps": 2_000_000,
        "actor_inputs": "scheduled_isotropic",
        "observer_taus": (0.5, 1.5),
    },
    # the same starting at the hand observer (1.5 s estimate, G = b2), with less exploration
    "residual-scheduled-isotropic-hand": {
        "mode": "residual",
        "total_timesteps": 2_000_000,
        "actor_inputs": "scheduled_isotropic",
        "observer_taus": (0.5, 1.5),
        "actor_init": "hand",
        "log_std_init": -2.5,
    },
    # asymmetric actor-critic: the critic also reads the episode's plant parameters
    # the isotropic actor on a fast and a slow estimate (four gains: x/y and z of each)
    "residual-isotropic-two": {**_TWO},
    # the same from the split hand observer (fast x/y, slow z), less exploration
    "residual-isotropic-split-hand": {**_TWO, "actor_init": "hand_split", "log_std_init": -2.5},
    # a residual of the isotropic form on the tracking errors, the integral and both estimates:
    # it can retune the law's feedback (z damping against the start transient) with the estimates
    "residual-feedback-isotropic": {
        "mode": "residual",
        "total_timesteps": 2_000_000,
        "actor_inputs": "feedback_isotropic",
        "observer_taus": (0.5, 1.5),
    },
    # the same two actors trained on half domain randomisation, half the hard combination
    "residual-isotropic-two-mixture": {**_TWO, "scenario": "randomized_hard"},
    "residual-feedback-isotropic-mixture": {
        "mode": "residual",
        "total_timesteps": 2_000_000,
        "actor_inputs": "feedback_isotropic",
        "observer_taus": (0.5, 1.5),
        "scenario": "randomized_hard",
    },
    # ... with a tilt-margin penalty (training only): -20 max(0, tilt - 0.8 rad)^2 per step
    "residual-isotropic-two-mixture-tilt": {**_TWO, "scenario": "randomized_hard", "tilt_penalty": 20.0},
    # ... with the privileged critic (the episode's plant parameters)
    "residual-isotropic-two-mixture-privileged": {**_TWO, "scenario": "randomized_hard", "privileged_critic": True},
    # from the split hand observer, on the mixture
    "residual-isotropic-split-hand-mixture": {
        **_TWO,
        "actor_init": "hand_split",
        "log_std_init": -2.5,
        "scenario": "randomized_hard",
    },
    # from the split hand observer, on the mixture, with the tilt-margin penalty
    "residual-isotropic-split-hand-mixture-tilt": {
        **_TWO,
        "actor_init": "hand_split",
        "log_std_init": -2.5,
        "scenario": "randomized_hard",
        "tilt_penalty": 20.0,
    },
    # ... with a longer horizon (gamma 0.99: 2 s instead of 1 s)
    "residual-isotropic-two-mixture-gamma": {**_TWO, "scenario": "randomized_hard", "ppo": {"gamma": 0.99}},
    "residual-isotropic-privileged": {
        "mode": "residual",
        "total_timesteps": 2_000_000,
        "actor_inputs": "isotropic",
        "privileged_critic": True,
    },
    "residual-scheduled-isotropic-privileged": {
        "mode": "residual",
        "total_timesteps": 2_000_000,
        "actor_inputs": "scheduled_isotropic",
        "observer_taus": (0.5, 1.5),
        "privileged_critic": True,
    },
    "residual-scheduled-hand": {
        "mode": "residual",
        "total_timesteps": 500_000,
        "actor_inputs": "scheduled",
        "observer_taus": (0.5, 1.5),
        "actor_init": "hand",
    },
}
#: What the residual experiments ran with before the default became the two-estimate gSDE agent
#: (the 1.5 s estimate alone, log sigma_0 -1.5, Gaussian action noise): pinned in each, under its
#: own settings, so every recorded row reproduces as recorded.
_PREV_RESIDUAL = {"observer_taus": (1.5,), "log_std_init": -1.5, "ppo": {"use_sde": False}, "guard": False}
for _cfg in EXPERIMENTS.values():
    if _cfg.get("mode") == "residual":
        _ppo = {**_PREV_RESIDUAL["ppo"], **_cfg.get("ppo", {})}
        _cfg.update({**_PREV_RESIDUAL, **_cfg, "ppo": _ppo})
# Experiments recorded with the gSDE residual default, defined from the benchmark's agent kinds
# (one place for each configuration): the default trained on domain randomisation alone (hard held
# out) and the same on the randomized/hard mixture.
EXPERIMENTS["residual-isotropic-two-sde"] = {**AGENT_KINDS["residual_isotropic_two_sde"], "total_timesteps": 2_000_000}
EXPERIMENTS["residual-isotropic-two-mixture-sde"] = {**AGENT_KINDS["residual_isotropic_two"],
                                                     "total_timesteps": 2_000_000}  # fmt: skip
# the gSDE default started at the split hand observer
EXPERIMENTS["residual-isotropic-two-sde-split-hand"] = {**EXPERIMENTS["residual-isotropic-two-sde"],
                                                        "actor_init": "hand_split"}  # fmt: skip
#: Evaluation scenarios per mode (``--scenarios`` overrides).
EVAL_SCENARIOS = {"direct": ("nominal",), "residual": ("headline",)}


def _set(cfg: dict, assignment: str) -> None:
    key, _, value = assignment.partition("=")
    target, parts = cfg, key.split(".")
    for p in parts[:-1]:
        target = target.setdefault(p, {})
    parsed = yaml.safe_load(value)
    if isinstance(parsed, str):  # YAML 1.1 reads 1e-3 as a string
        with contextlib.suppress(ValueError):
            parsed = float(parsed)
    target[parts[-1]] = parsed


def _train_and_evaluate(cfg: dict, seed: int, out: str, name: str, scenarios: list[str], episodes: int,
                        sets: list[str], argv: list[str]) -> dict:  # fmt: skip
    """One training seed of an experiment and its evaluation (a process-pool job)."""
    config = TrainConfig(**{**cfg, "seed": seed, "runs_dir": out})
    t0 = time.perf_counter()
    run_dir = train(config, command=argv)
    wall = time.perf_counter() - t0
    policy = load_policy(run_dir / "final_model.zip")
    recs = evaluate(policy, name, scenarios, episodes, config.env_id, config.env_kwargs)
    per = {sc: [r for r in recs if r.scenario == sc] for sc in scenarios}
    return {"experiment": name, "seed": seed, "timesteps": config.total_timesteps, "wall_s": round(wall, 1),
            "rmse_cm": [round(100 * r.rmse, 2) for r in per[scenarios[0]]],
            "failed": [bool(r.failed) for r in per[scenarios[0]]],
            "reasons": [r.termination_reason for r in per[scenarios[0]]],
            "scenarios": {sc: {"rmse_cm": [round(100 * r.rmse, 2) for r in rr], "failed": sum(r.failed for r in rr)}
                          for sc, rr in per.items()},
            "run_dir": str(run_dir), "sets": sets}  # fmt: skip


def run(name: str, seeds: int, timesteps: int | None, sets: list[str], episodes: int, runs_dir: str,
        first_seed: int = 0, scenarios: list[str] | None = None, jobs: int = 1) -> dict:  # fmt: skip
    """Train ``seeds`` agents (seeds ``first_seed``, ...) of experiment ``name`` and evaluate each
    (``jobs`` at a time, in worker processes when > 1); returns the summary row."""
    from concurrent.futures import ProcessPoolExecutor

    from quad_env.scenarios import expand_scenarios

    cfg = copy.deepcopy(BASE)
    for key, value in EXPERIMENTS[name].items():
        if isinstance(value, dict):
            cfg[key] = {**cfg.get(key, {}), **value}
        else:
            cfg[key] = value
    if timesteps:
        cfg["total_timesteps"] = timesteps
    for s in sets:
        _set(cfg, s)
    scenarios = expand_scenarios(scenarios or EVAL_SCENARIOS[cfg["mode"]])
    out = Path(runs_dir) / "experiments"
    out.mkdir(parents=True, exist_ok=True)
    argv = [sys.executable, *sys.argv]
    seed_list = list(range(first_seed, first_seed + seeds))
    rows = []
    with ProcessPoolExecutor(jobs) if jobs > 1 else contextlib.nullcontext() as pool:
        n = len(seed_list)
        common = ([cfg] * n, seed_list, [str(out)] * n, [name] * n, [scenarios] * n, [episodes] * n, [sets] * n,
                  [argv] * n)  # fmt: skip
        results = pool.map(_train_and_evaluate, *common) if pool else map(_train_and_evaluate, *common)
        for row in results:
            print(json.dumps(row), flush=True)
            with open(out / f"{name}.jsonl", "a") as f:
                f.write(json.dumps(row) + "\n")
            rows.append(row)
    wall = np.mean([r["wall_s"] for r in rows])
    cells = []
    for sc in scenarios:
        m, ci = mean_ci95([float(np.mean(r["scenarios"][sc]["rmse_cm"])) for r in rows])
        fails = sum(r["scenarios"][sc]["failed"] for r in rows)
        cells.append(f"{sc} {m:.1f} ± {ci:.1f} cm" + (f" ({fails}/{episodes * seeds} failed)" if fails else ""))
    summary = (f"| {name} {' '.join(sets)} | {cfg['total_timesteps']:,} | {wall:.0f} s | {'; '.join(cells)} "
               f"({seeds} seeds) |")  # fmt: skip
    print(summary)
    return {"summary": summary, "rows": rows}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("name", nargs="?", choices=sorted(EXPERIMENTS))
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--first-seed", type=int, default=0, help="training seed of the first run")
    ap.add_argument("--timesteps", type=int, default=None)
    ap.add_argument("--episodes", type=int, default=10, help="evaluation seeds per scenario")
    ap.add_argument(
        "--scenarios",
        nargs="+",
        default=None,
        help="evaluation scenarios or suites (default: nominal for direct, headline for residual)",
    )
    ap.add_argument("--jobs", type=int, default=1, help="training seeds at a time (worker processes)")
    ap.add_argument("--set", action="append", default=[], help="key=value override (YAML value)")
    ap.add_argument("--runs-dir", default="runs")
    args = ap.parse_args(argv)
    if args.list or not args.name:
        for k, v in EXPERIMENTS.items():
            print(f"{k}: {v}")
        return
    run(
        args.name,
        args.seeds,
        args.timesteps,
        args.set,
        args.episodes,
        args.runs_dir,
        args.first_seed,
        args.scenarios,
        args.jobs,
    )


if __name__ == "__main__":
    main()
