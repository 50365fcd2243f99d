"""One tuning protocol for every hand design with free parameters (``quad-env tune``).

A design's free parameters are a :class:`baselines.tuning.Space`; :func:`study` searches it with
Optuna's TPE sampler and :func:`write` stores the best trial as ``baselines/tuned/<id>.json``
(``baselines/tuned/<vehicle>/<id>.json`` on a vehicle other than the Hummingbird: the design assumes
that vehicle's model and flies its env), which that controller id loads as its defaults on that
vehicle (:func:`baselines.tuning.tuned`). The protocol, the same for every design and vehicle (the
screen's magnitudes in the vehicle-relative units of docs/vehicles.md):

* **Distribution**: the agents' training distribution (``randomized_sparse``: every effect alone, in
  combination or none) on ``Track-v2``, episodes from the tuning seeds :data:`TUNE_SEED_BASE` + i,
  disjoint from the evaluation seeds (``quad_env.bench.evaluation.EVAL_SEED_BASE`` + i) and the same
  for every trial (common random numbers: two trials differ by their parameters, not their draws).
* **One rule** for every design: minimise the tuning RMSE -- the benchmark's own statistic, the mean
  over those episodes of the position RMSE after the 3 s warm-up with a failed episode's rest
  charged at the divergence bound (:func:`quad_env.bench.evaluation.run_episodes`, the very function
  the benchmark's records come from) -- subject to the robustness screen. Optuna's TPE searches the
  problem in its penalty form, the RMSE plus :data:`STRESS_PENALTY` per failed screen point (a
  point outweighs any setting's RMSE; Optuna's constrained TPE, tried on an earlier L1 study's
  budget, ended it at 75.0 cm with three points failed where this form reached 2.75 cm with one); the setting
  taken is the least RMSE among the trials that fail the
  fewest screen points, and the points even that trial fails -- the points no setting of the
  design passed with the others -- are reported as failed (``stress_failed``), not tuned around.
* **Robustness screen**: one episode at each envelope axis' :data:`STRESS` magnitude (the farther
  of the hand PID's and SE(3)'s breaking points), and :data:`SCREEN_SCENARIOS`' episodes of the
  ``hard`` combination (a point failed if any of its episodes fails: the axes, each alone, cannot
  see a design that flies every effect alone and falls in their sum), the same points for every
  design, so that tuning cannot buy the table with the envelope. CVaR does not enter; the full
  envelope is measured after tuning, in the benchmark.
* **Budget**: ``trials x (episodes + 11)`` episodes of 500 env steps; the default, 128 trials of
  20 + 11 episodes, is 1,984,000 env steps, within the residual agents' training budget
  (``agents.registry.AGENTS``): a design gets no more env steps than an agent's training.
* **Start**: the first trial is the design's hand setting (:attr:`Space.start`), so the tuned
  setting is never worse than it on the tuning episodes.

Optuna is imported only by :func:`study` (the ``[bench]`` extra).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.tuning import REFERENCE, space, tuned_file

#: Tuning episode i uses env seed TUNE_SEED_BASE + i: below the evaluation seeds (1,000,000 + i),
#: above the training runs' seeds.
TUNE_SEED_BASE = 500_000
#: The tuning distribution (the agents' training scenario).
TUNE_SCENARIO = "randomized_sparse"
#: The default study size: trials, and tuning episodes per trial (with the screen's 11 episodes,
#: their product times 500 steps is the budget in env steps).
TRIALS, EPISODES = 128, 20
#: The robustness screen: per envelope axis (``quad_env.bench.envelope.AXES``) the farther of the hand
#: PID's (``pid_px4``) and SE(3)'s (``se3_rotorpy``) breaking points, as the full benchmark's envelope
#: measures them (``docs/envelope.md``). Each trial flies one episode at each.
STRESS = {"speed": 1.75, "rotor_lag": 0.0675, "wind": 36.2, "payload": 1.0, "offset": 6.62, "noise": 18.0,
          "delay": 2.0}  # fmt: skip
#: The screen's combined points: per scenario the episodes it flies (env seeds
#: SCENARIO_SEED_BASE + i); the point fails if any of them fails. ``hard`` (every effect at once)
#: is the benchmark's crash test: four episodes see a design that fails one in four.
SCREEN_SCENARIOS = {"hard": 4}
#: The penalty form's price of a failed screen point [m] (more than any setting's tuning RMSE).
STRESS_PENALTY = 1.0
#: Screen episode of axis k uses env seed STRESS_SEED_BASE + k.
STRESS_SEED_BASE = TUNE_SEED_BASE + 10_000
#: Episode i of a combined screen point uses env seed SCENARIO_SEED_BASE + i.
SCENARIO_SEED_BASE = STRESS_SEED_BASE + 100


def stress_points(vehicle: str = REFERENCE) -> dict[str, float]:
    """The screen's axis magnitudes on ``vehicle``: :data:`STRESS`, its payload cut to what the
    vehicle lifts within the references' thrust share (``quad_env.references.SPEED_THRUST_SHARE``
    of its rotors' thrust: 0.38 of its mass on the Crazyflie, whose rotors lift 1.53 times its
    weight; the Hummingbird's 1.0 untouched). Every other magnitude is already vehicle-relative
    where it has to be (the env scales the wind and the figure-8's speed, docs/vehicles.md)."""
    from quad_env.params import vehicle_params
    from quad_env.references import SPEED_THRUST_SHARE

    p = vehicle_params(vehicle)
    lift = SPEED_THRUST_SHARE * p.total_thrust_max / (p.mass * p.gravity) - 1.0
    return {**STRESS, "payload": min(STRESS["payload"], round(lift, 3))}


#: How many points the screen has.
SCREEN_POINTS = len(STRESS) + len(SCREEN_SCENARIOS)
#: How many episodes the screen flies.
SCREEN_EPISODES = len(STRESS) + sum(SCREEN_SCENARIOS.values())


@dataclass(frozen=True)
class Trial:
    """One trial's evaluation (a picklable pool task)."""

    base: str
    kwargs: tuple[tuple[str, Any], ...]
    seeds: tuple[int, ...]
    stress: tuple[tuple[str, float], ...] = tuple(STRESS.items())
    combined: tuple[tuple[str, int], ...] = tuple(SCREEN_SCENARIOS.items())
    scenario: str = TUNE_SCENARIO
    env_id: str = "quad_env/Track-v2"


@dataclass
class TrialResult:
    """A trial's tuning RMSE [m] (the tuning episodes' mean), its env steps, its failed tuning
    episodes and the screen's failed axes; :attr:`rank` orders trials by the one rule."""

    rmse: float
    env_steps: int
    failures: int
    stress_failed: tuple[str, ...] = ()
    wall_s: float = 0.0

    @property
    def penalised(self) -> float:
        """What the search minimises: the RMSE plus :data:`STRESS_PENALTY` per failed screen point."""
        return (self.rmse if math.isfinite(self.rmse) else 1e9) + STRESS_PENALTY * len(self.stress_failed)

    @property
    def rank(self) -> tuple[int, float]:
        """The one rule's order: fewer failed screen points first, then the lower RMSE."""
        return len(self.stress_failed), self.rmse if math.isfinite(self.rmse) else math.inf


def run_trial(trial: Trial) -> TrialResult:
    """Evaluate one trial: the base controller at the trial's arguments on the tuning episodes (all
    seeds in one batch of the vector env), then one episode per screen axis and the combined
    points' episodes (one batch each)."""
    from baselines import make_controller
    from quad_env.bench.envelope import AXES
    from quad_env.bench.evaluation import run_episodes

    t0 = time.perf_counter()
    ctrl = make_controller(trial.base, **dict(trial.kwargs))
    records = run_episodes(ctrl, trial.scenario, trial.seeds, trial.env_id, name=trial.base)
    rmse, failures = float(sum(r.rmse for r in records) / len(records)), sum(r.failed for r in records)
    steps, failed = sum(r.steps for r in records), []
    for k, (axis, x) in enumerate(trial.stress):
        scenario, kwargs = AXES[axis].build(x)
        (rec,) = run_episodes(ctrl, scenario, (STRESS_SEED_BASE + k,), trial.env_id, kwargs, name=trial.base)
        steps += rec.steps
        if rec.failed:
            failed.append(axis)
    for scenario, n in trial.combined:
        combined = run_episodes(ctrl, scenario, tuple(SCENARIO_SEED_BASE + i for i in range(n)), trial.env_id,
                               name=trial.base)  # fmt: skip
        steps += sum(r.steps for r in combined)
        if any(r.failed for r in combined):
            failed.append(scenario)
    return TrialResult(rmse, steps, failures, tuple(failed), time.perf_counter() - t0)


@dataclass
class StudyResult:
    """What a study found: the parameters of the trial first by the one rule, that trial, the
    start's (the hand setting's) trial, every trial and the budget."""

    name: str
    params: dict[str, float]
    vehicle: str = REFERENCE
    best: TrialResult | None = None
    start: TrialResult | None = None
    trials: list[dict[str, Any]] = field(default_factory=list)
    env_steps: int = 0
    wall_s: float = 0.0

    def record(self, command: str, episodes: int, workers: int, backend: str, sampler_seed: int,
               screen: bool = True) -> dict[str, Any]:  # fmt: skip
        """The tuned-setting file's content."""
        sp = space(self.name)
        return {
            "controller": self.name,
            "base": sp.base,
            **({} if self.vehicle == REFERENCE else {"vehicle": self.vehicle}),
            "params": self.params,
            "rmse_cm": round(100 * self.best.rmse, 4),
            "stress_failed": list(self.best.stress_failed),
            "start_rmse_cm": round(100 * self.start.rmse, 4),
            "start_stress_failed": list(self.start.stress_failed),
            "statistic": "mean over the tuning episodes of the position RMSE after 3 s, a failed episode's rest "
                         "charged at 3 m",
            "rule": "the least RMSE among the trials that fail the fewest screen points",
            "scenario": TUNE_SCENARIO,
            "seeds": [TUNE_SEED_BASE, TUNE_SEED_BASE + episodes],
            "stress": stress_points(self.vehicle) if screen else {},
            "screen_scenarios": dict(SCREEN_SCENARIOS) if screen else {},
            "budget": {"trials": len(self.trials), "episodes_per_trial": episodes + SCREEN_EPISODES * screen,
                       "tuning_episodes": episodes, "screen_episodes": SCREEN_EPISODES * screen,
                       "env_steps": self.env_steps, "wall_s": round(self.wall_s, 1), "workers": workers,
                       "backend": backend},
            "sampler": f"optuna TPESampler(seed={sampler_seed})",
            "command": command,
        }  # fmt: skip


def study(
    name: str,
    trials: int = TRIALS,
    episodes: int = EPISODES,
    workers: int = 2,
    backend: str = "process",
    sampler_seed: int = 0,
    on_trial: Callable[[int, dict, TrialResult], None] | None = None,
    screen: bool = True,
    vehicle: str = REFERENCE,
) -> StudyResult:
    """Tune the design ``name`` (:data:`SPACES`) on ``vehicle`` with TPE: ``trials`` trials of ``episodes``
    tuning episodes (and, with ``screen``, the robustness screen), ``workers`` trials at a time on
    ``backend`` (:class:`quad_env.bench.jobs.TaskPool`); a new trial is asked for as soon as one
    finishes. ``on_trial(number, params, result)`` is called as each finishes. Without the screen
    the study shows what the table alone would pick (the trade ``docs/tuning.md`` describes)."""
    import optuna

    from quad_env.bench.jobs import TaskPool

    if trials < 1 or episodes < 1:
        raise ValueError(f"trials and episodes must be >= 1, got {trials}, {episodes}")
    sp = space(name)
    seeds = tuple(TUNE_SEED_BASE + i for i in range(episodes))
    stress, combined = tuple(stress_points(vehicle).items()), tuple(SCREEN_SCENARIOS.items())
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    opt = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=sampler_seed))
    opt.enqueue_trial(dict(sp.start))
    dists = {p.name: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log) for p in sp.params}
    t0 = time.perf_counter()
    out = StudyResult(name, {}, vehicle)
    on = () if vehicle == REFERENCE else (("params", vehicle),)
    with TaskPool(backend, workers) as pool:
        asked = 0

        def ask() -> None:
            nonlocal asked
            t = opt.ask(dists)
            trial = Trial(sp.base, (*sp.kwargs(t.params).items(), *on), seeds, stress if screen else (),
                          combined if screen else ())  # fmt: skip
            pool.submit(run_trial, trial, (t, dict(t.params)))
            asked += 1

        while asked < min(workers, trials):
            ask()
        while len(pool):
            (t, params), res = pool.next_done()
            opt.tell(t, res.penalised)
            out.env_steps += res.env_steps
            out.trials.append({"number": t.number, **params, "rmse": res.rmse,
                               "failures": res.failures, "stress_failed": " ".join(res.stress_failed),
                               "env_steps": res.env_steps, "wall_s": round(res.wall_s, 2)})  # fmt: skip
            if t.number == 0:
                out.start = res
            if out.best is None or res.rank < out.best.rank:
                out.params, out.best = params, res
            if on_trial is not None:
                on_trial(t.number, params, res)
            if asked < trials:
                ask()
    out.trials.sort(key=lambda x: x["number"])
    out.wall_s = time.perf_counter() - t0
    return out


def write(result: StudyResult, record: Mapping[str, Any], directory: str | Path | None = None) -> Path:
    """Write the tuned-setting file of ``result`` (atomically); returns its path."""
    from quad_env.bench.reports import atomic_open

    path = tuned_file(result.name, directory, result.vehicle)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path) as f:
        f.write(json.dumps(record, indent=1) + "\n")
    return path


def run_studies(names: Sequence[str], trials: int, episodes: int, jobs: int, backend: str, sampler_seed: int,
                screen: bool, tuned_dir: str | Path, out: str | Path, command: str,
                vehicle: str = REFERENCE) -> list[Path]:  # fmt: skip
    """A study per design of ``names`` on ``vehicle`` (:func:`study`): its setting written to
    ``tuned_dir`` (:func:`write`), every trial to ``<out>/<name>/trials.csv`` (``<out>/<vehicle>/<name>/``
    on another vehicle than the Hummingbird), a line of progress every 10 trials and one of the
    outcome; returns the settings' files."""
    import csv

    paths = []
    for name in names:

        def progress(number: int, params: dict, res: TrialResult, name: str = name) -> None:
            if number % 10 == 0 or number == trials - 1:
                print(f"{name}: trial {number + 1}/{trials} {100 * res.rmse:.2f} cm ({res.failures} failed; "
                      f"screen failed: {' '.join(res.stress_failed) or 'none'})", flush=True)  # fmt: skip

        result = study(name, trials, episodes, jobs, backend, sampler_seed, progress, screen, vehicle)
        path = write(result, result.record(command, episodes, jobs, backend, sampler_seed, screen), tuned_dir)
        folder = Path(out) / name if vehicle == REFERENCE else Path(out) / vehicle / name
        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / "trials.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(result.trials[0]))
            w.writeheader()
            w.writerows(result.trials)
        print(f"{name}: RMSE {100 * result.best.rmse:.2f} cm, screen failed: "
              f"{' '.join(result.best.stress_failed) or 'none'} (hand setting {100 * result.start.rmse:.2f} cm, "
              f"{' '.join(result.start.stress_failed) or 'none'}) in {result.wall_s:.0f} s, {result.env_steps:,} env "
              f"steps; {result.params} -> {path}")  # fmt: skip
        pareto_plot(result, folder / "pareto.png")
        paths.append(path)
    return paths


def summary(names: Sequence[str], directory: str | Path, vehicle: str = REFERENCE) -> str:
    """Markdown: per tuned design on ``vehicle`` its objective at the hand setting and tuned, the
    budget, the parameters (hand -> tuned)."""
    from baselines.tuning import SPACES, load

    lines = ["| design | RMSE, hand setting [cm] | screen failed, hand | RMSE, tuned [cm] | screen failed, tuned | "
             "trials x episodes | env steps | wall [s] | parameters (hand -> tuned) |",
             "|---|---:|---|---:|---|---:|---:|---:|---|"]  # fmt: skip
    for name in names:
        r, sp = load(name, directory, vehicle), SPACES[name]
        b = r["budget"]
        params = ", ".join(f"{k} {sp.start[k]:.4g} -> {v:.4g}" for k, v in r["params"].items())
        lines.append(f"| `{name}` (`{r['base']}`) | {r['start_rmse_cm']:.2f} | "
                     f"{' '.join(r['start_stress_failed']) or 'none'} | "
                     f"{r['rmse_cm']:.2f} | {' '.join(r['stress_failed']) or 'none'} | {b['trials']} x "
                     f"{b['episodes_per_trial']} | {b['env_steps']:,} | {b['wall_s']:.0f} | {params} |")  # fmt: skip
    return "\n".join(lines)


def pareto_plot(result: StudyResult, path: str | Path) -> Path:
    """Every trial of a study as (screen points passed, tuning RMSE), the front of the trade the
    design offers (the least RMSE at each number of points passed, where no more points cost less)
    and the setting the one rule took."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    n = SCREEN_POINTS
    passed = np.array([n - len(t["stress_failed"].split()) for t in result.trials])
    rmse = np.array([100 * t["rmse"] for t in result.trials])
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    ax.scatter(passed, rmse, s=10, alpha=0.4, label="trials")
    front, best = [], np.inf
    for k in range(n, -1, -1):  # the front: fewer points only where they buy a lower RMSE
        at = rmse[passed == k]
        if len(at) and at.min() < best:
            best = at.min()
            front.append((k, best))
    ax.plot(*zip(*front, strict=True), "k.-", label="front")
    ax.plot([n - len(result.best.stress_failed)], [100 * result.best.rmse], "r*", ms=12, label="taken (one rule)")
    ax.set(yscale="log", xlabel=f"screen points passed (of {n})", ylabel="tuning RMSE [cm]", title=result.name)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)
