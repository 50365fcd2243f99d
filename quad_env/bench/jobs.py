"""Evaluation at scale: picklable (policy, scenario, seeds) jobs run in a local process pool or on
Ray, with an on-disk cache so that a killed run loses only the jobs in flight. The records are the
same as :func:`quad_env.bench.evaluation.evaluate`'s, whichever backend runs them.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from dataclasses import fields as fields_of
from pathlib import Path
from typing import Any

from baselines.tuning import REFERENCE, tuned_file
from quad_env.bench.cache import Cache, key
from quad_env.bench.evaluation import EpisodeRecord, progress_bar, run_seeds
from quad_env.scenarios import Scenario


@dataclass(frozen=True)
class PolicySpec:
    """A picklable recipe for a policy: ``factory`` is "module:function", called with kwargs;
    ``depends`` names files the policy reads besides its arguments (a tuned setting), whose
    checksums enter the cache key."""

    name: str
    factory: str
    kwargs: tuple[tuple[str, Any], ...] = ()
    depends: tuple[str, ...] = ()

    def build(self) -> Any:
        module, _, func = self.factory.partition(":")
        return getattr(importlib.import_module(module), func)(**dict(self.kwargs))


def controller_spec(name: str, vehicle: str = REFERENCE, tuned_on: str | None = None) -> PolicySpec:
    """The recipe of the baseline ``name`` (:data:`baselines.CONTROLLERS`) for ``vehicle`` (a name of
    :data:`quad_env.params.VEHICLES`; its env is built for it) at the tuned setting of ``tuned_on``
    (default: ``vehicle``'s; another vehicle's is the transfer table's row, labelled ``name@tuned_on``);
    a tuned id depends on its setting's file, so a re-tuned design is evaluated anew rather than
    taken from a job cache."""
    from baselines import CONTROLLERS, tuning_of

    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}")
    tuned = tuning_of(name)
    on = vehicle if tuned_on is None else tuned_on
    depends = (str(tuned_file(tuned, vehicle=on)),) if tuned is not None else ()
    kwargs: tuple[tuple[str, Any], ...] = (("name", name),)
    if vehicle != REFERENCE:
        kwargs += (("params", vehicle),)
    if tuned is not None and on != vehicle:
        kwargs += (("tuned_on", on),)
    label = name if tuned is None or on == vehicle else f"{name}@{on}"
    return PolicySpec(label, "baselines:make_controller", kwargs, depends)


def named_specs(controllers: Sequence[str], agents: Sequence[str], vehicle: str = REFERENCE,
                tuned_on: str | None = None, transfer: bool = False) -> list[PolicySpec]:  # fmt: skip
    """The recipes of baselines by name (for ``vehicle``, tuned on ``tuned_on``: :func:`controller_spec`)
    and saved agents by path, each agent labelled by its run (:func:`quad_env.bench.cli.agent_labels`:
    no two share a label). With ``transfer`` every agent flies ``vehicle`` whatever it trained on
    (``agents.policy.load_policy``'s ``vehicle``), labelled ``<label>@<its vehicle>`` where that
    differs."""
    from quad_env.bench.cli import agent_labels

    specs = [controller_spec(name, vehicle, tuned_on) for name in controllers]
    for label, path in zip(agent_labels(agents), agents, strict=True):
        if not transfer:
            specs.append(PolicySpec(label, "agents.policy:load_policy", (("path", str(path)),)))
            continue
        from agents.policy import vehicle_of

        trained = vehicle_of(path)
        specs.append(PolicySpec(label if trained == vehicle else f"{label}@{trained}", "agents.policy:load_policy",
                                (("path", str(path)), ("vehicle", vehicle))))  # fmt: skip
    return specs


@dataclass(frozen=True)
class Job:
    """One evaluation job: a policy on a scenario (a name of :func:`quad_env.scenarios.make_scenario`,
    or a :class:`~quad_env.scenarios.Scenario` built with its parameters, as the envelope's axes do)
    for some seeds."""

    policy: PolicySpec
    scenario: str | Scenario
    seeds: tuple[int, ...]
    env_id: str = "quad_env/Track-v2"
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    warmup: float = 3.0


def run_job(job: Job) -> list[EpisodeRecord]:
    """Run a job in this process (what pool and Ray workers call)."""
    policy = job.policy.build()
    return run_seeds(policy, job.scenario, job.seeds, job.env_id, dict(job.env_kwargs), job.warmup, job.policy.name)


class TaskPool:
    """Tasks submitted one at a time, results taken as they finish, on one backend for the pool's
    whole life (workers start once: a study that asks for its next trial when one finishes keeps
    every worker busy without paying a pool start per batch).

    Args:
        backend: "process" (a local process pool, the default), "serial" (this process, each task
            run when submitted), or "ray" (the cluster at ``RAY_ADDRESS`` if set, else a local one;
            ``pip install -e .[ray]``).
        workers: Pool size (default: the machine's cores); for a local Ray cluster its CPU count.
        cpus_per_task: CPUs Ray reserves per task.
    """

    def __init__(self, backend: str = "process", workers: int | None = None, cpus_per_task: float = 1.0) -> None:
        if backend not in ("process", "serial", "ray"):
            raise ValueError(f"backend must be 'process', 'serial' or 'ray', got {backend!r}")
        self.backend, self.workers = backend, workers or os.cpu_count() or 1
        self._done: list[tuple[Any, Any]] = []  # serial: finished (tag, result) in order
        self._pending: dict[Any, Any] = {}  # future or Ray ref -> tag
        self._pool: Any = None
        if backend == "process":
            import concurrent.futures as cf
            import multiprocessing as mp

            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"),
                                                initializer=_one_thread)  # fmt: skip
        elif backend == "ray":
            import ray

            if not ray.is_initialized():
                address = os.environ.get("RAY_ADDRESS")
                local = {} if address else {"num_cpus": self.workers}  # an existing cluster has its own size
                ray.init(address=address, include_dashboard=False, log_to_driver=True, **local)  # tasks print
            self._ray, self._cpus = ray, cpus_per_task
            self._remote: dict[Callable, Any] = {}

    def __enter__(self) -> TaskPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        """Tasks submitted and not yet taken by :meth:`next_done`."""
        return len(self._pending) + len(self._done)

    def submit(self, fn: Callable[[Any], Any], item: Any, tag: Any) -> None:
        """Start ``fn(item)`` (``fn`` picklable, module-level); :meth:`next_done` returns it with ``tag``."""
        if self.backend == "serial":
            self._done.append((tag, fn(item)))
        elif self.backend == "process":
            self._pending[self._pool.submit(fn, item)] = tag
        else:
            if fn not in self._remote:
                self._remote[fn] = self._ray.remote(num_cpus=self._cpus, runtime_env={"env_vars": _ONE_THREAD})(fn)
            self._pending[self._remote[fn].remote(item)] = tag

    def next_done(self) -> tuple[Any, Any]:
        """(tag, result) of a finished task, waiting for one if none has finished yet."""
        if self._done:
            return self._done.pop(0)
        if not self._pending:
            raise RuntimeError("no task is pending")
        if self.backend == "process":
            import concurrent.futures as cf

            fut = next(iter(cf.wait(self._pending, return_when=cf.FIRST_COMPLETED).done))
            return self._pending.pop(fut), fut.result()
        ready, _ = self._ray.wait(list(self._pending), num_returns=1)
        return self._pending.pop(ready[0]), self._ray.get(ready[0])

    def close(self) -> None:
        """Shut the pool down (tasks still pending are cancelled where the backend can)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def run_parallel(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    backend: str = "process",
    workers: int | None = None,
    on_done: Callable[[int, Any], None] | None = None,
    cpus_per_task: float = 1.0,
) -> list[Any]:
    """``[fn(x) for x in items]`` on a :class:`TaskPool` backend, in item order; ``on_done(i,
    result)`` as each finishes. A local process pool is not started for one item or one worker
    (those run here, as ``backend="serial"``); ``workers`` defaults to the machine's cores, at most
    the number of items.
    """
    items = list(items)
    results: list[Any] = [None] * len(items)
    if backend == "process" and (workers == 1 or len(items) <= 1):
        backend = "serial"
    n = min(workers or os.cpu_count() or 1, max(1, len(items))) if backend == "process" else workers
    with TaskPool(backend, n, cpus_per_task) as pool:
        for i, x in enumerate(items):
            pool.submit(fn, x, i)
            if backend == "serial":  # report each as it finishes, before the next starts
                _, value = pool.next_done()
                results[i] = value
                if on_done is not None:
                    on_done(i, value)
        while len(pool):
            i, value = pool.next_done()
            results[i] = value
            if on_done is not None:
                on_done(i, value)
    return results


def job_key(job: Job) -> str:
    """Cache key of a job (:func:`quad_env.bench.cache.key`): its policy recipe, scenario, seeds, env
    and warm-up, with the checksum of any model file it loads and of every file it depends on."""
    kwargs = dict(job.policy.kwargs)
    files = tuple(v for v in kwargs.values() if isinstance(v, str) and os.path.isfile(v)) + job.policy.depends
    description = {"policy": job.policy.name, "factory": job.policy.factory, "kwargs": sorted(kwargs.items()),
                   "scenario": scenario_description(job.scenario), "seeds": list(job.seeds), "env_id": job.env_id,
                   "env_kwargs": list(job.env_kwargs), "warmup": job.warmup}  # fmt: skip
    return key(description, files)


def scenario_description(scenario: str | Scenario) -> str:
    """What identifies a job's scenario in its cache key: its name, or for an instance its class and
    every parameter (the scenarios are dataclasses, or a composition that lists its parts)."""
    return scenario if isinstance(scenario, str) else repr(scenario)


def _records(value: Any) -> list[EpisodeRecord] | None:
    """``value`` if it is a list of records with today's fields, else None (a cache miss)."""
    names = {f.name for f in fields_of(EpisodeRecord)}
    ok = isinstance(value, list) and all(isinstance(r, EpisodeRecord) and names <= set(vars(r)) for r in value)
    return value if ok else None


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
    jobs = list(jobs)
    cache = Cache(cache_dir)
    keys = [job_key(job) for job in jobs] if cache_dir is not None else [""] * len(jobs)
    results = [_records(cache.load("eval", k)) if k else None for k in keys]
    reused = sum(r is not None for r in results)
    if reused:
        print(f"reused {reused} of {len(jobs)} evaluation jobs from {cache_dir}", flush=True)
    todo = [i for i, r in enumerate(results) if r is None]
    bar = progress_bar(len(todo), "jobs", progress)

    def done(k: int, records: list[EpisodeRecord]) -> None:
        i = todo[k]
        results[i] = records
        cache.store("eval", keys[i], records)
        bar.update(1)

    run_parallel(run_job, [jobs[i] for i in todo], backend, workers, on_done=done)
    bar.close()
    return [r for rs in results for r in rs]


# Policies may be torch models: one math thread per worker (set before torch is imported).
_ONE_THREAD = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _one_thread() -> None:
    """A pool worker's start: one math thread, and an exit as soon as its parent is gone (a killed
    benchmark or tuning study leaves no worker behind; a spawned worker is not its session's)."""
    import multiprocessing as mp
    import threading
    import time

    os.environ.update(_ONE_THREAD)
    launcher = mp.parent_process()  # the pool's process, even if it died while this one started
    parent = launcher.pid if launcher is not None else os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()
