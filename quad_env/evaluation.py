"""One evaluation path for every controller: fixed seeds, per-episode records, summaries.

Any object with ``predict(obs, deterministic=True) -> (action, state)`` (SB3 models, the
baselines, the trained-agent adapters) and optionally ``reset()`` and ``env_kwargs()`` (what the
env must be built with: action layer, observation) is evaluated the same way:

* Seeds: evaluation episode i of a scenario uses seed ``EVAL_SEED_BASE + i``; training uses seeds
  below ``EVAL_SEED_BASE`` (``agents.train`` enforces it), so the two never overlap. The same seed
  gives every controller the same start state, reference draw and disturbance realisation.
* Metrics per episode, over the window t >= ``warmup`` (default 3 s, after the start transient):
  position RMSE ||p - p_ref||, max error, saturation fraction, control effort (squared action
  relative to the Box half-width), return. A failed (terminated) episode is *not* dropped: the
  rest of its window counts at the divergence bound (3 m), so failures raise the RMSE, and the
  failure rate and termination reasons are reported beside it.
* Summary per controller x scenario: mean with a 95 % Student-t confidence interval over episodes,
  CVaR_0.2 (mean of the worst 20 % of episode RMSEs), failure rate.

:func:`run_jobs` runs (controller, scenario, seed) jobs in a local process pool or on Ray; the
results are the same records either way.
"""

from __future__ import annotations

import contextlib
import csv
import importlib
import math
import os
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import quad_env  # noqa: F401 - registers the ids

EVAL_SEED_BASE = 1_000_000
FAILURE_ERROR = 3.0  # m: the "diverged" termination bound, charged for a failed episode's rest

# Two-sided 95 % Student-t quantiles t_{0.975, df} for df = 1..30 (beyond: an expansion).
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
         2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
         2.052, 2.048, 2.045, 2.042)  # fmt: skip


def eval_seeds(n: int) -> list[int]:
    """The fixed evaluation seeds (disjoint from training seeds)."""
    return [EVAL_SEED_BASE + i for i in range(n)]


def mean_ci95(x: Sequence[float]) -> tuple[float, float]:
    """Mean and half-width of its 95 % Student-t confidence interval (nan half-width for n < 2)."""
    a = np.asarray(x, dtype=float)
    if len(a) == 0:
        return math.nan, math.nan
    if len(a) < 2:
        return float(a.mean()), math.nan
    df = len(a) - 1
    if df <= len(_T975):
        t = _T975[df - 1]
    else:  # Cornish-Fisher expansion of the t quantile around the normal's 1.959964
        z = 1.959964
        t = z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)
    return float(a.mean()), float(t * a.std(ddof=1) / math.sqrt(len(a)))


def cvar(x: Sequence[float], alpha: float = 0.2) -> float:
    """Mean of the worst ``alpha`` fraction (at least one) of the values."""
    a = np.sort(np.asarray(x, dtype=float))[::-1]
    k = max(1, math.ceil(alpha * len(a)))
    return float(a[:k].mean())


@dataclass
class EpisodeRecord:
    """One evaluated episode."""

    controller: str
    scenario: str
    seed: int
    rmse: float
    max_error: float
    failed: bool
    termination_reason: str | None
    steps: int
    saturation: float
    effort: float
    episode_return: float
    time: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    position: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    reference: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))

    def scalars(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("time", "position", "reference"):
            d.pop(k)
        return d


def make_env(policy: Any, scenario: str, env_id: str, env_kwargs: dict | None) -> gym.Env:
    """The env for ``policy`` (its ``env_kwargs()``, if any, over ``env_kwargs``) and ``scenario``."""
    kwargs = dict(env_kwargs or {})
    if hasattr(policy, "env_kwargs"):
        kwargs.update(policy.env_kwargs())
    kwargs["scenario"] = scenario
    return gym.make(env_id, **kwargs)


def run_episode(
    policy: Any, env: gym.Env, seed: int, warmup: float = 3.0, name: str = "", scenario: str = ""
) -> EpisodeRecord:
    """Run one episode of ``policy`` on ``env`` from ``env.reset(seed=seed)``."""
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    dt = env.unwrapped.ctrl_dt
    max_steps = env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else 500
    times, pos, ref, sat, effort = [], [], [], [], []
    ret, reason, terminated, truncated = 0.0, None, False, False
    while not (terminated or truncated):
        action, _ = policy.predict(obs, deterministic=True)
        obs, r, terminated, truncated, info = env.step(action)
        ret += float(r)
        times.append(info["time"])
        pos.append(info["position"])
        ref.append(info["reference_position"])
        sat.append(info["saturation"])
        effort.append(info["effort"])
        reason = info["termination_reason"]
    return _record(name, scenario, seed, times, pos, ref, sat, effort, ret, bool(terminated), reason, warmup, dt,
                   max_steps)  # fmt: skip


def run_episodes(
    policy: Any,
    scenario: str,
    seeds: Sequence[int],
    env_id: str = "quad_env/Track-v1",
    env_kwargs: dict | None = None,
    warmup: float = 3.0,
    name: str = "",
) -> list[EpisodeRecord]:
    """One episode per seed, all at once: ``policy`` acts on the batch of a
    :class:`~quad_env.vector.QuadVectorEnv` (one row per seed) until every first episode has ended.

    The vector env gives the numbers of single envs bit for bit (``tests/test_vector.py``) and the
    baselines act row by row, so their records equal :func:`run_episode`'s; a torch policy's
    batched matrix products could round differently in the last bits
    (``tests/test_agents.py::test_batched_evaluation_of_an_agent_matches_episode_by_episode`` bounds
    the difference). Several times faster than one episode at a time.
    """
    from quad_env.vector import QuadVectorEnv

    kwargs = dict(env_kwargs or {})
    if hasattr(policy, "env_kwargs"):
        kwargs.update(policy.env_kwargs())
    kwargs["scenario"] = scenario
    spec = gym.spec(env_id)
    max_steps = spec.max_episode_steps or 500
    seeds = [int(x) for x in seeds]
    n = len(seeds)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="QuadVectorEnv")  # a slow path is still exact
        venv = QuadVectorEnv(n, threads=1, max_episode_steps=max_steps, **{**spec.kwargs, **kwargs})
    obs, _ = venv.reset(seed=seeds)
    if hasattr(policy, "reset"):
        policy.reset()
    cols = {key: [[] for _ in range(n)] for key in ("time", "position", "reference_position", "saturation", "effort")}
    ret, reason, failed = np.zeros(n), [None] * n, np.zeros(n, dtype=bool)
    alive = np.ones(n, dtype=bool)
    while alive.any():
        action, _ = policy.predict(obs, deterministic=True)
        obs, r, terminated, truncated, info = venv.step(action)
        for i in np.flatnonzero(alive):
            for key, col in cols.items():
                col[i].append(info[key][i])
            ret[i] += float(r[i])
            if terminated[i] or truncated[i]:
                alive[i], failed[i], reason[i] = False, bool(terminated[i]), info["termination_reason"][i]
    venv.close()
    return [_record(name, scenario, seeds[i], cols["time"][i], cols["position"][i], cols["reference_position"][i],
                    cols["saturation"][i], cols["effort"][i], float(ret[i]), bool(failed[i]), reason[i], warmup,
                    venv.ctrl_dt, max_steps) for i in range(n)]  # fmt: skip


def _episodes(policy: Any, scenario: str, seeds: Sequence[int], env_id: str, env_kwargs: dict | None, warmup: float,
              name: str) -> list[EpisodeRecord]:  # fmt: skip
    """One record per seed: all at once (:func:`run_episodes`) for a policy whose ``predict`` takes
    a batch (it says so with ``batched = True``: every baseline and saved agent), else episode by
    episode (:func:`run_episode`), so any SB3-style single-observation policy can be evaluated."""
    if getattr(policy, "batched", False):
        return run_episodes(policy, scenario, seeds, env_id, env_kwargs, warmup, name)
    env = make_env(policy, scenario, env_id, env_kwargs)
    out = [run_episode(policy, env, seed, warmup, name, scenario) for seed in seeds]
    env.close()
    return out


def _record(name: str, scenario: str, seed: int, times: list, pos: list, ref: list, sat: list, effort: list,
            ret: float, terminated: bool, reason: str | None, warmup: float, dt: float,
            max_steps: int) -> EpisodeRecord:  # fmt: skip
    """The record of one episode from its per-step columns."""
    t, p, pr = np.array(times), np.array(pos), np.array(ref)
    err = np.linalg.norm(p - pr, axis=1)
    window = err[t >= warmup - 1e-9]
    n_window = max_steps - round(warmup / dt) + 1
    if terminated:  # charge the rest of the window at the divergence bound
        window = np.concatenate([window, np.full(max(0, n_window - len(window)), FAILURE_ERROR)])
    rmse = float(np.sqrt(np.mean(window**2))) if len(window) else math.nan
    return EpisodeRecord(
        controller=name,
        scenario=scenario,
        seed=seed,
        rmse=rmse,
        max_error=float(window.max()) if len(window) else math.nan,
        failed=bool(terminated),
        termination_reason=reason,
        steps=len(t),
        saturation=float(np.mean(sat)),
        effort=float(np.mean(effort)),
        episode_return=ret,
        time=t,
        position=p,
        reference=pr,
    )


def evaluate(
    policy: Any,
    name: str,
    scenarios: Iterable[str] = ("nominal",),
    n_episodes: int = 5,
    env_id: str = "quad_env/Track-v1",
    env_kwargs: dict | None = None,
    warmup: float = 3.0,
    progress: bool = False,
) -> list[EpisodeRecord]:
    """Evaluate one policy on each scenario over the fixed evaluation seeds (in this process; the
    seeds of a scenario as one batch where the policy takes batches, :func:`_episodes`)."""
    scenarios, records = list(scenarios), []
    bar = _progress(len(scenarios) * n_episodes, f"eval {name}", progress)
    for scenario in scenarios:
        records += _episodes(policy, scenario, eval_seeds(n_episodes), env_id, env_kwargs, warmup, name)
        bar.update(n_episodes)
    bar.close()
    return records


# -- scale-out: independent jobs --------------------------------------------------------------
@dataclass(frozen=True)
class PolicySpec:
    """A picklable recipe for a policy: ``factory`` is "module:function", called with kwargs."""

    name: str
    factory: str
    kwargs: tuple[tuple[str, Any], ...] = ()

    def build(self) -> Any:
        module, _, func = self.factory.partition(":")
        return getattr(importlib.import_module(module), func)(**dict(self.kwargs))


@dataclass(frozen=True)
class Job:
    """One evaluation job: a policy on a scenario for some seeds."""

    policy: PolicySpec
    scenario: str
    seeds: tuple[int, ...]
    env_id: str = "quad_env/Track-v1"
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    warmup: float = 3.0


def run_job(job: Job) -> list[EpisodeRecord]:
    """Run a job in this process (what pool and Ray workers call)."""
    policy = job.policy.build()
    return _episodes(policy, job.scenario, job.seeds, job.env_id, dict(job.env_kwargs), job.warmup, job.policy.name)


def run_parallel(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    backend: str = "process",
    workers: int | None = None,
    on_done: Callable[[int, Any], None] | None = None,
    cpus_per_task: float = 1.0,
) -> list[Any]:
    """``[fn(x) for x in items]`` on a backend, in item order; ``on_done(i, result)`` as each finishes.

    Args:
        fn: A picklable (module-level) function.
        backend: "process" (a local process pool, the default), "serial" (this process), or
            "ray" (the cluster at ``RAY_ADDRESS`` if set, else a local one; ``pip install -e .[ray]``).
        workers: Pool size (default: the machine's cores, at most the number of items); for a local
            Ray cluster its CPU count.
        cpus_per_task: CPUs Ray reserves per task.
    """
    items = list(items)
    results: list[Any] = [None] * len(items)

    def done(i: int, value: Any) -> None:
        results[i] = value
        if on_done is not None:
            on_done(i, value)

    if backend == "serial" or (backend == "process" and (workers == 1 or len(items) <= 1)):
        for i, x in enumerate(items):
            done(i, fn(x))
    elif backend == "process":
        import concurrent.futures as cf
        import multiprocessing as mp

        n = min(workers or os.cpu_count() or 1, len(items))
        with cf.ProcessPoolExecutor(n, mp_context=mp.get_context("spawn"), initializer=_one_thread) as pool:
            futures = {pool.submit(fn, x): i for i, x in enumerate(items)}
            for fut in cf.as_completed(futures):
                done(futures[fut], fut.result())
    elif backend == "ray":
        import ray

        if not ray.is_initialized():
            address = os.environ.get("RAY_ADDRESS")
            local = {} if address else {"num_cpus": workers}  # an existing cluster has its own size
            ray.init(address=address, include_dashboard=False, log_to_driver=True, **local)  # tasks print progress
        remote = ray.remote(num_cpus=cpus_per_task, runtime_env={"env_vars": _ONE_THREAD})(fn)
        refs = [remote.remote(x) for x in items]
        index = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            done(index[ready[0]], ray.get(ready[0]))
    else:
        raise ValueError(f"backend must be 'process', 'serial' or 'ray', got {backend!r}")
    return results


def job_key(job: Job) -> str:
    """Cache key of a job: its policy recipe (with the checksum of any model file it loads),
    scenario, seeds, env and warm-up, and the package version."""
    import hashlib

    from quad_env import __version__

    kwargs = dict(job.policy.kwargs)
    files = {k: _file_digest(v) for k, v in kwargs.items() if isinstance(v, str) and os.path.isfile(v)}
    text = repr((__version__, job.policy.name, job.policy.factory, sorted(kwargs.items()), sorted(files.items()),
                 job.scenario, job.seeds, job.env_id, job.env_kwargs, job.warmup))  # fmt: skip
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _file_digest(path: str) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def run_jobs(
    jobs: Sequence[Job],
    backend: str = "process",
    workers: int | None = None,
    progress: bool = True,
    cache_dir: str | Path | None = None,
) -> list[EpisodeRecord]:
    """Run independent evaluation jobs (:func:`run_parallel`); records in job order.

    With ``cache_dir``, each finished job's records are stored there (atomically, as it finishes)
    under :func:`job_key`, and jobs found there are not run again: a killed run loses only the
    jobs in flight. The number reused is printed.
    """
    import pickle

    jobs = list(jobs)
    results: list[list[EpisodeRecord] | None] = [None] * len(jobs)
    paths: list[Path | None] = [None] * len(jobs)
    if cache_dir is not None:
        Path(cache_dir).mkdir(parents=True, exist_ok=True)
        for i, job in enumerate(jobs):
            paths[i] = Path(cache_dir) / f"eval_{job_key(job)}.pkl"
            if paths[i].exists():
                with open(paths[i], "rb") as f:
                    results[i] = pickle.load(f)
        reused = sum(r is not None for r in results)
        if reused:
            print(f"reused {reused} of {len(jobs)} evaluation jobs from {cache_dir}", flush=True)
    todo = [i for i, r in enumerate(results) if r is None]
    bar = _progress(len(todo), "jobs", progress)

    def done(k: int, records: list[EpisodeRecord]) -> None:
        i = todo[k]
        results[i] = records
        if paths[i] is not None:
            with atomic_open(paths[i], "wb") as f:
                pickle.dump(records, f)
        bar.update(1)

    run_parallel(run_job, [jobs[i] for i in todo], backend, workers, on_done=done)
    bar.close()
    return [r for rs in results for r in rs]


# -- summaries, files, plots ------------------------------------------------------------------
@dataclass
class SummaryRow:
    controller: str
    scenario: str
    episodes: int
    rmse: float
    rmse_ci: float
    max_error: float
    max_error_ci: float
    cvar20_rmse: float
    failure_rate: float
    failures: str
    saturation: float
    effort: float


def summarize(records: Sequence[EpisodeRecord]) -> list[SummaryRow]:
    """One row per (controller, scenario), in first-seen order."""
    groups: dict[tuple[str, str], list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault((r.controller, r.scenario), []).append(r)
    rows = []
    for (ctrl, scen), rs in groups.items():
        rm, rci = mean_ci95([r.rmse for r in rs])
        mm, mci = mean_ci95([r.max_error for r in rs])
        reasons = Counter(r.termination_reason for r in rs if r.failed)
        rows.append(
            SummaryRow(
                controller=ctrl,
                scenario=scen,
                episodes=len(rs),
                rmse=rm,
                rmse_ci=rci,
                max_error=mm,
                max_error_ci=mci,
                cvar20_rmse=cvar([r.rmse for r in rs]),
                failure_rate=sum(r.failed for r in rs) / len(rs),
                failures=", ".join(f"{k}: {v}" for k, v in sorted(reasons.items())) or "-",
                saturation=float(np.mean([r.saturation for r in rs])),
                effort=float(np.mean([r.effort for r in rs])),
            )
        )
    return rows


def _pm(mean: float, ci: float, scale: float, digits: int = 1) -> str:
    if math.isnan(ci):
        return f"{mean * scale:.{digits}f}"
    return f"{mean * scale:.{digits}f} ± {ci * scale:.{digits}f}"


def to_markdown(rows: Sequence[SummaryRow]) -> str:
    """Markdown table: RMSE and max error in cm (mean ± 95 % CI), CVaR, failures, saturation."""
    lines = [
        "| controller | scenario | episodes | RMSE [cm] | max error [cm] | CVaR20 RMSE [cm] | failed | "
        "saturation | effort |",
        "|---|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        failed = f"{r.failure_rate:.0%}" + (f" ({r.failures})" if r.failure_rate else "")
        lines.append(
            f"| {r.controller} | {r.scenario} | {r.episodes} | {_pm(r.rmse, r.rmse_ci, 100, 2)} | "
            f"{_pm(r.max_error, r.max_error_ci, 100, 1)} | {r.cvar20_rmse * 100:.2f} | {failed} | "
            f"{r.saturation:.3f} | {r.effort:.3g} |"
        )
    return "\n".join(lines) + "\n"


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[Any]:
    """``open`` for writing whose file appears complete or not at all: written to a temporary file
    beside ``path`` and renamed over it on success (a killed run leaves no half-written result)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, mode, **kwargs) as f:
            yield f
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_results(records: Sequence[EpisodeRecord], out_dir: str | Path, plots: bool = True) -> list[SummaryRow]:
    """Write episodes.csv, summary.csv, summary.md, episodes.npz (and plots) into ``out_dir``
    (each file atomically)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = summarize(records)
    with atomic_open(out / "episodes.csv", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(records[0].scalars()))
        w.writeheader()
        for r in records:
            w.writerow(r.scalars())
    with atomic_open(out / "summary.csv", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(asdict(rows[0])))
        w.writeheader()
        for row in rows:
            w.writerow(asdict(row))
    with atomic_open(out / "summary.md") as f:
        f.write(to_markdown(rows))
    arrays = {}
    for i, r in enumerate(records):
        key = f"{i:04d}_{r.controller}_{r.scenario}_{r.seed}"
        arrays[f"{key}_time"], arrays[f"{key}_position"], arrays[f"{key}_reference"] = r.time, r.position, r.reference
    with atomic_open(out / "episodes.npz", "wb") as f:
        np.savez_compressed(f, **arrays)
    if plots:
        plot_all(records, rows, out)
    return rows


def read_records(path: str | Path) -> list[EpisodeRecord]:
    """Episode records (scalars only, no trajectories) back from an ``episodes.csv``."""
    out = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            out.append(EpisodeRecord(
                r["controller"], r["scenario"], int(r["seed"]), float(r["rmse"]), float(r["max_error"]),
                r["failed"] == "True", r["termination_reason"] or None, int(r["steps"]), float(r["saturation"]),
                float(r["effort"]), float(r["episode_return"])))  # fmt: skip
    return out


def plot_all(records: Sequence[EpisodeRecord], rows: Sequence[SummaryRow], out: Path) -> None:
    """trajectories_<scenario>.png (top and side views), errors_<scenario>.png, rmse_by_scenario.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(r.scenario for r in records))
    controllers = list(dict.fromkeys(r.controller for r in records))
    for scen in scenarios:
        first = {c: next(r for r in records if r.scenario == scen and r.controller == c) for c in controllers}
        fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
        ref = next(iter(first.values())).reference
        top.plot(ref[:, 0], ref[:, 1], "k--", lw=1, label="reference")
        side.plot(ref[:, 0], ref[:, 2], "k--", lw=1, label="reference")
        for c, r in first.items():
            top.plot(r.position[:, 0], r.position[:, 1], lw=1.2, label=c)
            side.plot(r.position[:, 0], r.position[:, 2], lw=1.2, label=c)
        top.set(xlabel="x [m]", ylabel="y [m]", title=f"top view, {scen} (seed {first[controllers[0]].seed})")
        side.set(xlabel="x [m]", ylabel="z [m]", title="side view")
        for ax in (top, side):
            ax.axis("equal")
            ax.grid(alpha=0.3)
        top.legend(fontsize=8)
        fig.tight_layout()
        _save(fig, out / f"trajectories_{scen}.png")
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for c, r in first.items():
            ax.semilogy(r.time, np.maximum(np.linalg.norm(r.position - r.reference, axis=1), 1e-6), label=c)
        ax.set(xlabel="t [s]", ylabel="||p - p_ref|| [m]", title=f"tracking error, {scen}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
        _save(fig, out / f"errors_{scen}.png")
        plt.close(fig)
    bars = {c: {r.scenario: (r.rmse, r.rmse_ci) for r in rows if r.controller == c} for c in controllers}
    plot_rmse_bars(bars, scenarios, out / "rmse_by_scenario.png")


def plot_rmse_bars(bars: dict[str, dict[str, tuple[float, float]]], scenarios: Sequence[str], path: Path,
                   title: str = "position RMSE after warm-up") -> None:  # fmt: skip
    """Grouped bars, log scale: ``bars[controller][scenario] = (rmse [m], ci95 half-width [m])``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, len(bars))
    fig, ax = plt.subplots(figsize=(min(18.0, max(6.0, 0.3 * len(scenarios) * n)), 4.5))
    width = 0.8 / n
    for j, (c, by_scen) in enumerate(bars.items()):
        means = [by_scen[s][0] * 100 if s in by_scen else np.nan for s in scenarios]
        cis = [0.0 if s not in by_scen or math.isnan(by_scen[s][1]) else by_scen[s][1] * 100 for s in scenarios]
        ax.bar(np.arange(len(scenarios)) + j * width, means, width, yerr=cis, capsize=2, label=c)
    ax.set_xticks(np.arange(len(scenarios)) + 0.4 - width / 2, scenarios, rotation=30, ha="right")
    ax.set(ylabel="RMSE [cm] (95 % CI)", yscale="log", title=title)
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=7, ncol=max(1, n // 8))
    fig.tight_layout()
    _save(fig, Path(path))
    plt.close(fig)


def _save(fig: Any, path: Path) -> None:
    with atomic_open(path, "wb") as f:
        fig.savefig(f, dpi=110, format=path.suffix.lstrip("."))


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, desc: str, enabled: bool) -> Any:
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, leave=False)


# Policies may be torch models: one math thread per worker (set before torch is imported).
_ONE_THREAD = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _one_thread() -> None:
    os.environ.update(_ONE_THREAD)
