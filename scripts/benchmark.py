"""The benchmark: train (or load) the default PPO agents, evaluate them with the baselines.

    quad-env benchmark                  # quick: the residual kinds, one seed each, the quick suite
    quad-env benchmark --full           # every agent kind, 5 training seeds, the full suite
    quad-env benchmark --agents runs/<run>/final_model.zip runs/<other>/final_model.zip   # no training

Writes ``results/<name>/``: ``benchmark.md`` (tables and the verdict), ``summary.csv``,
``episodes.csv``, ``episodes.npz``, plots, ``commands.txt`` and ``training.csv`` (wall time per run),
each file written atomically. ``results/<name>/cache/`` records every finished training run and
evaluation job as it finishes: rerunning with the same ``--out`` after a kill reuses them (keyed
by the training arguments, or by controller, scenario, seeds and the agent file's checksum) and
says what it reused.

Statistics: baselines are deterministic given the seed, so their 95 % CIs are over evaluation
episodes; agents are summarised per training seed first (mean RMSE over that seed's evaluation
episodes) and their CIs are over training seeds.
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.registry import AGENTS
from quad_env.bench.cli import check_agents, check_positive, check_scenarios, command_line, parser
from quad_env.bench.envelope import AXES
from quad_env.bench.evaluation import EpisodeRecord, eval_seeds
from quad_env.bench.jobs import Job, PolicySpec, controller_spec, run_jobs, run_parallel
from quad_env.bench.reports import atomic_open, plot_rmse_bars, read_records, to_markdown, write_results
from quad_env.bench.stats import mean_ci95, summarize
from quad_env.scenarios import SUITES, expand_scenarios

#: One row per design family at its tuned setting (the main table): the paper's law at the paper's
#: gains (the mission's reference point), the tuned observer design, the Kalman design from the
#: models alone, the adaptive Kalman bank, INDI, L1, SE(3), PID, and the in-loop law (the exactness
#: bound).
FAMILIES = ("linear_error", "linear_error_observer_tuned", "kalman", "kalman_adaptive", "indi", "l1", "se3", "pid",
            "linear_error_in_loop")  # fmt: skip
#: The variants and hand settings behind the families (the ablation table).
ABLATION = ("linear_error_observer", "linear_error_observer_fast", "linear_error_observer_split",
            "linear_error_observer_guarded", "linear_error_observer_split_guarded", "linear_error_observer_wide",
            "linear_error_integral", "kalman_adaptive_hand", "indi_hand", "l1_hand", "se3_rotorpy",
            "pid_px4")  # fmt: skip
BASELINES = FAMILIES + ABLATION
#: The hand settings whose breaking points are the tuning's robustness screen (quad_env.bench.tuning.STRESS):
#: the full envelope sweeps them beside the families.
SCREEN_REFERENCES = ("pid_px4", "se3_rotorpy")


@dataclass(frozen=True)
class Preset:
    seeds: int
    timesteps: dict[str, int]  # per agent kind (the kinds trained by default)
    scenarios: tuple[str, ...]
    episodes: int
    baselines: tuple[str, ...]
    crash_seeds: int = 0  # `hard` also over this many evaluation seeds, for its failure rates (0: not)
    generalization: bool = False  # also the held-out cells (quad_env_scripts.generalization.CELLS)
    envelope: tuple[int, int, tuple[str, ...] | None, dict | None] = (0, 0, None, None)
    # the envelope sweep (quad_env.bench.envelope) of the baselines and each agent kind's first training
    # seed: (evaluation seeds, bisection rounds, baselines or None for all, coarse grids per axis or
    # None); seeds 0: no sweep


#: The quick preset's envelope grids: three magnitudes per axis, inside, near and past where the
#: hand designs break.
COARSE_GRIDS = {"speed": (1.0, 1.5, 2.0), "rotor_lag": (0.0, 0.05, 0.1), "wind": (0.0, 15.0, 30.0),
                "payload": (0.0, 0.5, 1.0), "offset": (0.0, 2.5, 5.0), "noise": (0.0, 4.0, 16.0),
                "delay": (0.0, 2.0, 4.0)}  # fmt: skip
#: The agents trained by default: every kind of the registry (agents.registry.AGENTS).
KINDS = tuple(AGENTS)
#: The quick preset trains the residual kinds (500k timesteps, about 80 s each); the direct kinds
#: need their 3M timesteps (315 s beside the residual runs on 2 cores; 45 cm on the nominal figure-8 at 1M),
#: more than the quick job's whole 5 min, so only the full preset trains them.
PRESETS = {
    "quick": Preset(seeds=1, timesteps={"residual": 500_000, "residual_general": 500_000},
                    scenarios=SUITES["quick"], episodes=3, baselines=FAMILIES,
                    envelope=(1, 1, ("linear_error", "kalman_adaptive", "se3", "pid"), COARSE_GRIDS)),
    # the full suite and Neural-Fly's time-varying tunnel wind (its other conditions are in the suite)
    "full": Preset(seeds=5, timesteps={k: AGENTS[k].timesteps for k in KINDS},
                   scenarios=tuple(dict.fromkeys(SUITES["full"] + SUITES["neural_fly"])), episodes=10,
                   baselines=BASELINES, crash_seeds=100, generalization=True,
                   envelope=(5, 3, (*FAMILIES, *SCREEN_REFERENCES), None)),
}  # fmt: skip


def kind_config(kind: str, seed: int, timesteps: int, scenario: str | None, **kwargs: object):
    """The TrainConfig of one agent of ``kind`` (agents.registry.AGENTS), on ``scenario`` if given."""
    from agents.config import TrainConfig

    fields = {}
    if scenario is not None:
        fields["scenario"] = scenario
    return TrainConfig(kind=kind, seed=seed, total_timesteps=timesteps, **fields, **kwargs)


def _train_one(args: tuple) -> tuple[str, str, int, float]:
    """One training run (a process-pool or Ray task): returns (kind, model path, seed, wall time)."""
    kind, seed, timesteps, scenario, runs_dir = args
    os.environ["OMP_NUM_THREADS"] = "1"
    from agents.train import train

    cfg = kind_config(kind, seed, timesteps, scenario, runs_dir=runs_dir, progress_bar=True, eval_freq=0,
                  checkpoint_freq=0)  # fmt: skip
    t0 = time.perf_counter()
    rerun = [
        "quad-env",
        "train",
        "--kind",
        kind,
        "--seed",
        str(seed),
        "--timesteps",
        str(timesteps),
        "--runs-dir",
        runs_dir,
        "--eval-freq",
        "0",
        "--checkpoint-freq",
        "0",
        *(["--train-scenario", scenario] if scenario else []),
    ]
    run_dir = train(cfg, command=rerun)
    return kind, str(run_dir / "final_model.zip"), seed, time.perf_counter() - t0


def train_agents(kinds: list[str], seeds: int, timesteps: dict[str, int], scenario: str | None, runs_dir: str,
                 workers: int, backend: str = "process",
                 cache_dir: Path | None = None) -> list:  # fmt: skip
    """Train seeds x kinds agents (``kinds``: agents.registry.AGENTS names) as parallel tasks (local
    processes or Ray), the longest first; ``timesteps`` per kind; ``scenario`` None: each kind's own.
    Each run prints its progress lines.

    With ``cache_dir`` a finished run is recorded there as it finishes (model path and wall time,
    keyed by its training arguments); a rerun reuses the runs whose model is still on disk.
    """
    tasks = [(kind, seed, timesteps[kind], scenario, runs_dir) for seed in range(seeds) for kind in kinds]
    out: list = [None] * len(tasks)
    keys = [_train_key(t) for t in tasks]
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        for i, key in enumerate(keys):
            entry = cache_dir / f"train_{key}.json"
            if entry.exists():
                cached = json.loads(entry.read_text())
                if Path(cached[1]).exists():
                    out[i] = tuple(cached)
                    print(f"reused training run {cached[0]} seed {cached[2]}: {cached[1]}", flush=True)
    # the longest runs first: the short ones fill the other workers meanwhile
    todo = sorted((i for i, r in enumerate(out) if r is None), key=lambda i: -tasks[i][2])

    def done(k: int, result: tuple) -> None:
        kind, path, seed, wall = result
        print(f"trained {kind} seed {seed} in {wall:.0f} s -> {path}", flush=True)
        out[todo[k]] = result
        if cache_dir is not None:
            with atomic_open(cache_dir / f"train_{keys[todo[k]]}.json") as f:
                f.write(json.dumps(list(result)))

    if todo:
        run_parallel(_train_one, [tasks[i] for i in todo], backend, min(workers, len(todo)), on_done=done)
    return sorted(out, key=lambda x: (x[0], x[2]))


def _train_key(task: tuple) -> str:
    """The resolved training configuration (hyperparameter files included), without runs_dir and
    without the fields that hold the value their absence meant (``agents.config.LEGACY_DEFAULTS``:
    the same configuration as before they existed), with a residual's base at its tuned setting
    (``agents.wrappers.base_setting``); nested mappings by sorted keys, so the order a setting
    comes from (a YAML file or a kind) does not matter."""
    import hashlib
    import json

    from agents.config import LEGACY_DEFAULTS, resolve
    from agents.wrappers import base_setting

    kind, seed, timesteps, scenario, _ = task
    cfg = resolve(kind_config(kind, seed, timesteps, scenario))
    config = {k: v for k, v in cfg.to_dict().items()
              if k != "runs_dir" and not (k in LEGACY_DEFAULTS and v == LEGACY_DEFAULTS[k])}  # fmt: skip
    if cfg.mode == "residual" and base_setting(cfg.base):  # a re-tuned base is another training run
        config["base_kwargs"] = base_setting(cfg.base)
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=repr).encode()).hexdigest()[:24]


def agent_rows(records: list[EpisodeRecord], label: str, scenarios: list[str]) -> list[dict]:
    """Per-seed means, then mean and 95 % CI over training seeds, for agents named label/s<k>."""
    rows = []
    for scen in scenarios:
        per_seed: dict[str, list[EpisodeRecord]] = {}
        for r in records:
            if r.controller.startswith(label + "/") and r.scenario == scen:
                per_seed.setdefault(r.controller, []).append(r)
        if not per_seed:
            continue
        rmse = [np.mean([r.rmse for r in rs]) for rs in per_seed.values()]
        fail = [np.mean([r.failed for r in rs]) for rs in per_seed.values()]
        m, ci = mean_ci95(rmse)
        rows.append({"controller": label, "scenario": scen, "seeds": len(rmse), "rmse": m, "rmse_ci": ci,
                     "failure_rate": float(np.mean(fail))})  # fmt: skip
    return rows


def summary_plot(records: list[EpisodeRecord], scenarios: list[str], path: Path) -> None:
    """Bars per baseline and per agent mode (agents: mean and 95 % CI over training seeds)."""
    bars: dict[str, dict[str, tuple[float, float]]] = {}
    for r in summarize([r for r in records if "/" not in r.controller]):
        bars.setdefault(r.controller, {})[r.scenario] = (r.rmse, r.rmse_ci)
    for label in dict.fromkeys(r.controller.split("/")[0] for r in records if "/" in r.controller):
        rows = agent_rows(records, label, scenarios)
        seeds = max((x["seeds"] for x in rows), default=0)
        bars[f"{label} ({seeds} seeds)"] = {x["scenario"]: (x["rmse"], x["rmse_ci"]) for x in rows}
    plot_rmse_bars(bars, scenarios, path, "position RMSE after 3 s (agents: mean and 95 % CI over training seeds)")


#: The main table's rows: the design families at their tuned settings, then the agent kinds.
TABLE_ROWS = (*FAMILIES, *(f"ppo_{k}" for k in KINDS))
#: The README's rows: the paper's law, the tuned designs, the classic controllers, the agent kinds.
README_ROWS = ("linear_error", "linear_error_observer_tuned", "kalman", "kalman_adaptive", "indi", "se3", "pid",
               *(f"ppo_{k}" for k in KINDS if k != "direct"))  # fmt: skip


def combined_table(records: list[EpisodeRecord], scenarios: list[str], rows: Sequence[str] = TABLE_ROWS) -> str:
    """Markdown: a row per controller id (agents: ``ppo_<kind>``, its training seeds beside it), a
    column per scenario, RMSE [cm] mean ± 95 % CI (agents: over training seeds; controllers: over
    evaluation seeds) and the failure rate where not 0; ids without records are left out."""
    base = {(r.controller, r.scenario): r for r in summarize([r for r in records if "/" not in r.controller])}
    lines = ["| controller | " + " | ".join(scenarios) + " |", "|---|" + "---:|" * len(scenarios)]
    for name in rows:
        label = f"`{name}`"
        if name.startswith("ppo_"):
            agent = {x["scenario"]: x for x in agent_rows(records, name, scenarios)}
            if not agent:
                continue
            seeds = max(x["seeds"] for x in agent.values())
            cells = [(agent[s]["rmse"], agent[s]["rmse_ci"], agent[s]["failure_rate"]) if s in agent else None
                     for s in scenarios]  # fmt: skip
            label = f"{label} ({seeds} seeds)"
        else:
            cells = [(base[name, s].rmse, base[name, s].rmse_ci, base[name, s].failure_rate)
                     if (name, s) in base else None for s in scenarios]  # fmt: skip
            if all(c is None for c in cells):
                continue
        lines.append(f"| {label} | " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines)


#: Neural-Fly's real-flight numbers with this benchmark's statistic (``scripts/neural_fly_flight.csv``).
FLIGHT_FILE = Path(__file__).with_name("neural_fly_flight.csv")
#: The flight log's condition names -> this benchmark's scenarios.
FLIGHT_CONDITIONS = {"wind 8.5 + 2.4 sin(t)": "wind_sinusoidal_8.5_2.4"}


def flight_rows() -> dict[str, dict[str, float]]:
    """Neural-Fly's flights: method -> scenario -> position RMSE after 3 s [m]."""
    out: dict[str, dict[str, float]] = {}
    with open(FLIGHT_FILE) as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            scen = FLIGHT_CONDITIONS.get(row["condition"], row["condition"])
            out.setdefault(row["method"], {})[scen] = float(row["rmse_cm"]) / 100
    return out


def neural_fly_table(records: list[EpisodeRecord], rows: Sequence[str] = TABLE_ROWS) -> list[str]:
    """Markdown lines: the ``neural_fly`` suite's table (every evaluated design and agent), then
    Neural-Fly's own flights on the same figure-8 and tunnel winds as a scale reference."""
    scenarios = [s for s in SUITES["neural_fly"] if any(r.scenario == s for r in records)]
    if not scenarios:
        return []
    lines = [combined_table(records, scenarios, rows), "",
             "Neural-Fly's real flights (O'Connell et al., Science Robotics 2022: their released logs on this "
             "figure-8 in their wind tunnel, with this benchmark's statistic) -- **another vehicle in real air**, a "
             "scale reference, not a like-for-like comparison:", "",
             "| flight (Neural-Fly's logs) | " + " | ".join(scenarios) + " |",
             "|---|" + "---:|" * len(scenarios)]  # fmt: skip
    for method, by_scen in flight_rows().items():
        lines.append(f"| {method} | " + " | ".join(f"{100 * by_scen[s]:.1f}" if s in by_scen else "–"
                                                    for s in scenarios) + " |")  # fmt: skip
    return lines


def budget_table(trained: list, timesteps: dict[str, int], from_agents: bool) -> list[str]:
    """Markdown lines: each tuned design's study budget (``baselines/tuned/``) beside each agent
    kind's training budget, in env steps and wall time."""
    from baselines.tuning import SPACES, load

    lines = ["| design or agent | how | env steps | wall time [s] |", "|---|---|---:|---:|"]
    for name in SPACES:
        b = load(name)["budget"]
        lines.append(f"| `{name}` | TPE, {b['trials']} trials x {b['episodes_per_trial']} episodes, {b['workers']} "
                     f"workers | {b['env_steps']:,} | {b['wall_s']:.0f} |")  # fmt: skip
    for kind in dict.fromkeys(k for k, *_ in trained):
        walls = [w for k, _, _, w in trained if k == kind]
        steps = f"{timesteps[kind]:,}" if from_agents else "–"
        lines.append(f"| `ppo_{kind}` | PPO, {len(walls)} seed(s) | {steps} each | "
                     f"{np.nanmean(walls):.0f} each |")  # fmt: skip
    return lines


def crash_table(records: list[EpisodeRecord], n: int) -> list[str]:
    """Markdown rows: per controller (agents: per kind, each training seed's rate listed) the failed
    episodes of ``n`` seeds of one scenario and the RMSE [cm] of the episodes that flew."""
    lines = ["| controller | failed | failure rate | RMSE of the survivors [cm] |", "|---|---:|---:|---:|"]
    groups: dict[str, dict[str, list[EpisodeRecord]]] = {}
    for r in records:
        kind, _, seed = r.controller.partition("/")
        groups.setdefault(kind, {}).setdefault(seed, []).append(r)
    for kind, by_seed in groups.items():
        eps = [r for rs in by_seed.values() for r in rs]
        failed = sum(r.failed for r in eps)
        flew = [r.rmse for r in eps if not r.failed]
        rmse = f"{100 * np.mean(flew):.1f}" if flew else "–"
        if len(by_seed) > 1:
            per = ", ".join(f"{100 * np.mean([r.failed for r in rs]):.0f}" for _, rs in sorted(by_seed.items()))
            lines.append(f"| {kind} ({len(by_seed)} seeds × {n}) | {failed} of {len(eps)} | "
                         f"{failed / len(eps):.1%} (per seed: {per} %) | {rmse} |")  # fmt: skip
        else:
            lines.append(f"| {kind} | {failed} of {len(eps)} | {failed / len(eps):.0%} | {rmse} |")
    return lines


def _cell(c: tuple[float, float, float] | None) -> str:
    if c is None:
        return "–"
    m, ci, fail = c
    digits = 2 if m < 0.1 else 1
    text = f"{100 * m:.{digits}f}" + ("" if np.isnan(ci) else f" ± {100 * ci:.{digits}f}")
    return text + (f" ({fail:.0%} failed)" if fail > 0 else "")


#: Baselines that run at the physics rate (the law inside the RK4 loop): a reference, not a design an
#: agent at the agent rate could be; the verdict compares agents with the others.
PHYSICS_RATE = ("linear_error_in_loop",)


#: The smallest difference the verdict calls better or worse: a relative and an absolute floor
#: [m] (the larger applies); below it two designs are "level" however narrow their CIs.
MIN_DIFFERENCE = (0.02, 0.0005)


def _against(rows: list[dict], ref: dict[str, Any]) -> tuple[list[str], list[str], list[str], list[str]]:
    """(cells, better, level, worse): each agent row against the baseline row ``ref[scenario]``,
    better or worse where the 95 % CIs are apart *and* the means differ by at least
    :data:`MIN_DIFFERENCE` (2 % of the baseline's mean, at least 0.05 cm)."""
    rel, floor = MIN_DIFFERENCE
    cells, better, level, worse = [], [], [], []
    for x in rows:
        b = ref[x["scenario"]]
        cells.append(f"{x['scenario']} {100 * x['rmse']:.2f} vs {b.controller} {100 * b.rmse:.2f} cm"
                     + (f" ({x['failure_rate']:.0%} failed)" if x["failure_rate"] else ""))  # fmt: skip
        if np.isnan(x["rmse_ci"]):
            continue
        lo, hi = x["rmse"] - x["rmse_ci"], x["rmse"] + x["rmse_ci"]
        meaningful = abs(x["rmse"] - b.rmse) >= max(rel * b.rmse, floor)
        if meaningful and hi < b.rmse - b.rmse_ci:
            better.append(x["scenario"])
        elif meaningful and lo > b.rmse + b.rmse_ci:
            worse.append(x["scenario"])
        else:
            level.append(x["scenario"])
    return cells, better, level, worse


def verdict(base_rows: list, agents: dict[str, list[dict]], bases: dict[str, str] | None = None) -> list[str]:
    """Each agent against the best tuned hand design of each scenario (the lowest mean RMSE after 3 s
    among :data:`FAMILIES` but :data:`PHYSICS_RATE`, failures counted in it) and, where
    ``bases`` names one for its kind, against the hand design it rides on: better or worse where the
    95 % CIs are apart and the difference reaches :data:`MIN_DIFFERENCE`, level otherwise. With one
    training seed an agent's CI is undefined,
    and the lines say so instead of counting scenarios."""
    best: dict[str, Any] = {}
    for r in base_rows:
        eligible = r.controller in FAMILIES and r.controller not in PHYSICS_RATE
        if eligible and (r.scenario not in best or r.rmse < best[r.scenario].rmse):
            best[r.scenario] = r
    lines = []
    for kind, rows in agents.items():
        rows = [x for x in rows if x["scenario"] in best]
        if not rows:
            continue
        failing = [x["scenario"] for x in rows if x["failure_rate"] > 0]
        fail_text = f"; failed episodes in {', '.join(failing)}" if failing else "; no failed episode"
        refs = [("the best tuned hand design of each scenario", best)]
        base = (bases or {}).get(kind)
        if base is not None and base != "linear_error":
            own = {r.scenario: r for r in base_rows if r.controller == base}
            if all(x["scenario"] in own for x in rows):
                refs.append((f"its base `{base}`", own))
        for what, ref in refs:
            cells, better, level, worse = _against(rows, ref)
            if any(np.isnan(x["rmse_ci"]) for x in rows):
                lines.append(f"- {kind} against {what}: fewer than 2 training seeds, so its CI is undefined and no "
                             f"scenario is called better or worse{fail_text}. " + "; ".join(cells))  # fmt: skip
            else:
                lines.append(f"- {kind} against {what}: better (CIs apart) in {', '.join(better) or 'none'}, "
                             f"level in {', '.join(level) or 'none'}, worse in {', '.join(worse) or 'none'} "
                             f"of {len(rows)}{fail_text}. " + "; ".join(cells))  # fmt: skip
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--full", action="store_true", help="the full preset (about two hours on 2 cores)")
    ap.add_argument("--seeds", type=int, help="training seeds per kind (default: the preset's, quick 1, full 5)")
    ap.add_argument("--timesteps", type=int, help="PPO timesteps per agent (default: the preset's per kind)")
    ap.add_argument("--eval-seeds", type=int, help="evaluation seeds per scenario (default: quick 3, full 10)")
    ap.add_argument("--crash-seeds", type=int, default=None,
                    help="also run `hard` over this many evaluation seeds and report its failure rates "
                         "(preset default: full 100, quick 0)")  # fmt: skip
    ap.add_argument("--scenarios", nargs="+", help="evaluation scenarios or suites (default: the preset's suite)")
    ap.add_argument("--no-envelope", action="store_true", help="skip the envelope sweep (quad_env.bench.envelope)")
    ap.add_argument("--no-generalization", action="store_true",
                    help="skip the held-out references and wind (the full preset evaluates them)")  # fmt: skip
    ap.add_argument("--envelope-axes", nargs="+", default=None, choices=list(AXES), metavar="AXIS",
                    help="sweep only these envelope axes (default: every axis of quad_env.bench.envelope)")  # fmt: skip
    ap.add_argument("--train-scenario", default=None,
                    help="training scenario (default: each kind's, agents.registry.AGENTS)")  # fmt: skip
    ap.add_argument("--kinds", nargs="+", default=None, choices=KINDS,
                    help="agent kinds to train (agents.registry.AGENTS; default: the preset's)")  # fmt: skip
    ap.add_argument("--agents", nargs="*", default=None,
                    help="evaluate these saved agents instead of training (labelled by their kind)")  # fmt: skip
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2, help="parallel jobs (training runs, evaluations)")
    ap.add_argument("--backend", choices=["process", "serial", "ray"], default="process", help="where the jobs run")
    ap.add_argument("--runs-dir", default="runs", help="parent of the training run directories")
    ap.add_argument("--out", default=None, help="results directory (default results/benchmark_<preset>)")
    ap.add_argument("--replot", default=None, metavar="DIR",
                    help="only redraw DIR/rmse_summary.png from DIR/episodes.csv")  # fmt: skip
    ap.add_argument("--table", nargs="+", default=None, metavar="DIR",
                    help="only print the combined results table of DIR/episodes.csv (several DIRs: a later "
                         "DIR's record replaces the same controller, scenario and seed)")  # fmt: skip
    ap.add_argument("--short", action="store_true", help="with --table: only the README's rows")
    args = ap.parse_args(argv)
    check_positive(ap, seeds=args.seeds, eval_seeds=args.eval_seeds, jobs=args.jobs, timesteps=args.timesteps)
    # every name and path checked before any training or evaluation starts
    if args.scenarios:
        check_scenarios(ap, args.scenarios)
    if args.train_scenario:
        check_scenarios(ap, [args.train_scenario])
    check_agents(ap, args.agents or [])
    if args.table:
        merged: dict[tuple, EpisodeRecord] = {}
        for d in args.table:
            merged.update({(r.controller, r.scenario, r.seed): r for r in read_records(Path(d) / "episodes.csv")})
        records = list(merged.values())
        scenarios = (
            expand_scenarios(args.scenarios) if args.scenarios else list(dict.fromkeys(r.scenario for r in records))
        )
        print(combined_table(records, scenarios, README_ROWS if args.short else TABLE_ROWS))
        return
    if args.replot:
        records = read_records(Path(args.replot) / "episodes.csv")
        summary_plot(records, list(dict.fromkeys(r.scenario for r in records)), Path(args.replot) / "rmse_summary.png")
        print(f"wrote {args.replot}/rmse_summary.png")
        return
    preset = PRESETS["full" if args.full else "quick"]
    seeds = args.seeds or preset.seeds
    kinds = args.kinds or list(preset.timesteps)
    timesteps = {k: args.timesteps or preset.timesteps.get(k, AGENTS[k].timesteps) for k in KINDS}
    if args.agents is None:  # PPO trains whole rollouts: the budgets as trained, each rounding stated
        from agents.config import TrainConfig, resolve

        asked, timesteps = timesteps, {k: resolve(TrainConfig(kind=k, total_timesteps=v)).total_timesteps
                                       for k, v in timesteps.items()}  # fmt: skip
        for k in kinds:
            if timesteps[k] != asked[k]:
                print(f"{k}: {asked[k]:,} timesteps asked, {timesteps[k]:,} run (whole PPO rollouts)", flush=True)
    episodes = args.eval_seeds or preset.episodes
    scenarios = expand_scenarios(args.scenarios) if args.scenarios else list(preset.scenarios)
    out = Path(args.out or f"results/benchmark_{'full' if args.full else 'quick'}")
    out.mkdir(parents=True, exist_ok=True)
    commands = [command_line("benchmark", argv)]
    t_start = time.perf_counter()

    if args.agents is None:
        trained = train_agents(kinds, seeds, timesteps, args.train_scenario, args.runs_dir, args.jobs, args.backend,
                               out / "cache")  # fmt: skip
    else:
        from agents.policy import kind_of

        trained = [(kind_of(path), path, k, float("nan")) for k, path in enumerate(args.agents)]
        kinds = list(dict.fromkeys(kind for kind, *_ in trained))  # the header names these, not a preset's
    with atomic_open(out / "training.csv", newline="") as f:
        w = csv.writer(f)
        w.writerow(["kind", "seed", "model", "timesteps", "wall_s"])
        for kind, path, seed, wall in trained:
            w.writerow([kind, seed, path, timesteps[kind] if args.agents is None else "", f"{wall:.1f}"])

    specs = [controller_spec(name) for name in preset.baselines]
    specs += [PolicySpec(f"ppo_{kind}/s{seed}", "agents.policy:load_policy", (("path", path),))
              for kind, path, seed, _ in trained]  # fmt: skip
    jobs = [Job(spec, s, tuple(eval_seeds(episodes))) for spec in specs for s in scenarios]
    records = run_jobs(jobs, backend=args.backend, workers=args.jobs, cache_dir=out / "cache")
    baseline_records = [r for r in records if "/" not in r.controller]
    rows = write_results(records, out)
    write_results(baseline_records, out / "baselines", plots=False)
    crash_seeds = preset.crash_seeds if args.crash_seeds is None else args.crash_seeds
    crash_md: list[str] = []
    if "hard" in scenarios and crash_seeds > episodes:
        # the families and the agents (the ablation rows keep the table's seeds)
        wanted = [s.name for s in specs if s.name in FAMILIES or "/" in s.name]
        more = [Job(spec, "hard", tuple(eval_seeds(crash_seeds)[episodes:])) for spec in specs if spec.name in wanted]
        extra = run_jobs(more, backend=args.backend, workers=args.jobs, cache_dir=out / "cache")
        crash_md = crash_table([r for r in records if r.scenario == "hard" and r.controller in wanted] + extra,
                               crash_seeds)  # fmt: skip

    base_rows = summarize(baseline_records)
    agents = {kind: agent_rows(records, f"ppo_{kind}", scenarios) for kind in kinds}
    verdict_rows, verdict_agents = base_rows, agents
    if crash_md:  # the verdict reads `hard` over all its seeds (the table's 10 cannot resolve a few cm there)
        hard_all = [r for r in records if r.scenario == "hard" and r.controller in wanted] + extra
        wide = {r.controller: r for r in summarize([r for r in hard_all if "/" not in r.controller])}
        verdict_rows = [wide.get(r.controller, r) if r.scenario == "hard" else r for r in base_rows]
        verdict_agents = {kind: [agent_rows(hard_all, f"ppo_{kind}", ["hard"])[0] if x["scenario"] == "hard" else x
                                 for x in rows] for kind, rows in agents.items()}  # fmt: skip

    summary_plot(records, scenarios, out / "rmse_summary.png")
    env_seeds, env_refine, env_baselines, env_grids = preset.envelope
    generalization_md: list[str] = []
    if preset.generalization and not args.no_generalization:
        from quad_env_scripts.generalization import BASELINES as CELL_BASELINES
        from quad_env_scripts.generalization import CELLS, HELD_OUT, by_cell, cell_jobs

        cell_specs = [x for x in specs if x.name in CELL_BASELINES or "/" in x.name]
        cell_job_list = cell_jobs(cell_specs, list(CELLS), tuple(eval_seeds(episodes)))
        cell_records = by_cell(run_jobs(cell_job_list, backend=args.backend, workers=args.jobs,
                                        cache_dir=out / "cache"), cell_job_list)  # fmt: skip
        write_results(cell_records, out / "generalization", plots=False)
        rows_for = (*[n for n in CELL_BASELINES if n in preset.baselines], *(f"ppo_{k}" for k in kinds))
        generalization_md = ["## Generalisation: references and a wind no agent trained on", "", HELD_OUT, "",
                             combined_table(cell_records, [f"{r}: {sc}" for r, sc in CELLS], rows_for), ""]  # fmt: skip
    envelope_md = ""
    if env_seeds and not args.no_envelope:
        from quad_env.bench.envelope import report, sweep

        # each agent kind's first training seed (a sweep per seed would multiply the cost by five)
        wanted = set(preset.baselines if env_baselines is None else env_baselines)
        env_specs = [x for x in specs if x.name.endswith("/s0") or x.name in wanted]
        axes = tuple(args.envelope_axes or AXES)
        points = sweep(env_specs, axes, env_seeds, env_refine, backend=args.backend, workers=args.jobs,
                       cache_dir=out / "cache", grids=env_grids)  # fmt: skip
        report(points, axes, out / "envelope", env_seeds, commands[0])
        envelope_md = "See [the envelope](envelope/envelope.md) for every plot and the RMSE at fixed magnitudes."
        from quad_env.bench.envelope import breaking_table

        envelope_md = "\n".join(["## Envelope: breaking points", "", breaking_table(points, axes), "",
                                  envelope_md, ""])  # fmt: skip

    md = [f"# quad_env benchmark ({'full' if args.full else 'quick'})", ""]
    if args.agents is None:
        how = ", ".join(f"{k} {timesteps[k]:,} timesteps on `{args.train_scenario or AGENTS[k].settings['scenario']}`"
                        for k in kinds)  # fmt: skip
        md += [f"Agents: PPO ({how}), {seeds} training seed(s) per kind; "]
    else:
        md += [f"Agents: {len(trained)} saved runs ({', '.join(kinds)}); "]
    md[-1] += (
        f"evaluation: {episodes} fixed seeds per scenario, RMSE after 3 s warm-up; total wall time "
        f"{time.perf_counter() - t_start:.0f} s."
    )
    md += [""]
    bases = {kind: AGENTS[kind].settings.get("base") for kind in kinds if kind in AGENTS}
    over = f" `hard` over its {crash_seeds} evaluation seeds (the table's first {episodes})." if crash_md else ""
    md += ["## Verdict", "", f"Better or worse: 95 % CIs apart and a difference of at least {MIN_DIFFERENCE[0]:.0%} "
           f"of the design's RMSE and {100 * MIN_DIFFERENCE[1]:.2f} cm; otherwise level.{over}", "",
           *verdict(verdict_rows, verdict_agents, bases), ""]  # fmt: skip
    md += ["## Results: one row per design family at its tuned setting, then the agents", "",
           "Position RMSE after 3 s [cm], mean ± 95 % CI (designs: over evaluation seeds; agents: over training "
           "seeds).", "", combined_table(records, scenarios, TABLE_ROWS), ""]  # fmt: skip
    ablation = combined_table(records, scenarios, ABLATION)
    if ablation.count("\n") > 1:
        md += ["## Ablation: the observer variants and the hand settings of the tuned designs", "", ablation, ""]
    nf = neural_fly_table(records)
    if nf:
        md += ["## Neural-Fly's conditions (their figure-8, their tunnel winds)", "", *nf, ""]
    md += ["## Budgets: tuning studies and training runs", "",
           "A tuned design's study (baselines/tuned/) gets no more env steps than an agent's training.", "",
           *budget_table(trained, timesteps, args.agents is None), ""]  # fmt: skip
    if crash_md:
        md += [f"## `hard` over {crash_seeds} evaluation seeds", "",
               f"The first {episodes} are the tables' seeds; ten seeds cannot resolve failure rates of a few "
               "per cent (a 5 % design passes 'no failure in 10' with P = 0.6).", "", *crash_md, ""]  # fmt: skip
    md += generalization_md
    if envelope_md:
        md += [envelope_md]
    md += ["## Agents (mean over training seeds, 95 % CI over seeds)", "",
           "| agent | scenario | seeds | RMSE [cm] | failure rate |", "|---|---|---:|---:|---:|"]  # fmt: skip
    for mode_rows in agents.values():
        for r in mode_rows:
            ci = "" if np.isnan(r["rmse_ci"]) else f" ± {r['rmse_ci'] * 100:.2f}"
            md.append(f"| {r['controller']} | {r['scenario']} | {r['seeds']} | {r['rmse'] * 100:.2f}{ci} | "
                      f"{r['failure_rate']:.0%} |")  # fmt: skip
    md += ["", "## Baselines (95 % CI over evaluation episodes)", "", to_markdown(base_rows)]
    md += ["## Every evaluated policy (agents per training seed)", "", to_markdown(rows)]
    md += ["## Training runs", "", "| kind | seed | wall time [s] |", "|---|---:|---:|"]
    md += [f"| {m} | {s} | {w:.0f} |" for m, _, s, w in trained]
    with atomic_open(out / "benchmark.md") as f:
        f.write("\n".join(md) + "\n")
    with atomic_open(out / "commands.txt") as f:
        f.write("\n".join(commands) + "\n")
    print("\n".join(md))
    print(f"\nwrote {out}/")


if __name__ == "__main__":
    main()
