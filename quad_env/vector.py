"""QuadVectorEnv: N quadrotors stepped as one batch (``gym.make_vec(..., vectorization_mode=
"vector_entry_point")``).

Each sub-env is a full :class:`~quad_env.env.QuadEnv` (reset, seeding, scenarios, tasks are
theirs), but a step of the batch is done in bulk:

* one compiled pass clips the actions, starts the law's command rows (one ``(N, N_CMD)`` array)
  and writes the rollout's initial states;
* envs share one ``MjModel`` unless the scenario randomises the plant per episode;
* the physics of all batch envs is one ``mujoco.rollout`` call (C threads, the law as the native
  ``mjcb_control`` of :mod:`quad_env._native`, its per-env arrays found through ``userdata``), so
  no Python runs per env or per RK4 stage; where rollout cannot hold the state (actuator states),
  a thread pool steps the envs' own ``MjData`` (``mj_step`` releases the GIL);
* a second compiled pass stores the final states and computes flat outputs, observations,
  errors, rewards and ending codes with the same row kernels the single env uses
  (:func:`quad_env.tasks.observe_row`, :func:`~quad_env.tasks.assess_row`), so the same seeds
  give the same numbers as N single envs (``tests/test_vector.py``).

Between steps the batch's state array is the truth for these envs: their own ``MjData`` is
written only when something outside the batch reads it -- the :attr:`QuadVectorEnv.envs` property
brings every sub-env up to date first (writing and reading back 1024 ``MjData`` at every step
cost ~0.7 ms, 2-3 % of a step at N = 1024, cProfile). Writes into a sub-env's ``MjData`` between steps are
not read back into the batch (reset the env instead).

Envs whose episode needs Python during the physics steps (wind, drag or lag scenarios, a sampled
or in-loop law, noise, delay, or a non-linearising layer) are stepped one by one through their own
``QuadEnv.step`` -- same results, no batch speed. Autoreset: gymnasium's ``SAME_STEP`` mode: a
finished env is reset inside ``step``; its last observation is in ``info["final_obs"]`` and its
info in ``info["final_info"]`` (masks ``info["_final_obs"]``).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import queue
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numba import carray

from quad_env import MAX_EPISODE_STEPS, _native
from quad_env import _kernel as K
from quad_env.env import QuadEnv
from quad_env.layers import Linearized
from quad_env.references import RandomSmooth, Reference
from quad_env.tasks import FAILURES, assess_row, observe_row

_BASE_YAW = Reference.yaw


# State rows of the batch: (time, qpos[7], qvel[6]), the layout of mujoco.rollout's states.
_NSTATE = 14
# Ending codes of _post_batch: 0 none, 1..5 task failures (FAILURES), _LAW + reason, _SAT.
_LAW, _SAT = 10, 20
# Work items per thread of the native path (dynamic balance vs ~10 us of dispatch per item).
_CHUNKS_PER_THREAD = 4


@K._inline
def _put_state(state, i, t, qpos, qvel):
    """State row i -> MjData views (time cell, qpos, qvel)."""
    t[0] = state[i, 0]
    for k in range(7):
        qpos[k] = state[i, 1 + k]
    for k in range(6):
        qvel[k] = state[i, 8 + k]


@K._inline
def _get_state(state, i, t, qpos, qvel):
    """MjData views (time cell, qpos, qvel) -> state row i."""
    state[i, 0] = t[0]
    for k in range(7):
        state[i, 1 + k] = qpos[k]
    for k in range(6):
        state[i, 8 + k] = qvel[k]


@K._inline
def _pre_row(i, j, actions, high, t, cmd, counters, checked):
    """Clip env ``i``'s action into ``checked[j]`` and start its command row at time t."""
    for k in range(actions.shape[1]):
        checked[j, k] = min(max(actions[i, k], -high[k]), high[k])
    row = cmd[i]
    v, vd, _ = K.vz_profile(t, row)
    row[K.C_VZ0], row[K.C_VZD0] = v, vd
    row[K.C_VX], row[K.C_VY], row[K.C_VZ1] = checked[j, 0], checked[j, 1], checked[j, 2]
    row[K.C_T0] = t
    row[K.C_VYAW] = checked[j, 3] if actions.shape[1] > 3 else 0.0
    for k in range(K.N_COUNT):
        counters[i, k] = 0.0


@K._inline
def _post_row(i, j, state, cmd, prm, ref, yaw_ref, limits, weights, checked, high, term_on_sat, diag, counters,
              obs64, scratch, obs, rewards, ending, tilt):  # fmt: skip
    """Flat outputs, observation, assessment, reward and ending code of env ``i`` (state row i
    already final) -- the same row kernels as ``QuadEnv.step``."""
    qpos, qvel = state[i, 1:8], state[i, 8:14]
    K.law(state[i, 0], qpos, qvel, cmd[i], prm, scratch[i], diag[i])
    o = obs64[i]
    observe_row(qpos, qvel, diag[i], ref[i], yaw_ref[i], o)
    for k in range(len(o)):
        obs[i, k] = o[k]  # float32, as QuadEnv's observation
        o[k] = obs[i, k]  # assessed on the float32 values, as QuadEnv.step does
    pe, ve, tl, code = assess_row(qpos, qvel, o, limits)
    effort = 0.0
    for k in range(checked.shape[1]):
        x = checked[j, k] / high[k]
        effort += x * x
    if counters[i, K.K_BAD] > 0:
        code = _LAW + int(counters[i, K.K_FIRST_BAD])
    elif code == 0 and term_on_sat and counters[i, K.K_SAT] > 0:
        code = _SAT
    ending[i] = code
    tilt[i] = tl
    alive = 0.0 if code != 0 else weights[0]
    rewards[i] = alive - weights[1] * pe - weights[2] * ve - weights[3] * effort


@K._jit
def _pre_batch(idx, actions, high, state, cmd, counters, checked, init):
    """:func:`_pre_row` for the envs in ``idx`` and the rollout's initial states (rows ``j`` of
    ``checked``/``init`` belong to env ``idx[j]``)."""
    for j in range(len(idx)):
        i = idx[j]
        _pre_row(i, j, actions, high, state[i, 0], cmd, counters, checked)
        for k in range(_NSTATE):
            init[j, k] = state[i, k]


@K._jit
def _post_batch(idx, final, state, cmd, prm, ref, yaw_ref, limits, weights, checked, high, term_on_sat, diag,
                counters, obs64, scratch, obs, rewards, ending, tilt):  # fmt: skip
    """After the physics: store the final states, then :func:`_post_row` for the envs in ``idx``."""
    for j in range(len(idx)):
        i = idx[j]
        for k in range(_NSTATE):
            state[i, k] = final[j, k]
        _post_row(i, j, state, cmd, prm, ref, yaw_ref, limits, weights, checked, high, term_on_sat, diag, counters,
                  obs64, scratch, obs, rewards, ending, tilt)  # fmt: skip


@K._jit
def _native_chunk(idx, lo, hi, step_fn, m_addr, d_addr, off, nsub, userdata, actions, high, state, cmd, counters,
                  checked, prm, ref, yaw_ref, limits, weights, term_on_sat, diag, obs64, scratch, obs, rewards, ending,
                  tilt):  # fmt: skip
    """Envs ``idx[lo:hi]`` through one whole agent step on one thread's MjData (``d_addr``):
    :func:`_pre_row`, their state and law arrays into the data, ``nsub`` calls of ``mj_step``
    (the law runs as the native ``mjcb_control``), the final state back, :func:`_post_row`.
    What ``mujoco.rollout`` does, plus the passes around it, with no GIL and no Python per env.

    ``m_addr[i]``: env i's MjModel; ``off``: byte offsets of time, qpos, qvel, ctrl, userdata in
    struct mjData; ``userdata[i]``: the addresses of env i's law arrays (``_native.attach``).
    """
    t_d = carray(_native._f64_ptr(d_addr + off[0]), 1)
    qpos = carray(_native._f64_ptr(_native._load_u64(d_addr + off[1])), 7)
    qvel = carray(_native._f64_ptr(_native._load_u64(d_addr + off[2])), 6)
    ctrl = carray(_native._f64_ptr(_native._load_u64(d_addr + off[3])), 4)
    ud = carray(_native._f64_ptr(_native._load_u64(d_addr + off[4])), _native.N_USERDATA)
    for j in range(lo, hi):
        i = idx[j]
        _pre_row(i, j, actions, high, state[i, 0], cmd, counters, checked)
        _put_state(state, i, t_d, qpos, qvel)
        for k in range(4):
            ctrl[k] = 0.0  # as rollout's zero control: the law writes ctrl at the first stage
        for k in range(_native.N_USERDATA):
            ud[k] = userdata[i, k]
        for _ in range(nsub):
            _native._call_vv(step_fn, m_addr[i], d_addr)
        _get_state(state, i, t_d, qpos, qvel)
        _post_row(i, j, state, cmd, prm, ref, yaw_ref, limits, weights, checked, high, term_on_sat, diag, counters,
                  obs64, scratch, obs, rewards, ending, tilt)  # fmt: skip


@K._jit
def _write_states(idx, state, a_qpos, a_qvel, a_time):
    """Write the state rows of the envs in ``idx`` into their own MjData (raw addresses)."""
    for j in range(len(idx)):
        i = idx[j]
        t = carray(_native._f64_ptr(a_time[i]), 1)
        _put_state(state, i, t, carray(_native._f64_ptr(a_qpos[i]), 7), carray(_native._f64_ptr(a_qvel[i]), 6))


def _ending_reason(code: int) -> str:
    if code >= _SAT:
        return "saturation"
    if code >= _LAW:
        return K.REASON_NAMES[code - _LAW]
    return FAILURES[code]


class QuadVectorEnv(gym.vector.VectorEnv):
    """N :class:`QuadEnv` instances as one ``gymnasium.vector.VectorEnv`` (see module docstring).

    Args:
        num_envs: Number of quadrotors N.
        threads: Threads stepping the physics (default: the machine's cores).
        max_episode_steps: Truncation horizon (the registered ids use 500 agent steps).
        **kwargs: ``QuadEnv`` arguments, the same for every sub-env.
    """

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int = 1, threads: int | None = None, max_episode_steps: int = MAX_EPISODE_STEPS, **kwargs: Any
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if kwargs.get("render_mode") is not None:
            raise ValueError("QuadVectorEnv does not render; render a single QuadEnv")
        self.num_envs = int(num_envs)
        self._envs = [QuadEnv(**kwargs) for _ in range(self.num_envs)]
        e0 = self._envs[0]
        if not e0.scenario.random_plant:
            # Identical plants share one MjModel (cache-friendly, as mujoco.rollout does); resets
            # write the same values into it, between steps, from this thread.
            for e in self._envs[1:]:
                e.physics.model = e0.physics.model
        self.single_observation_space, self.single_action_space = e0.observation_space, e0.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.max_episode_steps = int(max_episode_steps)
        self.ctrl_dt, self.n_substeps = e0.ctrl_dt, e0.n_substeps
        n, obs_dim = self.num_envs, self.single_observation_space.shape[0]
        # One array per quantity; each env's layer works on its row (views keep the addresses).
        self._cmd = np.zeros((n, K.N_CMD))
        self._diag = np.zeros((n, K.N_DIAG))
        self._counters = np.zeros((n, K.N_COUNT))
        self._batchable_layer = all(isinstance(e.layer, Linearized) and e.layer.law == "exact" for e in self._envs)
        if self._batchable_layer:
            for i, e in enumerate(self._envs):
                e.layer.cmd, e.layer.diag, e.layer.counters = self._cmd[i], self._diag[i], self._counters[i]
                e.layer.callback = e.layer._make_callback()  # re-attach to the rows
        self._native = self._batchable_layer and all(_native.available(e.data) for e in self._envs)
        self._callback = _native.callback() if self._native else None
        # Batch state (time, qpos, qvel) per env: the truth for envs on the fast path, whose own
        # MjData is brought up to date only when something outside the batch needs it (the
        # ``envs`` property, a fallback physics step); ``_stale`` marks those rows.
        self._state = np.zeros((n, _NSTATE))
        self._init = np.zeros((n, _NSTATE))
        self._checked = np.zeros((n, self.single_action_space.shape[0]))
        self._stale = np.zeros(n, dtype=bool)
        self._obs64 = np.zeros((n, obs_dim))
        self._scratch = np.zeros((n, 4))
        self._ref = np.zeros((n, 5, 3))
        self._yaw = np.zeros(n)
        self._ending = np.zeros(n, dtype=np.int64)
        self._tilt = np.zeros(n)
        self._steps = np.zeros(n, dtype=np.int64)
        self._prm = e0.layer.ctx.prm
        self._term_on_sat = bool(e0.terminate_on_saturation)
        self._limits = e0.task._limits
        w = e0.task.weights
        self._weights = np.array([w.alive, w.position, w.velocity, w.effort])
        self._high = self.single_action_space.high.astype(np.float64)
        self._threads = max(1, min(int(threads or os.cpu_count() or 1), self.num_envs))
        self._shared_ref = not isinstance(e0.task.reference, RandomSmooth)
        self._fast = np.zeros(n, dtype=bool)
        self._all = np.arange(n)
        self._rollout = None
        self._step_fn = None
        if self._native:
            self._setup_native(self._threads)
        if self._native and self._step_fn is None:
            self._setup_rollout(self._threads)
        # Fallback physics (no usable mujoco.rollout): a thread pool over the envs' own MjData.
        self._pool = None
        if self._step_fn is not None and self._threads > 1:
            self._pool = cf.ThreadPoolExecutor(self._threads - 1)  # this thread runs a share too
        elif self._rollout is None and self._threads > 1:
            self._pool = cf.ThreadPoolExecutor(self._threads)
        chunks = np.array_split(np.arange(self.num_envs), self._threads)
        self._chunks = [[(self._envs[i].model, self._envs[i].data) for i in c] for c in chunks if len(c)]
        if self._native:
            off = _native.offsets()["time"]
            self._a_qpos = np.array([e.data.qpos.ctypes.data for e in self._envs], dtype=np.uint64)
            self._a_qvel = np.array([e.data.qvel.ctypes.data for e in self._envs], dtype=np.uint64)
            self._a_time = np.array([e.data._address + off for e in self._envs], dtype=np.uint64)

    @property
    def physics_path(self) -> str:
        """How batch envs are stepped: ``"native"`` (compiled loops calling ``mj_step``, one per
        thread), ``"rollout"`` (``mujoco.rollout``) or ``"threads"`` (a thread pool over the envs'
        own MjData, where the state holds more than time, qpos and qvel)."""
        return "native" if self._step_fn is not None else "rollout" if self._rollout is not None else "threads"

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
            _write_states(rows, self._state, self._a_qpos, self._a_qvel, self._a_time)
            self._stale[rows] = False

    def _data_state(self, i: int, out: np.ndarray) -> None:
        """Env i's own MjData state (time, qpos, qvel) into the row ``out``."""
        d = self._envs[i].data
        out[0], out[1:8], out[8:14] = d.time, d.qpos, d.qvel

    def _read_state(self, i: int) -> None:
        self._data_state(i, self._state[i])
        self._stale[i] = False

    def _setup_native(self, threads: int) -> None:
        """Step the batch with compiled loops calling ``mj_step`` directly (one MjData per thread)."""
        m = self._envs[0].model
        step = _native.mj_step_address()
        if step is None or mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS) != _NSTATE:
            return
        off = _native.offsets()
        self._off = np.array([off[k] for k in ("time", "qpos", "qvel", "ctrl", "userdata")], dtype=np.uint64)
        self._tdatas = [mujoco.MjData(m) for _ in range(threads)]
        if not all(_native.verify(d) for d in self._tdatas):
            return
        self._d_addr = [d._address for d in self._tdatas]
        self._m_addr = np.array([e.model._address for e in self._envs], dtype=np.uint64)
        self._userdata = np.array([e.data.userdata[: _native.N_USERDATA] for e in self._envs])
        self._sim_dt = float(m.opt.timestep)
        self._bounds: dict[int, np.ndarray] = {}  # work-item bounds per number of batch envs
        self._step_fn = step

    def _setup_rollout(self, threads: int) -> None:
        """Use mujoco.rollout (C threads, no Python per env) where the state is (time, qpos, qvel)."""
        from mujoco import rollout

        S = mujoco.mjtState
        m = self._envs[0].model
        if mujoco.mj_stateSize(m, S.mjSTATE_FULLPHYSICS) != _NSTATE or m.nuserdata != _native.N_USERDATA:
            return
        self._spec_ctrl = int(S.mjSTATE_CTRL | S.mjSTATE_USERDATA)
        n = self.num_envs
        self._rollout = rollout.Rollout(nthread=threads)
        self._rdatas = [mujoco.MjData(m) for _ in range(threads)]
        self._control = np.zeros((n, self.n_substeps, m.nu + m.nuserdata))
        for i, e in enumerate(self._envs):
            self._control[i, :, m.nu :] = e.data.userdata[: m.nuserdata]  # the law's array addresses
        self._rstate = np.zeros((n, self.n_substeps, _NSTATE))
        self._models = [e.model for e in self._envs]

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
        return obs, {}

    def _reset_one(self, i: int, seed: int | None) -> np.ndarray:
        e = self._envs[i]
        o, _ = e.reset(seed=seed)
        self._steps[i] = 0
        fx = e.fx
        self._fast[i] = self._native and not (e.plant.per_substep or fx.noise_std is not None or fx.action_delay)
        self._read_state(i)
        return o

    # -- step ---------------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions contain NaN or inf")
        n = self.num_envs
        obs = np.empty((n, *self.single_observation_space.shape), dtype=np.float32)
        rewards, terminated = np.zeros(n), np.zeros(n, dtype=bool)
        reasons = np.full(n, None, dtype=object)
        fast = self._all if self._fast.all() else np.flatnonzero(self._fast)
        slow = np.flatnonzero(~self._fast)
        if len(fast):
            self._step_fast(fast, a, obs, rewards, terminated, reasons)
        info: dict[str, Any] = {
            "position": self._state[:, 1:4].copy(),
            "reference_position": self._ref[:, 0].copy(),
            "thrust": self._diag[:, K.D_S].copy(),
            "gamma": self._diag[:, K.D_GAMMA].copy(),
            "tilt": self._tilt.copy(),
            "linearization_valid": (self._diag[:, K.D_VALID] > 0) & (self._counters[:, K.K_BAD] == 0),
            "saturation": self._counters[:, K.K_SAT] / np.maximum(self._counters[:, K.K_EVAL], 1.0),
        }
        for i in slow:
            obs[i], rewards[i], terminated[i], _, inf = self._envs[i].step(a[i].astype(np.float32))
            reasons[i] = inf["termination_reason"]
            for key in ("position", "reference_position", "thrust", "gamma", "tilt", "linearization_valid",
                        "saturation"):  # fmt: skip
                info[key][i] = inf[key]
        self._steps += 1
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        info["termination_reason"] = reasons
        done = terminated | truncated
        if done.any():
            final_obs = np.empty(n, dtype=object)
            final_info = np.empty(n, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = obs[i].copy()
                final_info[i] = {"termination_reason": reasons[i], "position": info["position"][i]}
                obs[i] = self._reset_one(i, None)
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"], info["_final_info"] = final_info, done.copy()
        return obs, rewards, terminated, truncated, info

    def _step_fast(self, idx, a, obs, rewards, terminated, reasons) -> None:
        """The envs in ``idx`` (all on the batch path): compiled passes around the physics."""
        m = len(idx)
        every = m == self.num_envs  # the common case: whole arrays, no gathered copies
        checked = self._checked if every else np.empty((m, a.shape[1]))
        if self._step_fn is not None:
            self._step_native(idx, a, checked, obs, rewards)
        else:
            init = self._init if every else np.empty((m, _NSTATE))
            _pre_batch(idx, a, self._high, self._state, self._cmd, self._counters, checked, init)
            if self._rollout is not None:
                final = self._physics_rollout(idx, init, every)
            else:
                final = self._physics_fallback(idx)
            self._references(idx, final[:, 0])
            _post_batch(idx, final, self._state, self._cmd, self._prm, self._ref, self._yaw, self._limits,
                        self._weights, checked, self._high, self._term_on_sat, self._diag, self._counters,
                        self._obs64, self._scratch, obs, rewards, self._ending, self._tilt)  # fmt: skip
        self._stale[idx] = True
        for i in idx[self._ending[idx] != 0]:
            reasons[i] = _ending_reason(int(self._ending[i]))
            terminated[i] = True
            self._envs[i]._needs_reset = True

    def _references(self, idx: np.ndarray, tt: np.ndarray) -> None:
        """Reference derivatives and yaw of the envs in ``idx`` at their times ``tt``."""
        if self._shared_ref:
            ref = self._envs[0].task.reference
            self._ref[idx] = ref.derivatives_batch(tt)
            if type(ref).yaw is not _BASE_YAW:
                self._yaw[idx] = [ref.yaw(x) for x in tt]
        else:
            for j, i in enumerate(idx):
                self._ref[i] = self._envs[i].task.reference.derivatives(tt[j])
                self._yaw[i] = self._envs[i].task.reference.yaw(tt[j])

    def _step_native(self, idx, a, checked, obs, rewards) -> None:
        """One agent step of the envs in ``idx``: a :func:`_native_chunk` per thread (GIL-free)."""
        # The reference is needed at the step's end inside the loop: MuJoCo advances time by
        # time += timestep per physics step, so the end time is known exactly beforehand (checked).
        t_end = self._state[idx, 0]
        for _ in range(self.n_substeps):
            t_end = t_end + self._sim_dt
        self._references(idx, t_end)
        # A few chunks per thread, taken from a shared queue: a thread slowed by the machine
        # takes fewer (the step waits for the slowest thread).
        n_threads = len(self._d_addr)
        bounds = self._bounds.get(len(idx))
        if bounds is None:
            n_chunks = max(1, min(_CHUNKS_PER_THREAD * n_threads, len(idx) // 16))  # no tiny items
            bounds = self._bounds[len(idx)] = np.linspace(0, len(idx), n_chunks + 1).astype(np.int64)
        todo = queue.SimpleQueue()
        for k in range(len(bounds) - 1):
            todo.put(k)
        args = (self._step_fn, self._m_addr, self._off, self.n_substeps, self._userdata, a, self._high, self._state,
                self._cmd, self._counters, checked, self._prm, self._ref, self._yaw, self._limits, self._weights,
                self._term_on_sat, self._diag, self._obs64, self._scratch, obs, rewards, self._ending,
                self._tilt)  # fmt: skip

        def run(thread: int) -> None:
            d_addr = self._d_addr[thread]
            while True:
                try:
                    k = todo.get_nowait()
                except queue.Empty:
                    return
                _native_chunk(idx, bounds[k], bounds[k + 1], args[0], args[1], d_addr, *args[2:])

        prev = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(self._callback)
        try:
            futs = [self._pool.submit(run, k) for k in range(1, n_threads)] if self._pool else []
            run(0)
            for f in futs:
                f.result()
        finally:
            mujoco.set_mjcb_control(prev)
        if not np.array_equal(self._state[idx, 0], t_end):
            raise RuntimeError("MuJoCo's time advanced differently than predicted; the reference would be off")

    def _physics_rollout(self, idx: np.ndarray, init: np.ndarray, every: bool) -> np.ndarray:
        """The envs' physics steps as one mujoco.rollout call (native law, C threads); returns the
        final states (a row per env of ``idx``)."""
        control = self._control if every else self._control[idx]
        models = self._models if every else [self._models[i] for i in idx]
        state = self._rstate[: len(idx)]
        prev = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(self._callback)
        try:
            self._rollout.rollout(models, self._rdatas, init, control, control_spec=self._spec_ctrl,
                                  nstep=self.n_substeps, state=state, skip_checks=True)  # fmt: skip
        finally:
            mujoco.set_mjcb_control(prev)
        return state[:, -1]

    def _physics_fallback(self, idx: np.ndarray) -> np.ndarray:
        """All fast envs' physics steps on their own MjData (threads; native law, GIL released)."""
        self._sync(idx)
        n_sub = self.n_substeps
        prev = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(self._callback)
        try:
            if self._pool is None:
                _step_chunk(self._chunks[0], n_sub, self._fast_ids(0))
            else:
                futs = [self._pool.submit(_step_chunk, c, n_sub, self._fast_ids(k)) for k, c in enumerate(self._chunks)]
                for f in futs:
                    f.result()
        finally:
            mujoco.set_mjcb_control(prev)
        final = np.empty((len(idx), _NSTATE))
        for j, i in enumerate(idx):
            self._data_state(i, final[j])
        return final

    def _fast_ids(self, k: int) -> np.ndarray:
        start = sum(len(c) for c in self._chunks[:k])
        return self._fast[start : start + len(self._chunks[k])]

    def close(self, **kwargs: Any) -> None:
        if self._rollout is not None:
            self._rollout.close()
            self._rollout = None
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        for e in self._envs:
            e.close()


def _step_chunk(chunk: list, n_sub: int, fast: np.ndarray) -> None:
    step = mujoco.mj_step
    for (model, data), f in zip(chunk, fast, strict=True):
        if f:
            step(model, data, n_sub)
