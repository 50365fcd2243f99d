"""QuadVectorEnv: N quadrotors stepped as one batch (``gym.make_vec(..., vectorization_mode=
"vector_entry_point")``).

Each sub-env is a full :class:`~quad_env.env.QuadEnv` (reset, seeding, scenarios and tasks are
theirs); a step of the batch is done in bulk, with the single env's own row functions:

* **Native path** (the default, ``physics_path == "native"``): per thread, one compiled GIL-free
  loop takes each env of its work items through the whole agent step -- clip the action (and
  pass it through the one-step delay line, if the episode has one) and start the law's command
  row, write the env's state (time, qpos, qvel, rotor activations) and its law-array addresses
  into the thread's ``MjData``, then ``n_substeps`` times: the plant's effects of
  :mod:`quad_env.plant_kernels` (wind and aerodynamic force, rotor-lag switching -- the functions
  ``QuadEnv``'s plant calls) and ``mj_step`` called directly (the law runs as the native
  ``mjcb_control`` of :mod:`quad_env.native`); read the state back, then flat outputs,
  observation, termination and reward with :func:`quad_env.tasks.observe_row` and
  :func:`quad_env.tasks.score_row` -- the functions ``QuadEnv.step`` calls, so the same seeds give
  the same numbers as N single envs (``tests/test_vector.py``, every scenario kind). Dryden gusts
  consume normals the batch draws beforehand from each env's own generator in the same order,
  observation noise is added from it afterwards, as ``QuadEnv`` does. Work items come from a
  shared queue, a few per thread. Envs share one ``MjModel`` unless the scenario draws the plant
  anew per episode or has rotor lag (whose time constants are switched per env and step).
* **Thread-pool path** (``"threads"``, announced by a warning): where compiled code cannot call
  ``mj_step`` (its address not found in the loaded MuJoCo library), a thread pool steps the envs'
  own ``MjData`` (``mj_step`` releases the GIL; the law is still the native callback) between the
  same compiled passes; episodes with per-step plant effects (wind, drag, lag) are stepped singly.
* Envs whose episode needs Python during the physics steps on every path (a sampled or in-loop
  law, a non-linearising layer, no native callback at all, an action delay of several steps) are
  stepped one by one through their own ``QuadEnv.step``: same results, no batch speed.

Between steps the batch's state array is the truth for the batch envs: their own ``MjData`` is
written only when something outside the batch reads it -- the :attr:`QuadVectorEnv.envs` property
brings every sub-env up to date first. Writes into a sub-env's ``MjData`` between steps are not
read back into the batch (reset the env instead).

``info`` has the keys of ``QuadEnv``'s info, each an array over the envs (``termination_reason``
an object array; ``virtual_input`` NaN for layers without one). Autoreset (``autoreset_mode``):
gymnasium's ``SAME_STEP`` by default (what SB3's VecEnv convention needs): a finished env is reset
inside ``step``; its last observation is in ``info["final_obs"]`` and its whole info dict in
``info["final_info"]`` (masks ``"_final_obs"``, ``"_final_info"``). ``NEXT_STEP`` (what
gymnasium's vector observation wrappers, e.g. ``NormalizeObservation``, accept): a finished env
returns its last observation, and the next ``step`` resets it instead of stepping it (its action
unused, reward 0, neither terminated nor truncated; its ``info`` entries then describe no step).
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import os
import queue
import warnings
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from quad_env import MAX_EPISODE_STEPS, native, plant_kernels
from quad_env import kernel as K
from quad_env import program as P
from quad_env.env import QuadEnv
from quad_env.info import INFO_KEYS, step_info
from quad_env.layers import Linearized
from quad_env.physics import installed_control
from quad_env.references import Reference
from quad_env.tasks import ENDINGS

_BASE_YAW = Reference.yaw

#: Values of ``QuadVectorEnv(physics=...)``.
PHYSICS_PATHS = ("auto", "threads", "single")
# Work items per thread of the native path (dynamic balance vs ~10 us of dispatch per item).
_CHUNKS_PER_THREAD = 4


class QuadVectorEnv(gym.vector.VectorEnv):
    """N :class:`QuadEnv` instances as one ``gymnasium.vector.VectorEnv`` (see module docstring).

    Args:
        num_envs: Number of quadrotors N.
        threads: Threads stepping the physics (default: the machine's cores).
        max_episode_steps: Truncation horizon (the registered ids use 500 agent steps).
        physics: Which physics path to use: ``"auto"`` (the fastest this MuJoCo allows: native,
            else threads, else single), or ``"threads"`` / ``"single"`` to force a slower one
            (:attr:`physics_path` says which runs; the results are the same on every path).
        autoreset_mode: ``AutoresetMode.SAME_STEP`` (default) or ``NEXT_STEP`` (or their values,
            ``"SameStep"``, ``"NextStep"``); module docstring.
        **kwargs: ``QuadEnv`` arguments, the same for every sub-env; object arguments (an
            ``ActionLayer``, a ``Reference``, a ``Scenario``) are deep-copied per sub-env, so no
            two envs share one by accident.
    """

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        threads: int | None = None,
        max_episode_steps: int = MAX_EPISODE_STEPS,
        physics: str = "auto",
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        **kwargs: Any,
    ) -> None:
        modes = {m.value: m for m in (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP)}
        mode = modes.get(getattr(autoreset_mode, "value", autoreset_mode))
        if mode is None:
            raise ValueError(f"autoreset_mode must be one of {sorted(modes)}, got {autoreset_mode!r}")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if physics not in PHYSICS_PATHS:
            raise ValueError(f"physics must be one of {PHYSICS_PATHS}, got {physics!r}")
        if kwargs.get("render_mode") is not None:
            raise ValueError("QuadVectorEnv does not render; render a single QuadEnv")
        self.num_envs = int(num_envs)
        self._envs = [QuadEnv(**copy.deepcopy(kwargs)) for _ in range(self.num_envs)]
        for e in self._envs:
            e.release_program()  # the batch runs the program over all of them, on its own rows
        e0 = self._envs[0]
        if not (e0.scenario.random_plant or e0.physics.has_motor_lag):
            for e in self._envs[1:]:  # identical plants, nothing written per step: one MjModel (cache-friendly)
                e.physics.share_model(e0.physics.model)
        self.single_observation_space, self.single_action_space = e0.observation_space, e0.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.max_episode_steps = int(max_episode_steps)
        self.ctrl_dt, self.n_substeps = e0.ctrl_dt, e0.n_substeps
        n, obs_dim, act_dim = self.num_envs, self.single_observation_space.shape[0], self.single_action_space.shape[0]
        # The batch's buffers (Rows): each batchable env's layer and plant work on its own rows.
        self._r = r = P.make_rows(n, act_dim, obs_dim, e0.model.na, e0.n_substeps)
        batchable = all(isinstance(e.layer, Linearized) and e.layer.law == "exact" for e in self._envs)
        if batchable:
            for i, e in enumerate(self._envs):
                e.layer.use_rows(r.cmd[i], r.diag[i], r.counters[i])
        for i, e in enumerate(self._envs):
            e.plant.use_rows(r.plant[i], r.wind[i])
        self._native = batchable and all(e.layer.native for e in self._envs) and physics != "single"
        if batchable and not self._native and physics != "single":
            warnings.warn("QuadVectorEnv: the envs' law does not run as the native callback (unavailable with "
                          "this MuJoCo, or native=False); every env is stepped singly through QuadEnv.step "
                          "(same results, no batch speed)", RuntimeWarning, stacklevel=2)  # fmt: skip
        self._callback = native.callback() if self._native else None
        self._c = P.shared_of(e0)
        # Envs whose batch rows are newer than their own MjData (brought up to date on demand).
        self._stale = np.zeros(n, dtype=bool)
        self._noisy = np.zeros(n, dtype=bool)  # the episode has observation noise
        #: The last observations without the scenario's noise (privileged, as
        #: :meth:`QuadEnv.true_observation`: for a teacher that declares it reads the truth), and a
        #: finished episode's last one (``final_true_obs``, the rows of ``info["final_obs"]``).
        self.true_obs = np.zeros((n, obs_dim), dtype=np.float32)
        self.final_true_obs = np.zeros((n, obs_dim), dtype=np.float32)
        self._steps = np.zeros(n, dtype=np.int64)
        self._pending = np.zeros(n, dtype=bool)  # NEXT_STEP: ended last step, reset by this one
        self._threads = max(1, min(int(threads or os.cpu_count() or 1), self.num_envs))
        self._shared_ref = not e0.task.reference.randomized
        self._fast = np.zeros(n, dtype=bool)
        self._all = np.arange(n)
        self._nat: P.Native | None = None
        self._pool = None
        self._warned_threads = False
        self._physics = physics
        if self._native:
            if physics == "auto":
                self._setup_native(self._threads)
            workers = self._threads - 1 if self._nat is not None else self._threads
            if workers > 0:
                self._pool = cf.ThreadPoolExecutor(workers)  # native: this thread runs a share too
            chunks = np.array_split(np.arange(self.num_envs), self._threads)
            self._chunks = [c for c in chunks if len(c)]
            off = native.offsets()["time"]
            self._a_qpos = np.array([e.data.qpos.ctypes.data for e in self._envs], dtype=np.uint64)
            self._a_qvel = np.array([e.data.qvel.ctypes.data for e in self._envs], dtype=np.uint64)
            self._a_time = np.array([e.data._address + off for e in self._envs], dtype=np.uint64)

    @property
    def physics_path(self) -> str:
        """How batch envs are stepped: ``"native"`` (compiled loops calling ``mj_step``, one per
        thread), ``"threads"`` (a thread pool over the envs' own MjData) or ``"single"`` (no
        native law: every env through its own ``QuadEnv.step``)."""
        return "native" if self._nat is not None else "threads" if self._native else "single"

    @property
    def envs(self) -> list[QuadEnv]:
        """The sub-envs, their MjData brought up to date with the batch first."""
        self._sync()
        return self._envs

    def _sync(self, idx: np.ndarray | None = None) -> None:
        """Write the batch state of stale envs (all, or those in ``idx``) into their MjData."""
        stale = self._stale if idx is None else self._stale[idx]
        if stale.any():
            rows = np.flatnonzero(self._stale) if idx is None else idx[stale]
            P.write_states(rows, self._r.state, self._a_qpos, self._a_qvel, self._a_time)
            for i in rows:
                d = self._envs[i].data
                d.act[:], d.ctrl[:] = self._r.act[i], self._r.thrusts[i]
            self._stale[rows] = False

    def _read_state(self, i: int) -> None:
        """Env i's own MjData state (time, qpos, qvel, activations, command) into its batch rows."""
        d, r = self._envs[i].data, self._r
        r.state[i, 0], r.state[i, 1:8], r.state[i, 8:14] = d.time, d.qpos, d.qvel
        r.act[i] = d.act
        r.thrusts[i] = d.ctrl
        self._stale[i] = False

    def _setup_native(self, threads: int) -> None:
        """Step the batch with compiled loops calling ``mj_step`` directly (one MjData per thread)."""
        m = self._envs[0].model
        nat = P.native_of(self._envs, self.n_substeps)
        if nat is None:
            return
        self._tdatas = [mujoco.MjData(m) for _ in range(threads)]
        self._no_act = np.zeros(1)
        body = self._envs[0].physics.body_id
        threads_data = [P.thread_of(d, body, self._no_act) for d in self._tdatas]
        if any(t is None for t in threads_data):
            return
        self._thread_data = threads_data
        self._sim_dt = float(m.opt.timestep)
        self._bounds: dict[int, np.ndarray] = {}  # work-item bounds per number of batch envs
        self._nat = nat

    # -- reset --------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
        obs = np.zeros((self.num_envs, *self.single_observation_space.shape), dtype=np.float32)
        for i, s in enumerate(seeds):
            obs[i] = self._reset_one(i, s)
        self._pending[:] = False
        return obs, {}

    def _reset_one(self, i: int, seed: int | None) -> np.ndarray:
        e = self._envs[i]
        o, _ = e.reset(seed=seed)
        self._steps[i] = 0
        fx = e.fx
        # The batch path needs compiled physics steps for the plant's per-step effects (the thread
        # pool cannot run them) and takes a delay of at most one step.
        self._fast[i] = self._native and (self._nat is not None or not e.plant.per_substep) and fx.action_delay <= 1
        self._r.delayed[i] = fx.action_delay == 1
        self._r.line[i, 0] = e.layer.neutral_action()
        self._noisy[i] = fx.noise_std is not None
        self._read_state(i)
        self.true_obs[i] = e.true_observation()
        return o

    def privileged(self, rows: np.ndarray | None = None) -> np.ndarray:
        """(len(rows), len(PRIVILEGED)): the current episodes' plant parameters
        (:meth:`quad_env.plant.Effects.privileged`; after an autoreset, the new episode's)."""
        idx = range(self.num_envs) if rows is None else rows
        return np.array([self._envs[i].fx.privileged() for i in idx]).reshape(len(idx), -1)

    # -- step ---------------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions contain NaN or inf")
        n, r = self.num_envs, self._r
        obs = np.empty((n, *self.single_observation_space.shape), dtype=np.float32)
        rewards = np.zeros(n)
        skip = self._pending.copy()  # NEXT_STEP: these envs reset now; their action is not used
        for i in np.flatnonzero(skip):
            obs[i] = self._reset_one(i, None)
        fast_mask = self._fast & ~skip
        fast = self._all if fast_mask.all() else np.flatnonzero(fast_mask)
        slow = np.flatnonzero(~self._fast & ~skip)
        r.ending[:] = 0
        if len(fast):
            self._step_fast(fast, a, obs, rewards)
            if fast is self._all:  # the usual case: one copy, no index arrays
                np.copyto(self.true_obs, obs)
            else:
                self.true_obs[fast] = obs[fast]
            for i in fast[self._noisy[fast]]:
                obs[i] = self._envs[i].apply_noise(obs[i])  # QuadEnv's noise, from the env's generator
        info = self._batch_info()
        terminated = r.ending != 0
        for i in slow:
            obs[i], rewards[i], terminated[i], _, inf = self._envs[i].step(a[i].astype(np.float32))
            self.true_obs[i] = self._envs[i].true_observation()
            for key in INFO_KEYS:
                value = inf[key]
                info[key][i] = np.nan if value is None and key == "virtual_input" else value
        self._steps[~skip] += 1
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        done = terminated | truncated
        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
            self._pending = done
        elif done.any():
            final_obs = np.empty(n, dtype=object)
            final_info = np.empty(n, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = obs[i].copy()
                self.final_true_obs[i] = self.true_obs[i]
                final_info[i] = {key: info[key][i] for key in INFO_KEYS}
                obs[i] = self._reset_one(i, None)
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"], info["_final_info"] = final_info, done.copy()
        return obs, rewards, terminated, truncated, info

    def _batch_info(self) -> dict[str, np.ndarray]:
        """The step's info arrays from the batch rows (rows of singly stepped envs are overwritten)."""
        r = self._r
        reasons = np.full(self.num_envs, None, dtype=object)
        for i in np.flatnonzero(r.ending):
            reasons[i] = ENDINGS[int(r.ending[i])]
        return step_info(time=r.state[:, 0], position=r.state[:, 1:4], reference_position=r.ref[:, 0],
                         velocity=r.state[:, 8:11], diag=r.diag, counters=r.counters, tilt=r.tilt,
                         rotor_thrusts=r.thrusts, virtual_input=r.cmd[:, K.VIRTUAL_INPUT],
                         action_clipped=r.clipped, effort=r.effort, termination_reason=reasons,
                         terms=r.terms)  # fmt: skip

    def _step_fast(self, idx: np.ndarray, a: np.ndarray, obs: np.ndarray, rewards: np.ndarray) -> None:
        """The envs in ``idx`` (all on the batch path): compiled passes around the physics."""
        if self._nat is not None:
            self._step_native(idx, a, obs, rewards)
            self._stale[idx] = True  # their MjData lag behind the batch rows
        else:
            if not self._warned_threads and self._physics == "auto":
                self._warned_threads = True
                warnings.warn("QuadVectorEnv: compiled code cannot call mj_step here (mj_step not found in the "
                              "loaded MuJoCo library, or the model has actuator states); the batch is stepped by "
                              "a thread pool (physics_path 'threads', slower)", RuntimeWarning,
                              stacklevel=3)  # fmt: skip
            P.pre_batch(idx, a, self._r, self._c)
            self._physics_threads(idx)
            self._references(idx, self._r.state[idx, 0])
            P.post_batch(idx, obs, rewards, self._r, self._c)

    def _references(self, idx: np.ndarray, tt: np.ndarray) -> None:
        """Reference derivatives and yaw of the envs in ``idx`` at their times ``tt``."""
        r = self._r
        if self._shared_ref:
            ref = self._envs[0].task.reference
            r.ref[idx] = ref.derivatives_batch(tt)
            if type(ref).yaw is not _BASE_YAW:
                r.yaw[idx] = [ref.yaw(x) for x in tt]
        else:
            for j, i in enumerate(idx):
                r.ref[i] = self._envs[i].task.reference.derivatives(tt[j])
                r.yaw[i] = self._envs[i].task.reference.yaw(tt[j])

    def _step_native(self, idx: np.ndarray, a: np.ndarray, obs: np.ndarray, rewards: np.ndarray) -> None:
        """One agent step of the envs in ``idx``: a :func:`_native_chunk` per work item (GIL-free)."""
        # The reference is needed at the step's end inside the loop: MuJoCo advances time by
        # time += timestep per physics step, so the end time is known exactly beforehand (checked).
        r = self._r
        t_end = r.state[idx, 0]
        for _ in range(self.n_substeps):
            t_end = t_end + self._sim_dt
        self._references(idx, t_end)
        for i in idx[r.plant[idx, plant_kernels.R_KIND] == plant_kernels.DRYDEN]:  # the gusts' normals, drawn in order
            n = P.gust_draws(r.state[i, 0], self.n_substeps, r.plant[i], r.wind[i])
            r.normals[i, :n] = self._envs[i].np_random.standard_normal((n, 3))
        n_threads = len(self._thread_data)
        bounds = self._bounds.get(len(idx))
        if bounds is None:
            n_chunks = max(1, min(_CHUNKS_PER_THREAD * n_threads, len(idx) // 16))  # no tiny items
            bounds = self._bounds[len(idx)] = np.linspace(0, len(idx), n_chunks + 1).astype(np.int64)
        todo = queue.SimpleQueue()
        for k in range(len(bounds) - 1):
            todo.put(k)

        def run(thread: int) -> None:
            th = self._thread_data[thread]
            while True:
                try:
                    k = todo.get_nowait()
                except queue.Empty:
                    return
                P.native_chunk(idx, bounds[k], bounds[k + 1], a, obs, rewards, r, self._c, self._nat, th)

        with installed_control(self._callback):
            futs = [self._pool.submit(run, k) for k in range(1, n_threads)] if self._pool else []
            run(0)
            for f in futs:
                f.result()
        if not np.array_equal(r.state[idx, 0], t_end):
            raise RuntimeError("MuJoCo's time advanced differently than predicted; the reference would be off")

    def _physics_threads(self, idx: np.ndarray) -> None:
        """The physics steps of the envs in ``idx`` on their own MjData (thread pool, native law)."""
        self._sync(idx)
        n_sub, todo = self.n_substeps, set(idx.tolist())

        def run(chunk: np.ndarray) -> None:
            for i in chunk:
                if i in todo:
                    e = self._envs[i]
                    mujoco.mj_step(e.model, e.data, n_sub)

        with installed_control(self._callback):
            if self._pool is None:
                run(self._chunks[0])
            else:
                for f in [self._pool.submit(run, c) for c in self._chunks]:
                    f.result()
        for i in idx:
            self._read_state(i)

    def close(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        for e in self._envs:
            e.close()
