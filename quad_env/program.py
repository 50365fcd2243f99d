"""The step program: one agent step of the linearising layer's envs as compiled code, for a
batch of N (:class:`quad_env.vector.QuadVectorEnv`) and for one (:class:`quad_env.env.QuadEnv`).

The per-env buffers are named records (:class:`Rows`, what every env shares :class:`Shared`,
the raw MuJoCo addresses :class:`Native`, a thread's ``MjData`` :class:`Thread`) handed to the
compiled passes as such. One env's step: :func:`pre_row` (clip, delay line, start the law's
command), the plant's per-physics-step effects (:mod:`quad_env.plant_kernels`) and ``mj_step`` called
directly with the law as the native ``mjcb_control`` (:func:`native_chunk`), then
:func:`post_row` (flat outputs, observation, termination and reward with the task's row kernels).
The reference at the step's end and the gust normals (:func:`gust_draws`) are prepared before.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from numba import carray

from quad_env import kernel as K
from quad_env import native, plant_kernels
from quad_env.layers import effort_row
from quad_env.tasks import REWARD_TERMS, observe_row, score_row

#: State row of one vehicle: (time, qpos[7], qvel[6]).
NSTATE = 14
#: ``Rows.ending`` of an env whose action had a NaN or inf: it was not stepped.
BAD_ACTION = -1


@K.inline
def put_state(state, i, t, qpos, qvel):
    """State row i -> MjData views (time cell, qpos, qvel)."""
    t[0] = state[i, 0]
    for k in range(7):
        qpos[k] = state[i, 1 + k]
    for k in range(6):
        qvel[k] = state[i, 8 + k]


@K.inline
def get_state(state, i, t, qpos, qvel):
    """MjData views (time cell, qpos, qvel) -> state row i."""
    state[i, 0] = t[0]
    for k in range(7):
        state[i, 1 + k] = qpos[k]
    for k in range(6):
        state[i, 8 + k] = qvel[k]


class Rows(NamedTuple):
    """The batch's per-env buffers: row i of each is env i's. Passed to the compiled passes as one
    record, so no pass can take one buffer for another."""

    state: np.ndarray  # (n, 14): time, qpos[7], qvel[6] -- the truth for envs on the batch path
    cmd: np.ndarray  # (n, N_CMD): the law's command rows (the envs' layers work on them)
    diag: np.ndarray  # (n, N_DIAG): the law's diagnostics
    counters: np.ndarray  # (n, N_COUNT): the law's counters of the current agent step
    checked: np.ndarray  # (n, act_dim): the step's clipped action
    applied: np.ndarray  # (n, act_dim): the action that acts now (the delay line's output)
    clipped: np.ndarray  # (n,) int64: entries clipped this step
    line: np.ndarray  # (n, 1, act_dim): each env's one-step delay line
    delayed: np.ndarray  # (n,) bool: the episode delays its actions one step
    thrusts: np.ndarray  # (n, 4): rotor commands (MjData.ctrl)
    act: np.ndarray  # (n, na): rotor activations (MjData.act; rotor lag)
    obs64: np.ndarray  # (n, obs_dim): the observation in float64 (scored on its float32 values)
    scratch: np.ndarray  # (n, 4): the law's thrust output when evaluated for flat outputs
    ref: np.ndarray  # (n, 5, 3): reference position and derivatives 1..4 at the step's end
    yaw: np.ndarray  # (n,): reference yaw at the step's end
    ending: np.ndarray  # (n,) int64: ending code (quad_env.tasks.ENDINGS; 0: flying)
    tilt: np.ndarray  # (n,): tilt after the step [rad]
    effort: np.ndarray  # (n,): the action's effort
    terms: np.ndarray  # (n, len(REWARD_TERMS)): the reward terms
    plant: np.ndarray  # (n, plant_kernels.N_ROW): the plant's per-substep effects (quad_env.plant_kernels)
    wind: np.ndarray  # (n, plant_kernels.N_WIND_STATE): wind and gust state
    normals: np.ndarray  # (n, n_substeps, 3): the standard normals each env's gust consumes this step


class Shared(NamedTuple):
    """What every env of the batch shares (one model, one task, one layer configuration)."""

    prm: np.ndarray  # the law's parameters (kernel.pack_params)
    low: np.ndarray  # the action Box
    high: np.ndarray
    mid: np.ndarray
    half: np.ndarray
    limits: np.ndarray  # the task's termination limits (tasks.score_row)
    weights: np.ndarray  # the packed reward weights
    term_on_sat: bool


class Native(NamedTuple):
    """Raw MuJoCo addresses of the native path (quad_env.native): checked at construction."""

    step_fn: int  # mj_step in the loaded library
    m_addr: np.ndarray  # (n,) uint64: each env's MjModel
    dyn_addr: np.ndarray  # (n,) uint64: each env's actuator_dynprm (rotor-lag switching)
    off: np.ndarray  # (5,) uint64: byte offsets of time, qpos, qvel, ctrl, userdata in struct mjData
    nsub: int  # physics steps per agent step
    userdata: np.ndarray  # (n, N_USERDATA): the addresses of each env's law arrays
    own: bool  # the thread's MjData is the env's own (a single env): it holds the state, not the rows
    slot: int  # own: the address of MuJoCo's mjcb_control global, which the chunk sets around its steps
    law: int  # own: the native law's address (what the chunk installs there)


class Thread(NamedTuple):
    """One worker thread's own MjData (its address, its body's xfrc_applied row, its act array)."""

    d_addr: int
    f_addr: int
    act_addr: int


@K.inline
def pre_row(i, actions, r, c):
    """Env i's agent step up to the physics, with the functions ``QuadEnv.step`` uses: clip the
    action (``ActionLayer.check``), pass it through the one-step delay line where the episode has
    one, start the law's command row (``Linearized.begin``), zero the step's counters."""
    r.clipped[i] = K.clip_row(actions[i], c.low, c.high, r.checked[i])
    if r.delayed[i]:
        K.delay_row(r.line[i], r.checked[i], r.applied[i])
        K.start_command(r.state[i, 0], r.cmd[i], r.applied[i], actions.shape[1])
    else:
        K.start_command(r.state[i, 0], r.cmd[i], r.checked[i], actions.shape[1])
    for k in range(K.N_COUNT):
        r.counters[i, k] = 0.0


@K.inline
def post_row(i, obs, rewards, r, c):
    """Flat outputs, observation, termination and reward of env i (state row i final) with the
    row kernels ``QuadEnv.step`` uses."""
    qpos, qvel = r.state[i, 1:8], r.state[i, 8:14]
    K.law(r.state[i, 0], qpos, qvel, r.cmd[i], c.prm, r.scratch[i], r.diag[i])
    o = r.obs64[i]
    observe_row(qpos, qvel, r.diag[i], r.ref[i], r.yaw[i], o)
    for k in range(len(o)):
        obs[i, k] = o[k]  # float32, as QuadEnv's observation
        o[k] = obs[i, k]  # scored on the float32 values, as QuadEnv.step does
    e = effort_row(r.checked[i], c.mid, c.half)
    r.effort[i] = e
    code, reward, tl = score_row(qpos, qvel, o, c.limits, c.weights, r.counters[i], c.term_on_sat, e, r.terms[i])
    r.ending[i] = code
    r.tilt[i] = tl
    rewards[i] = reward


@K.jit
def pre_batch(idx, actions, r, c):
    """:func:`pre_row` for the envs in ``idx``."""
    for j in range(len(idx)):
        pre_row(idx[j], actions, r, c)


@K.jit
def post_batch(idx, obs, rewards, r, c):
    """:func:`post_row` for the envs in ``idx``."""
    for j in range(len(idx)):
        post_row(idx[j], obs, rewards, r, c)


@K.jit
def native_chunk(idx, lo, hi, actions, obs, rewards, r, c, nat, th):
    """Envs ``idx[lo:hi]`` through one whole agent step on one thread's MjData (``th``):
    :func:`pre_row`, their state and law arrays into the data, ``nat.nsub`` calls of ``mj_step``
    (the law runs as the native ``mjcb_control``) each after the plant's effects of
    :mod:`quad_env.plant_kernels` (aerodynamic force into the data's ``xfrc_applied`` row, rotor-lag
    switching in env i's model), the final state, rotor activations and rotor thrusts back,
    :func:`post_row`. No GIL, no Python per env.
    """
    d_addr, off = th.d_addr, nat.off
    t_d = carray(native.f64_ptr(d_addr + off[0]), 1)
    qpos = carray(native.f64_ptr(native.load_u64(d_addr + off[1])), 7)
    qvel = carray(native.f64_ptr(native.load_u64(d_addr + off[2])), 6)
    ctrl = carray(native.f64_ptr(native.load_u64(d_addr + off[3])), 4)
    ud = carray(native.f64_ptr(native.load_u64(d_addr + off[4])), native.N_USERDATA)
    force = carray(native.f64_ptr(th.f_addr), 6)
    na = r.act.shape[1]
    act = carray(native.f64_ptr(th.act_addr), na)
    wind = np.empty(3)
    prev = np.uint64(0)
    if nat.own:  # one env alone on this thread: install the law here, restore what was there after
        prev = native.load_u64(nat.slot)
        native.store_u64(nat.slot, nat.law)
    for j in range(lo, hi):
        i = idx[j]
        finite = True
        for k in range(actions.shape[1]):
            finite = finite and np.isfinite(actions[i, k])
        if not finite:  # refused before anything moves: no NaN reaches the law or MuJoCo
            r.ending[i] = BAD_ACTION
            continue
        if nat.own:  # the env's own MjData is the truth (whatever was written into it since)
            get_state(r.state, i, t_d, qpos, qvel)
        pre_row(i, actions, r, c)
        if not nat.own:
            put_state(r.state, i, t_d, qpos, qvel)
            for k in range(na):
                act[k] = r.act[i, k]
            for k in range(4):
                ctrl[k] = r.thrusts[i, k]  # the last command: rotor-lag switching reads it; the law overwrites it
            for k in range(native.N_USERDATA):
                ud[k] = nat.userdata[i, k]
        for k in range(6):
            force[k] = 0.0
        row, ws = r.plant[i], r.wind[i]
        dynprm = carray(native.f64_ptr(nat.dyn_addr[i]), 4 * plant_kernels.N_DYNPRM)
        n_drawn = 0
        for _ in range(nat.nsub):
            if row[plant_kernels.R_AERO] != 0.0:
                z = r.normals[i, n_drawn]
                if plant_kernels.needs_draw(t_d[0], row, ws):
                    n_drawn += 1
                plant_kernels.aero_force(t_d[0], row, ws, z, qvel, force, wind)
            if row[plant_kernels.R_LAG] != 0.0:
                plant_kernels.lag_switch(row, ctrl, act, dynprm, plant_kernels.N_DYNPRM)
            native.call_vv(nat.step_fn, nat.m_addr[i], d_addr)
        get_state(r.state, i, t_d, qpos, qvel)
        for k in range(na):
            r.act[i, k] = act[k]
        for k in range(4):
            r.thrusts[i, k] = ctrl[k]
        post_row(i, obs, rewards, r, c)
    if nat.own:
        native.store_u64(nat.slot, prev)


@K.jit
def write_states(idx, state, a_qpos, a_qvel, a_time):
    """Write the state rows of the envs in ``idx`` into their own MjData (raw addresses)."""
    for j in range(len(idx)):
        i = idx[j]
        t = carray(native.f64_ptr(a_time[i]), 1)
        put_state(state, i, t, carray(native.f64_ptr(a_qpos[i]), 7), carray(native.f64_ptr(a_qvel[i]), 6))


def gust_draws(t0: float, n_substeps: int, row: np.ndarray, wind_state: np.ndarray) -> int:
    """How many normal triples a Dryden wind consumes in the agent step from time ``t0``: one per
    physics step, except the first where the gust was already updated at ``t0``."""
    if row[plant_kernels.R_KIND] != plant_kernels.DRYDEN:
        return 0
    return n_substeps - (1 if t0 <= wind_state[3] else 0)


def make_rows(n: int, act_dim: int, obs_dim: int, na: int, n_substeps: int) -> Rows:
    """Zeroed :class:`Rows` for ``n`` envs."""
    return Rows(
        state=np.zeros((n, NSTATE)), cmd=np.zeros((n, K.N_CMD)), diag=np.zeros((n, K.N_DIAG)),
        counters=np.zeros((n, K.N_COUNT)), checked=np.zeros((n, act_dim)), applied=np.zeros((n, act_dim)),
        clipped=np.zeros(n, dtype=np.int64), line=np.zeros((n, 1, act_dim)), delayed=np.zeros(n, dtype=np.bool_),
        thrusts=np.zeros((n, 4)), act=np.zeros((n, na)), obs64=np.zeros((n, obs_dim)),
        scratch=np.zeros((n, 4)), ref=np.zeros((n, 5, 3)), yaw=np.zeros(n), ending=np.zeros(n, dtype=np.int64),
        tilt=np.zeros(n), effort=np.zeros(n), terms=np.zeros((n, len(REWARD_TERMS))),
        plant=np.zeros((n, plant_kernels.N_ROW)), wind=np.zeros((n, plant_kernels.N_WIND_STATE)),
        normals=np.zeros((n, n_substeps, 3)),
    )  # fmt: skip


def shared_of(env) -> Shared:
    """What the envs of a batch share, from one of them (a bound :class:`~quad_env.env.QuadEnv`)."""
    layer = env.layer
    return Shared(prm=layer.ctx.prm, low=layer.box_low, high=layer.box_high, mid=layer.box_mid,
                  half=layer.box_half, limits=env.task.limits, weights=env.task.packed_weights,
                  term_on_sat=bool(env.terminate_on_saturation))  # fmt: skip


def native_of(envs, n_substeps: int, own: bool = False) -> Native | None:
    """The raw addresses of the native path for ``envs`` (their models and law arrays), or None
    where this MuJoCo or model cannot take it: ``mj_step`` not found in the loaded library, a
    model with state beyond (time, qpos, qvel, act), or another layout of ``actuator_dynprm``
    than the compiled rotor-lag switching assumes. ``own``: one env stepping on its own MjData."""
    m = envs[0].model
    step = native.mj_step_address()
    if step is None or mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS) != NSTATE + m.na:
        return None
    if m.actuator_dynprm.shape != (4, plant_kernels.N_DYNPRM):
        return None
    slot = native.control_slot()
    if own and slot is None:
        return None
    off = native.offsets()
    return Native(
        step_fn=int(step),
        m_addr=np.array([e.model._address for e in envs], dtype=np.uint64),
        dyn_addr=np.array([e.model.actuator_dynprm.ctypes.data for e in envs], dtype=np.uint64),
        off=np.array([off[k] for k in ("time", "qpos", "qvel", "ctrl", "userdata")], dtype=np.uint64),
        nsub=int(n_substeps),
        userdata=np.array([e.data.userdata[: native.N_USERDATA] for e in envs]),
        own=bool(own),
        slot=slot[0] if own else 0,
        law=slot[1] if own else 0,
    )


def thread_of(data: mujoco.MjData, body: int, no_act: np.ndarray) -> Thread | None:
    """A :class:`Thread` stepping on ``data`` (``no_act``: a stand-in array for a model without
    activations), or None where the data's layout fails the native layer's check."""
    if not native.verify(data):
        return None
    act = data.act.ctypes.data if data.act.size else no_act.ctypes.data
    return Thread(data._address, data.xfrc_applied[body].ctypes.data, act)


def _entry_point(dispatcher, args: tuple):
    """The compiled entry of ``dispatcher`` for exactly these argument types, called without
    numba's per-call type dispatch (two thirds of a one-env call's overhead); the arguments'
    types never change (the same arrays every call). The dispatcher itself where that is not had."""
    import numba

    try:
        sig = tuple(numba.typeof(a) for a in args)
        dispatcher.compile(sig)
        return dispatcher.overloads[sig].entry_point
    except Exception:  # another numba's internals: the ordinary call, the same results
        return dispatcher


class Single:
    """The step program of one :class:`~quad_env.env.QuadEnv` on its own ``MjData``: the batch of
    one, so a single env and the vector env run the same compiled agent step.

    Built by :meth:`of` where the env can take it (the linearising layer's exact law as the native
    callback, and a MuJoCo whose ``mj_step`` compiled code can call); an episode runs on it when its
    action delay is at most one step (:meth:`begin`). The env's layer and plant work on its rows.
    """

    def __init__(self, env, rows: Rows, nat: Native, thread: Thread, no_act: np.ndarray) -> None:
        self.rows, self.nat, self.thread, self._no_act = rows, nat, thread, no_act
        self.shared = shared_of(env)
        self.n_substeps, self.sim_dt = env.n_substeps, float(env.model.opt.timestep)
        self.shape = env.action_space.shape
        self.idx = np.zeros(1, dtype=np.int64)
        self.action = np.zeros((1, *self.shape))
        self.obs = np.zeros((1, *env.observation_space.shape), dtype=np.float32)
        self.reward = np.zeros(1)
        self.on = False  # the current episode runs on the program
        self._dryden = False  # the current episode's wind draws gust normals
        #: Row 0's views the env's info reads (fresh copies are made of the arrays it returns).
        self.state, self.ref0, self.thrusts = rows.state[0], rows.ref[0, 0], rows.thrusts[0]
        self.diag, self.counters, self.terms, self.cmd = rows.diag[0], rows.counters[0], rows.terms[0], rows.cmd[0]
        self._t = np.zeros(1)  # the step's end time, as the reference's argument
        self._args = (self.idx, 0, 1, self.action, self.obs, self.reward, rows, self.shared, nat, thread)
        self._chunk = _entry_point(native_chunk, self._args)

    @classmethod
    def of(cls, env) -> Single | None:
        """The program of ``env``, or None where it cannot run one (it then steps in Python)."""
        from quad_env.layers import Linearized

        layer = env.layer
        if not (isinstance(layer, Linearized) and layer.law == "exact" and layer.native):
            return None
        rows = make_rows(1, env.action_space.shape[0], env.observation_space.shape[0], env.model.na, env.n_substeps)
        no_act = np.zeros(1)
        thread = thread_of(env.data, env.physics.body_id, no_act)
        if thread is None:
            return None
        layer.use_rows(rows.cmd[0], rows.diag[0], rows.counters[0])
        env.plant.use_rows(rows.plant[0], rows.wind[0])
        nat = native_of([env], env.n_substeps, own=True)
        return None if nat is None else cls(env, rows, nat, thread, no_act)

    def begin(self, delay: int, neutral: np.ndarray) -> None:
        """A new episode with ``delay`` agent steps of action delay (on the program if <= 1)."""
        self.on = delay <= 1
        self._dryden = bool(self.rows.plant[0, plant_kernels.R_KIND] == plant_kernels.DRYDEN)
        self.rows.delayed[0] = delay == 1
        self.rows.line[0, 0] = neutral

    def step(self, action: np.ndarray, t0: float, reference, rng: np.random.Generator) -> None:
        """One agent step from time ``t0``: the action checked, the reference at the step's end
        (``reference``: the task's, :meth:`~quad_env.references.Reference.derivatives`), the gust
        normals from ``rng``, then :func:`native_chunk`; the results are in :attr:`rows`."""
        if np.shape(action) != self.shape:
            raise ValueError(f"linearized action must have shape {self.shape}, got {np.shape(action)}")
        r = self.rows
        self.action[0] = action
        t_end = t0
        for _ in range(self.n_substeps):
            t_end = t_end + self.sim_dt
        self._t[0] = t_end
        reference.derivatives_into(self._t, r.ref)
        r.yaw[0] = reference.yaw(t_end)
        if self._dryden:  # a refused action must not consume the env's random numbers: checked first
            if not np.isfinite(self.action).all():
                raise ValueError(f"linearized action contains NaN or inf: {self.action[0]}")
            n = gust_draws(t0, self.n_substeps, r.plant[0], r.wind[0])
            r.normals[0, :n] = rng.standard_normal((n, 3))
        self._chunk(*self._args)  # it installs the law around its physics steps and restores the slot
        if r.ending[0] == BAD_ACTION:  # refused inside, before anything moved
            raise ValueError(f"linearized action contains NaN or inf: {self.action[0]}")
        if r.state[0, 0] != t_end:
            raise RuntimeError("MuJoCo's time advanced differently than predicted; the reference would be off")
