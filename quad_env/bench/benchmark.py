"""The benchmark run: train (or load) the agents of a preset, evaluate them beside the hand designs,
then the crash seeds, the verdict, the held-out cells and the envelope, into one results folder.

Writes ``<out>/``: ``benchmark.md`` (tables and the verdict), ``summary.csv``, ``episodes.csv``,
``episodes.npz``, plots, ``commands.txt`` and ``training.csv`` (wall time per run), each file written
atomically; ``<out>/cache/`` (:mod:`quad_env.bench.cache`) holds every finished training run and
evaluation job, so a rerun with the same ``out`` after a kill redoes only what is missing.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from quad_env.bench.cli import check_vehicle
from quad_env.bench.evaluation import EpisodeRecord, eval_seeds
from quad_env.bench.jobs import Job, PolicySpec, controller_spec, run_jobs
from quad_env.bench.presets import (
    ABLATION,
    BOUNDS,
    CELL_DESIGNS,
    CELLS,
    FAMILIES,
    HELD_OUT,
    PRESETS,
    PRIVILEGED_KINDS,
    SENSOR_ROWS,
    TABLE_ROWS,
    Preset,
)
from quad_env.bench.reports import atomic_open, write_results
from quad_env.bench.stats import summarize
from quad_env.bench.tables import (
    agent_rows,
    agent_table,
    budget_table,
    combined_table,
    crash_table,
    neural_fly_table,
    summary_plot,
)
from quad_env.bench.training import Trained, agent_spec, train_agents
from quad_env.bench.verdict import gap_table, rule, verdict


@dataclass(frozen=True)
class Options:
    """One benchmark run: a preset and what the command line changed of it (None: the preset's).

    Attributes:
        preset: A :data:`~quad_env.bench.presets.PRESETS` name.
        seeds, timesteps, eval_seeds, crash_seeds, scenarios, kinds: Override the preset's.
        train_scenario: Every kind's training scenario (None: each kind's own).
        agents: Saved agents to evaluate instead of training (None: train).
        envelope, generalization, curves, transfer: Run these parts where the preset has them
            (curves: the training runs' evaluations for their learning curves).
        vehicle: The vehicle the designs assume and are tuned on, and the agents train on (a name
            of :data:`quad_env.params.VEHICLES`).
        envelope_axes: Sweep only these axes (None: all).
        jobs, backend: Parallel jobs and where they run (:class:`quad_env.bench.jobs.TaskPool`).
        runs_dir: Parent of the training run folders.
        out: The results folder (None: ``results/benchmark_<preset>``).
    """

    preset: str = "quick"
    seeds: int | None = None
    timesteps: int | None = None
    eval_seeds: int | None = None
    crash_seeds: int | None = None
    scenarios: tuple[str, ...] | None = None
    kinds: tuple[str, ...] | None = None
    train_scenario: str | None = None
    agents: tuple[str, ...] | None = None
    envelope: bool = True
    generalization: bool = True
    curves: bool = True
    transfer: bool = True
    vehicle: str = "hummingbird"
    envelope_axes: tuple[str, ...] | None = None
    jobs: int | None = None
    backend: str = "process"
    runs_dir: str = "runs"
    out: str | None = None


@dataclass
class Plan:
    """The resolved run: what is trained, evaluated and swept (every preset value filled in)."""

    options: Options
    preset: Preset
    seeds: int
    kinds: list[str]
    timesteps: dict[str, int] | None  # None: saved agents
    episodes: int
    scenarios: list[str]
    crash_seeds: int
    out: Path
    workers: int
    lines: list[str] = field(default_factory=list)  # what the plan rounded, printed before any work

    @property
    def cache(self) -> Path:
        return self.out / "cache"

    def run_jobs(self, jobs: Sequence[Job]) -> list[EpisodeRecord]:
        """The jobs on the plan's backend, cached in its results folder."""
        return run_jobs(jobs, backend=self.options.backend, workers=self.workers, cache_dir=self.cache)


def plan(options: Options) -> Plan:
    """Fill ``options`` in from its preset; PPO trains whole rollouts, so each kind's budget is the
    one it will run (each rounding said in ``Plan.lines``)."""
    import os

    from agents.config import TrainConfig
    from agents.registry import AGENTS
    from quad_env.bench.presets import expand_scenarios

    preset = PRESETS[options.preset]
    kinds = list(options.kinds or preset.timesteps)
    timesteps, lines = None, []
    if options.agents is None:
        timesteps = {}
        for k in kinds:
            asked = options.timesteps or preset.timesteps.get(k, AGENTS[k].timesteps)
            timesteps[k] = TrainConfig.of(k, {"ppo.n_timesteps": asked}).total_timesteps
            if timesteps[k] != asked:
                lines.append(f"{k}: {asked:,} timesteps asked, {timesteps[k]:,} run (whole PPO rollouts)")
    scenarios = expand_scenarios(options.scenarios) if options.scenarios else list(preset.scenarios)
    crash = preset.crash_seeds if options.crash_seeds is None else options.crash_seeds
    return Plan(options, preset, options.seeds or preset.seeds, kinds, timesteps,
                options.eval_seeds or preset.episodes, scenarios, crash,
                Path(options.out or default_out(options.preset, options.vehicle)), options.jobs or os.cpu_count() or 1,
                lines)  # fmt: skip


def default_out(preset: str, vehicle: str = "hummingbird") -> str:
    """The results folder of a preset's run on ``vehicle``: ``results/benchmark_<preset>``, with
    ``_<vehicle>`` appended on a vehicle other than the Hummingbird."""
    return f"results/benchmark_{preset}" + ("" if vehicle == "hummingbird" else f"_{vehicle}")


def saved_agents(paths: Sequence[str]) -> list[Trained]:
    """Saved agents as runs labelled by their kind and training seed (from the run's config); an
    agent whose seed is unknown (a zip outside its run folder) takes the next free seed label of its
    kind. Two agents of one kind and seed are a ValueError: the tables average over seeds."""
    from agents.policy import identity

    out: list[Trained] = []
    for path in paths:
        kind, seed = identity(path)
        taken = {t.seed for t in out if t.kind == kind}
        if seed is None:
            seed = next(k for k in range(len(taken) + 1) if k not in taken)
        elif seed in taken:
            raise ValueError(f"two saved agents of kind {kind!r} with training seed {seed} ({path}); the tables "
                             "average over training seeds, so give each seed once")  # fmt: skip
        out.append(Trained(kind, seed, str(path), float("nan")))
    return out


def write_training(trained: Sequence[Trained], timesteps: dict[str, int] | None, path: Path) -> None:
    """``training.csv``: kind, seed, model, timesteps (empty for saved agents), wall time."""
    with atomic_open(path, newline="") as f:
        w = csv.writer(f)
        w.writerow(["kind", "seed", "model", "timesteps", "wall_s"])
        for t in trained:
            w.writerow([t.kind, t.seed, t.model, "" if timesteps is None else timesteps[t.kind], f"{t.wall_s:.1f}"])


def crash_section(p: Plan, specs: Sequence[PolicySpec], records: Sequence[EpisodeRecord]) -> list[EpisodeRecord]:
    """``hard`` over the plan's crash seeds for the families and the agents (the ablation rows keep
    the table's seeds): every record of those policies in ``hard``, or [] where the plan has none."""
    if "hard" not in p.scenarios or p.crash_seeds <= p.episodes:
        return []
    wanted = [s for s in specs if s.name in (*FAMILIES, *BOUNDS) or "/" in s.name]
    more = [Job(spec, "hard", tuple(eval_seeds(p.crash_seeds)[p.episodes :])) for spec in wanted]
    names = {s.name for s in wanted}
    return [r for r in records if r.scenario == "hard" and r.controller in names] + p.run_jobs(more)


def verdict_section(p: Plan, records: Sequence[EpisodeRecord], hard_all: Sequence[EpisodeRecord]) -> list[str]:
    """The verdict's lines; it reads ``hard`` over all its crash seeds where there are some (the
    table's 10 cannot resolve a few cm there)."""
    from agents.registry import AGENTS

    design_rows = summarize([r for r in records if "/" not in r.controller])
    agents = {kind: agent_rows(records, f"ppo_{kind}", p.scenarios) for kind in p.kinds}
    if hard_all:
        wide = {r.controller: r for r in summarize([r for r in hard_all if "/" not in r.controller])}
        design_rows = [wide.get(r.controller, r) if r.scenario == "hard" else r for r in design_rows]
        agents = {kind: [agent_rows(hard_all, f"ppo_{kind}", ["hard"])[0] if x["scenario"] == "hard" else x
                         for x in rows] for kind, rows in agents.items()}  # fmt: skip
    bases = {kind: AGENTS[kind].settings["residual"]["base"] for kind in p.kinds
             if kind in AGENTS and AGENTS[kind].mode == "residual"}  # fmt: skip
    over = f" `hard` over its {p.crash_seeds} evaluation seeds (the table's first {p.episodes})." if hard_all else ""
    real = {kind: rows for kind, rows in agents.items() if kind not in PRIVILEGED_KINDS}
    md = ["## Verdict", "", rule() + over, "", *verdict(design_rows, real, bases), ""]
    for bound in BOUNDS:
        gap = gap_table(design_rows, agents, bound)
        if gap:
            md += [f"## The gap to the privileged bound `{bound}`", "",
                   "The share of the gap between the best tuned hand design and the bound (which reads the true "
                   "state, disturbance and delay; baselines/privileged.py) that each row closes: 0 % as the best "
                   "design, 100 % at the bound, negative worse than the best design.", "", *gap, ""]  # fmt: skip
    return md


def transfer_section(p: Plan, records: Sequence[EpisodeRecord]) -> list[str]:
    """The transfer table: each tuned family of the preset on the plan's vehicle at its own tuned
    setting (the main table's records) and at the setting tuned on every other vehicle
    (``<family>@<vehicle>``, the design's model still this vehicle's), on the plan's scenarios and
    seeds; [] where the plan has none."""
    from baselines import tuning_of
    from quad_env.params import VEHICLES

    if not (p.preset.transfer and p.options.transfer):
        return []
    here = p.options.vehicle
    families = [n for n in FAMILIES if n in p.preset.designs and tuning_of(n) is not None]
    specs = [controller_spec(n, here, v) for n in families for v in VEHICLES if v != here]
    more = p.run_jobs([Job(spec, s, tuple(eval_seeds(p.episodes))) for spec in specs for s in p.scenarios])
    rows = [x for n in families for x in (n, *(f"{n}@{v}" for v in VEHICLES if v != here))]
    return ["## Transfer: each tuned family at the setting tuned on another vehicle", "",
            f"Flown on the {here}, each family's model this vehicle's; `<family>@<vehicle>`: its tuned parameters "
            "from that vehicle's study (baselines/tuned/).", "",
            combined_table([*records, *more], p.scenarios, rows), ""]  # fmt: skip


def curves_section(p: Plan, trained: Sequence[Trained]) -> list[str]:
    """The learning curves of the runs trained here with their evaluations (the preset's
    ``curve_freq``), beside :data:`agents.curves.CURVE_DESIGNS` on the same seeds, written to
    ``<out>/curves.png`` and ``curves.csv``; [] where no run has them."""
    from agents.curves import CURVE_DESIGNS, plot_curves, read_curve, write_curves_csv
    from quad_env.bench.stats import summarize

    runs = [Path(t.model).parent for t in trained if (Path(t.model).parent / "eval.csv").exists()]
    if not runs or not (p.preset.curve_freq and p.options.curves):
        return []
    curves = [read_curve(r) for r in runs]
    scenarios = sorted({s for c in curves for s in c.rmse})
    seeds = tuple(eval_seeds(3))  # agents.config.RunConfig.eval_episodes: the runs' evaluation seeds
    jobs = [Job(controller_spec(d, p.options.vehicle), s, seeds) for d in CURVE_DESIGNS for s in scenarios]
    lines: dict[str, dict[str, float]] = {}
    for r in summarize(p.run_jobs(jobs)):
        lines.setdefault(r.controller, {})[r.scenario] = r.rmse
    plot_curves(curves, lines, p.out / "curves.png")
    write_curves_csv(curves, lines, p.out / "curves.csv")
    return ["## Learning curves", "", f"Each run evaluated every {p.preset.curve_freq:,} timesteps on 3 evaluation "
            f"seeds ({', '.join(scenarios)}), beside {', '.join(CURVE_DESIGNS)} on the same seeds: "
            "[curves.png](curves.png), [curves.csv](curves.csv).", ""]  # fmt: skip


def generalization_section(p: Plan, specs: Sequence[PolicySpec]) -> list[str]:
    """The held-out cells (:data:`~quad_env.bench.presets.CELLS`) for the cells' designs and every
    agent, written to ``<out>/generalization/``; [] where the plan has none."""
    from quad_env.bench.generalization import cells_table, evaluate_cells

    if not (p.preset.generalization and p.options.generalization):
        return []
    cell_specs = [x for x in specs if x.name in CELL_DESIGNS or "/" in x.name]
    records = evaluate_cells(cell_specs, CELLS, tuple(eval_seeds(p.episodes)), p.options.backend, p.workers, p.cache)
    write_results(records, p.out / "generalization", plots=False)
    designs = [n for n in CELL_DESIGNS if n in p.preset.designs]
    return ["## Generalisation: references and a wind no agent trained on", "", HELD_OUT, "",
            cells_table(records, CELLS, p.kinds, designs), ""]  # fmt: skip


def envelope_section(p: Plan, specs: Sequence[PolicySpec], trained: Sequence[Trained], command: str) -> list[str]:
    """The envelope sweep of the preset's designs and each agent kind's first training seed (a
    sweep per seed would multiply its cost), written to ``<out>/envelope/``; [] where none."""
    from quad_env.bench.envelope import AXES, breaking_table, report, sweep

    sweep_of = p.preset.envelope
    if sweep_of is None or not p.options.envelope:
        return []
    first = {t.kind: f"ppo_{t.kind}/s{t.seed}" for t in sorted(trained, key=lambda t: -t.seed)}
    wanted = set(p.preset.designs if sweep_of.designs is None else sweep_of.designs) | set(first.values())
    axes = tuple(p.options.envelope_axes or AXES)
    points = sweep([x for x in specs if x.name in wanted], axes, sweep_of.seeds, sweep_of.refine,
                   backend=p.options.backend, workers=p.workers, cache_dir=p.cache, grids=sweep_of.grids,
                   vehicle=p.options.vehicle)  # fmt: skip
    report(points, axes, p.out / "envelope", sweep_of.seeds, command)
    see = "See [the envelope](envelope/envelope.md) for every plot and the RMSE at fixed magnitudes."
    return ["## Envelope: breaking points", "", breaking_table(points, axes), "", see, ""]


def header(p: Plan, trained: Sequence[Trained], wall_s: float) -> list[str]:
    """The report's title and what it trained and evaluated."""
    from agents.registry import AGENTS

    if p.timesteps is not None:
        scenario = {k: p.options.train_scenario or AGENTS[k].settings["env"]["scenario"] for k in p.kinds}
        cloned = {k: AGENTS[k].settings.get("imitation") for k in p.kinds}
        how = ", ".join(f"{k} {p.timesteps[k]:,} timesteps on `{scenario[k]}`"
                        + (f" after cloning `{cloned[k]['expert']}`" if cloned[k] else "")
                        for k in p.kinds)  # fmt: skip
        agents = f"Agents: PPO ({how}), {p.seeds} training seed(s) per kind; "
    else:
        agents = f"Agents: {len(trained)} saved runs ({', '.join(p.kinds)}); "
    on = "" if p.options.vehicle == "hummingbird" else f", the {p.options.vehicle}"
    return [f"# quad_env benchmark ({p.options.preset}{on})", "",
            agents + f"evaluation: {p.episodes} fixed seeds per scenario, RMSE after 3 s warm-up; total wall time "
            f"{wall_s:.0f} s.", ""]  # fmt: skip


def results_sections(p: Plan, records: Sequence[EpisodeRecord], trained: Sequence[Trained],
                     hard_all: Sequence[EpisodeRecord]) -> list[str]:  # fmt: skip
    """The main table, the ablation, Neural-Fly's conditions, the budgets and the crash table."""
    md = ["## Results: one row per design family at its tuned setting, then the agents", "",
          "Position RMSE after 3 s [cm], mean ± 95 % CI (designs: over evaluation seeds; agents: over training "
          "seeds).", "", combined_table(records, p.scenarios, TABLE_ROWS), ""]  # fmt: skip
    ablation = combined_table(records, p.scenarios, ABLATION)
    if ablation.count("\n") > 1:
        md += ["## Ablation: the observer variants and the hand settings of the tuned designs", "", ablation, ""]
    sensor = combined_table(records, p.scenarios, SENSOR_ROWS)
    if any(r.controller in SENSOR_ROWS[1::2] for r in records):
        md += ["## The inner loop on the IMU-like sensor", "",
               "Each family's in-loop law on the true state at every RK4 stage (the default, every family alike) "
               "and, below it, on the IMU-like sensor of quad_env.sensor (position, velocity, attitude and rates "
               "with white noise and per-episode biases, 200 Hz).", "", sensor, ""]  # fmt: skip
    nf = neural_fly_table(records)
    if nf:
        md += ["## Neural-Fly's conditions (their figure-8, their tunnel winds)", "", *nf, ""]
    md += ["## Budgets: tuning studies and training runs", "",
           "A tuned design's study (baselines/tuned/) gets no more env steps than an agent's training.", "",
           *budget_table(trained, p.timesteps, p.options.vehicle), ""]  # fmt: skip
    if hard_all:
        md += [f"## `hard` over {p.crash_seeds} evaluation seeds", "",
               f"The first {p.episodes} are the tables' seeds; ten seeds cannot resolve failure rates of a few "
               "per cent (a 5 % design passes 'no failure in 10' with P = 0.6).", "",
               *crash_table(hard_all, p.crash_seeds), ""]  # fmt: skip
    return md


def run(options: Options, command: str) -> Path:
    """Run the benchmark of ``options`` (``command``: the command line that reruns it, saved in
    ``commands.txt``); returns the results folder, whose ``benchmark.md`` it also prints."""
    t_start = time.perf_counter()
    p = plan(options)
    trained = saved_agents(options.agents) if options.agents is not None else []  # checked before any work
    check_vehicle([t.model for t in trained], options.vehicle)
    for line in p.lines:
        print(line, flush=True)
    p.out.mkdir(parents=True, exist_ok=True)
    if options.agents is None:
        trained = train_agents(p.kinds, p.seeds, p.timesteps, options.train_scenario, options.runs_dir, p.workers,
                               options.backend, p.cache, p.preset.curve_freq if options.curves else 0,
                               options.vehicle)  # fmt: skip
    else:
        p.kinds = list(dict.fromkeys(t.kind for t in trained))  # the header names these, not a preset's
    write_training(trained, p.timesteps, p.out / "training.csv")
    specs = [controller_spec(name, options.vehicle) for name in p.preset.designs] + [agent_spec(t) for t in trained]
    records = p.run_jobs([Job(spec, s, tuple(eval_seeds(p.episodes))) for spec in specs for s in p.scenarios])
    rows = write_results(records, p.out)
    design_rows = write_results([r for r in records if "/" not in r.controller], p.out / "baselines", plots=False)
    hard_all = crash_section(p, specs, records)
    summary_plot(records, p.scenarios, p.out / "rmse_summary.png")
    md = [*verdict_section(p, records, hard_all), *results_sections(p, records, trained, hard_all),
          *transfer_section(p, records), *curves_section(p, trained), *generalization_section(p, specs),
          *envelope_section(p, specs, trained, command)]  # fmt: skip
    agents = {kind: agent_rows(records, f"ppo_{kind}", p.scenarios) for kind in p.kinds}
    md += ["## Agents (mean over training seeds, 95 % CI over seeds)", "", *agent_table(agents), "",
           "## Designs (95 % CI over evaluation episodes)", "", design_rows.to_markdown(),
           "## Every evaluated policy (agents per training seed)", "", rows.to_markdown(),
           "## Training runs", "", "| kind | seed | wall time [s] |", "|---|---:|---:|",
           *(f"| {t.kind} | {t.seed} | {t.wall_s:.0f} |" for t in trained)]  # fmt: skip
    md = header(p, trained, time.perf_counter() - t_start) + md
    with atomic_open(p.out / "benchmark.md") as f:
        f.write("\n".join(md) + "\n")
    with atomic_open(p.out / "commands.txt") as f:
        f.write(command + "\n")
    print("\n".join(md))
    print(f"\nwrote {p.out}/")
    return p.out


def finished_table(dirs: Sequence[str | Path], scenarios: Sequence[str] | None = None, short: bool = False) -> str:
    """The main table of finished runs (``DIR/episodes.csv``; a later DIR's record of a policy,
    scenario and seed wins); ``short``: only the README's rows. FileNotFoundError names a DIR
    without its ``episodes.csv``."""
    from quad_env.bench.presets import README_ROWS, TABLE_ROWS, expand_scenarios
    from quad_env.bench.reports import read_records
    from quad_env.bench.tables import combined_table

    missing = [str(d) for d in dirs if not (Path(d) / "episodes.csv").is_file()]
    if missing:
        raise FileNotFoundError(f"no episodes.csv in {', '.join(missing)} (a finished benchmark's results folder "
                                "has one)")  # fmt: skip
    merged = {(r.controller, r.scenario, r.seed): r for d in dirs for r in read_records(Path(d) / "episodes.csv")}
    records = list(merged.values())
    names = expand_scenarios(scenarios) if scenarios else list(dict.fromkeys(r.scenario for r in records))
    return combined_table(records, names, README_ROWS if short else TABLE_ROWS)


def replot(out: str | Path) -> Path:
    """Redraw a finished run's summary plot from its ``episodes.csv``; returns the plot's path."""
    from quad_env.bench.reports import read_records
    from quad_env.bench.tables import summary_plot

    out = Path(out)
    if not (out / "episodes.csv").is_file():
        raise FileNotFoundError(f"no episodes.csv in {out} (a finished benchmark's results folder has one)")
    records = read_records(out / "episodes.csv")
    summary_plot(records, list(dict.fromkeys(r.scenario for r in records)), out / "rmse_summary.png")
    return out / "rmse_summary.png"
