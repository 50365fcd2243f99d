"""QuadVectorEnv: N quadrotors stepped as one batch (``gym.make_vec(..., vectorization_mode=
"vector_entry_point")``).

Each sub-env is a full :class:`~quad_env.env.QuadEnv` (reset, seeding, scenarios, tasks are
theirs), but a step of the batch is done in bulk:

* actions are checked and clipped as one array;
* the law's command rows of all envs live in one ``(N, N_CMD)`` array, started by one compiled
  call;
* envs share one ``MjModel`` unless the scenario randomises the plant per episode;
* the physics of the N ``MjData`` is stepped by a thread pool: ``mj_step`` releases the GIL and the
  law runs as the native ``mjcb_control`` (:mod:`quad_env._native`), so the threads really run in
  parallel and no Python runs per RK4 stage;
* flat outputs, observations, errors and termination checks of all envs are one compiled pass over
  the same row kernels the single env uses (:func:`quad_env.tasks.observe_row`,
  :func:`~quad_env.tasks.assess_row`), so the same seeds give the same numbers as N single envs
  (``tests/test_vector.py``).

Envs whose episode needs Python during the physics steps (wind, drag or lag scenarios, a sampled
or in-loop law, noise, delay, or a non-linearising layer) are stepped one by one through their own
``QuadEnv.step`` -- same results, no batch speed. Autoreset: gymnasium's ``SAME_STEP`` mode: a
finished env is reset inside ``step``; its last observation is in ``info["final_obs"]`` and its
info in ``info["final_info"]`` (masks ``info["_final_obs"]``).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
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


@K._jit
def _begin_batch(t, actions, cmd, counters):
    for i in range(len(t)):
        row = cmd[i]
        v, vd, _ = K.vz_profile(t[i], row)
        row[K.C_VZ0], row[K.C_VZD0] = v, vd
        row[K.C_VX], row[K.C_VY], row[K.C_VZ1] = actions[i, 0], actions[i, 1], actions[i, 2]
        row[K.C_T0] = t[i]
        row[K.C_VYAW] = 0.0
        counters[i, :] = 0.0


@K._jit
def _gather(idx, a_qpos, a_qvel, a_time, qpos, qvel, t):
    """Copy state and time of the envs in ``idx`` out of their MjData (raw addresses, no Python)."""
    for j in range(len(idx)):
        i = idx[j]
        qpos[i] = carray(_native._f64_ptr(a_qpos[i]), 7)
        qvel[i] = carray(_native._f64_ptr(a_qvel[i]), 6)
        t[i] = carray(_native._f64_ptr(a_time[i]), 1)[0]


@K._jit
def _scatter(idx, state, a_qpos, a_qvel, a_time):
    """Write final rollout states (time, qpos, qvel) back into the envs' own MjData."""
    for j in range(len(idx)):
        i = idx[j]
        qpos = carray(_native._f64_ptr(a_qpos[i]), 7)
        qvel = carray(_native._f64_ptr(a_qvel[i]), 6)
        carray(_native._f64_ptr(a_time[i]), 1)[0] = state[j, 0]
        for k in range(7):
            qpos[k] = state[j, 1 + k]
        for k in range(6):
            qvel[k] = state[j, 8 + k]


@K._jit
def _post_batch(idx, t, qpos, qvel, cmd, prm, ref, yaw_ref, limits, diag, obs, out, scratch):
    """Flat outputs, observation and assessment for the envs in ``idx`` (rows of the batch)."""
    for j in range(len(idx)):
        i = idx[j]
        K.law(t[i], qpos[i], qvel[i], cmd[i], prm, scratch[i], diag[i])
        observe_row(qpos[i], qvel[i], diag[i], ref[i], yaw_ref[i], obs[i])
        pe, ve, tilt, code = assess_row(qpos[i], qvel[i], obs[i].astype(np.float32).astype(np.float64), limits)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = pe, ve, tilt, code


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
        self.envs = [QuadEnv(**kwargs) for _ in range(self.num_envs)]
        e0 = self.envs[0]
        if not e0.scenario.random_plant:
            # Identical plants share one MjModel (cache-friendly, as mujoco.rollout does); resets
            # write the same values into it, between steps, from this thread.
            for e in self.envs[1:]:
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
        self._batchable_layer = all(isinstance(e.layer, Linearized) and e.layer.law == "exact" for e in self.envs)
        if self._batchable_layer:
            for i, e in enumerate(self.envs):
                e.layer.cmd, e.layer.diag, e.layer.counters = self._cmd[i], self._diag[i], self._counters[i]
                e.layer.callback = e.layer._make_callback()  # re-attach to the rows
        self._native = self._batchable_layer and all(_native.available(e.data) for e in self.envs)
        self._callback = _native.callback() if self._native else None
        self._qpos_b = np.zeros((n, 7))
        self._qvel_b = np.zeros((n, 6))
        self._obs = np.zeros((n, obs_dim))
        self._out = np.zeros((n, 4))
        self._scratch = np.zeros((n, 4))
        self._ref = np.zeros((n, 5, 3))
        self._yaw = np.zeros(n)
        self._steps = np.zeros(n, dtype=np.int64)
        self._prm = e0.layer.ctx.prm
        self._term_on_sat = bool(e0.terminate_on_saturation)
        self._limits = e0.task._limits
        self._weights = e0.task.weights
        self._threads = max(1, min(int(threads or os.cpu_count() or 1), self.num_envs))
        self._shared_ref = not isinstance(e0.task.reference, RandomSmooth)
        self._fast = np.zeros(n, dtype=bool)
        self._t = np.zeros(n)
        self._rollout = None
        if self._native:
            self._setup_rollout(self._threads)
        # Fallback physics (no usable mujoco.rollout): a thread pool over the envs' own MjData.
        self._pool = None
        if self._rollout is None and self._threads > 1:
            self._pool = cf.ThreadPoolExecutor(self._threads)
        chunks = np.array_split(np.arange(self.num_envs), self._threads)
        self._chunks = [[(self.envs[i].model, self.envs[i].data) for i in c] for c in chunks if len(c)]
        if self._native:
            off = _native.offsets()["time"]
            self._a_qpos = np.array([e.data.qpos.ctypes.data for e in self.envs], dtype=np.uint64)
            self._a_qvel = np.array([e.data.qvel.ctypes.data for e in self.envs], dtype=np.uint64)
            self._a_time = np.array([e.data._address + off for e in self.envs], dtype=np.uint64)

    def _setup_rollout(self, threads: int) -> None:
        """Use mujoco.rollout (C threads, no Python per env) where the state is (time, qpos, qvel)."""
        from mujoco import rollout

        S = mujoco.mjtState
        e0 = self.envs[0]
        m = e0.model
        if mujoco.mj_stateSize(m, S.mjSTATE_FULLPHYSICS) != 1 + m.nq + m.nv or m.nuserdata != _native.N_USERDATA:
            return
        self._spec_ctrl = int(S.mjSTATE_CTRL | S.mjSTATE_USERDATA)
        n = self.num_envs
        self._rollout = rollout.Rollout(nthread=threads)
        self._rdatas = [mujoco.MjData(m) for _ in range(threads)]
        self._init = np.zeros((n, 1 + m.nq + m.nv))
        self._control = np.zeros((n, self.n_substeps, m.nu + m.nuserdata))
        for i, e in enumerate(self.envs):
            self._control[i, :, m.nu :] = e.data.userdata[: m.nuserdata]  # the law's array addresses
        self._rstate = np.zeros((n, self.n_substeps, 1 + m.nq + m.nv))
        self._models = [e.model for e in self.envs]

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
        e = self.envs[i]
        o, _ = e.reset(seed=seed)
        self._steps[i] = 0
        fx = e.fx
        self._fast[i] = self._native and not (e.plant.per_substep or fx.noise_std is not None or fx.action_delay)
        return o

    # -- step ---------------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions contain NaN or inf")
        n = self.num_envs
        obs = np.zeros((n, *self.single_observation_space.shape), dtype=np.float32)
        rewards, terminated = np.zeros(n), np.zeros(n, dtype=bool)
        reasons = np.full(n, None, dtype=object)
        info: dict[str, Any] = {}
        fast = np.flatnonzero(self._fast)
        slow = np.flatnonzero(~self._fast)
        if len(fast):
            self._step_fast(fast, a, obs, rewards, terminated, reasons)
        if len(slow) or not self._native:
            self._qpos_b[:] = [e.physics.qpos for e in self.envs]
        info["position"] = self._qpos_b[:, 0:3].copy()
        info["reference_position"] = self._ref[:, 0].copy()
        info["thrust"] = self._diag[:, K.D_S].copy()
        info["gamma"] = self._diag[:, K.D_GAMMA].copy()
        info["tilt"] = self._out[:, 2].copy()
        info["linearization_valid"] = (self._diag[:, K.D_VALID] > 0) & (self._counters[:, K.K_BAD] == 0)
        info["saturation"] = self._counters[:, K.K_SAT] / np.maximum(self._counters[:, K.K_EVAL], 1.0)
        for i in slow:
            obs[i], rewards[i], terminated[i], _, inf = self.envs[i].step(a[i].astype(np.float32))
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
        envs = self.envs
        high = self.single_action_space.high.astype(np.float64)
        checked = np.clip(a[idx], -high, high)
        _gather(idx, self._a_qpos, self._a_qvel, self._a_time, self._qpos_b, self._qvel_b, self._t)
        cmd, counters = self._cmd[idx], self._counters[idx]
        _begin_batch(self._t[idx], checked, cmd, counters)
        self._cmd[idx], self._counters[idx] = cmd, counters
        if self._rollout is not None:
            self._physics_rollout(idx)
        else:
            self._physics()
        _gather(idx, self._a_qpos, self._a_qvel, self._a_time, self._qpos_b, self._qvel_b, self._t)
        tt = self._t[idx]
        if self._shared_ref:
            ref = envs[0].task.reference
            self._ref[idx] = ref.derivatives_batch(tt)
            self._yaw[idx] = [ref.yaw(x) for x in tt] if type(ref).yaw is not _BASE_YAW else 0.0
        else:
            for j, i in enumerate(idx):
                self._ref[i] = envs[i].task.reference.derivatives(tt[j])
                self._yaw[i] = envs[i].task.reference.yaw(tt[j])
        _post_batch(idx, self._t, self._qpos_b, self._qvel_b, self._cmd, self._prm, self._ref, self._yaw,
                    self._limits, self._diag, self._obs, self._out, self._scratch)  # fmt: skip
        w = self._weights
        effort = np.sum((checked / high) ** 2, axis=1)
        pe, ve, code = self._out[idx, 0], self._out[idx, 1], self._out[idx, 3].astype(int)
        bad = self._counters[idx, K.K_BAD] > 0
        sat = self._counters[idx, K.K_SAT] > 0
        ending = np.flatnonzero(bad | (code != 0) | (sat & self._term_on_sat))
        for j in ending:
            i = idx[j]
            reason = K.REASON_NAMES[int(self._counters[i, K.K_FIRST_BAD])] if bad[j] else (FAILURES[code[j]] or None)
            if reason is None:
                reason = "saturation"
            reasons[i] = reason
            terminated[i] = True
            envs[i]._needs_reset = True
        obs[idx] = self._obs[idx]
        alive = np.where(terminated[idx], 0.0, w.alive)
        rewards[idx] = alive - w.position * pe - w.velocity * ve - w.effort * effort

    def _physics_rollout(self, idx: np.ndarray) -> None:
        """The fast envs' physics steps as one mujoco.rollout call (native law, C threads)."""
        init = self._init[idx]
        init[:, 0] = self._t[idx]
        init[:, 1:8] = self._qpos_b[idx]
        init[:, 8:14] = self._qvel_b[idx]
        control = self._control[idx]
        models = self._models if len(idx) == self.num_envs else [self._models[i] for i in idx]
        state = self._rstate[: len(idx)]
        prev = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(self._callback)
        try:
            self._rollout.rollout(models, self._rdatas, init, control, control_spec=self._spec_ctrl,
                                  nstep=self.n_substeps, state=state, skip_checks=True)  # fmt: skip
        finally:
            mujoco.set_mjcb_control(prev)
        _scatter(idx, state[:, -1], self._a_qpos, self._a_qvel, self._a_time)

    def _physics(self) -> None:
        """All fast envs' physics steps of one agent step (threads; native law, GIL released)."""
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
        for e in self.envs:
            e.close()


def _step_chunk(chunk: list, n_sub: int, fast: np.ndarray) -> None:
    step = mujoco.mj_step
    for (model, data), f in zip(chunk, fast, strict=True):
        if f:
            step(model, data, n_sub)
