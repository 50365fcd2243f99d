"""QuadEnv: a MuJoCo quadrotor whose default action layer is the exact linearisation [Buhl2011]."""

from __future__ import annotations

import functools
import math
import os
import sys
import warnings
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from quad_env import kernel as K
from quad_env.info import step_info
from quad_env.layers import ActionLayer, LayerContext, make_layer
from quad_env.params import QuadParams, vehicle_params
from quad_env.physics import Physics, installed_control
from quad_env.plant import Effects, Plant
from quad_env.program import Single
from quad_env.references import Reference, vehicle_speed
from quad_env.scenarios import Scenario, make_scenario
from quad_env.tasks import ENDINGS, Envelope, RewardWeights, make_task
from quad_env.vehicles import max_mass_ratio, wind_scale


class QuadEnv(gym.Env):
    r"""
    ## Description
    A quadrotor (by default the AscTec Hummingbird in '+' configuration; ``vehicle="crazyflie"``
    the Crazyflie 2.1 in 'x'; parameters in :class:`~quad_env.params.QuadParams`) simulated by
    MuJoCo. On another vehicle than the Hummingbird the scenarios' magnitudes and the named
    references' speed scale to what it can fly (docs/vehicles.md: the Crazyflie flies the
    references at :func:`~quad_env.references.vehicle_speed` 0.45 and a wind at 0.41 of its named
    speed, :func:`~quad_env.vehicles.wind_scale`). By default an agent commands the
    *virtual inputs* of the exact input-output linearisation of Buhl, Fritsch & Lohmann (2011):
    v = (x'''', y'''', z''). The law (thrust S from eq. 29, quaternion acceleration u from the
    2x2 system of eq. 38, torque from eqs. 21-23, mixer eqs. 2-5) runs at every RK4 stage, so on
    the nominal model the vehicle *is* two quadruple integrators and a double integrator, to
    integrator precision. Tasks: ``Hover`` (reach and hold a set point from a perturbed start) and
    ``Track`` (follow a reference with analytic derivatives up to the 4th). Scenarios add what
    the model does not know (payload, lag, wind, drag, noise, delay).

    ## Action Space
    ``action_layer="linearized"`` (default), ``Box(-v_max, v_max)``, world frame:

    | Num | Action                         | Default bound | Unit   |
    |-----|--------------------------------|---------------|--------|
    | 0   | v_x = x'''' (snap demand)      | +-100         | m/s^4  |
    | 1   | v_y = y''''                    | +-100         | m/s^4  |
    | 2   | v_z = z'' (acceleration demand)| +-8           | m/s^2  |
    | (3) | yaw acceleration feedforward   | +-20          | rad/s^2 (``command_yaw=True``) |

    ``"wrench"``: (S [N] in [0, 4 F_max], M_x, M_y, M_z [N m], body FLU). ``"rotors"``: four thrusts
    [N] in [F_min, F_max] (front, left, rear, right). Out-of-bound actions are clipped (count in
    ``info["action_clipped"]``); NaN or inf raises ``ValueError``. v_x, v_y are held over the agent
    step; v_z passes through a known critically damped filter (20 rad/s) whose exact derivatives
    keep the decoupling exact (``layer_options={"vz_transition": "hold"}`` applies it at once;
    see :class:`~quad_env.layers.Linearized`).

    ## Observation Space
    ``Box(-inf, inf, (23,), float32)``, errors (actual minus reference) in the linearising
    coordinates plus the reference feedforward; the table is in :mod:`quad_env.tasks`
    (``OBS_NAMES``): e_p (3, m), e_v (3, m/s), e_a (3, m/s^2), e_j (3, m/s^3), yaw error (rad),
    yaw rate (rad/s), reference acceleration (3, m/s^2), jerk (3, m/s^3) and snap (3, m/s^4).

    ## Rewards
    Sum of named terms (``quad_env.tasks.REWARD_TERMS``), each in ``info`` as ``reward_<name>``:
    ``alive`` while not terminated; for each error block e of the observation (position,
    velocity, acceleration, jerk) ``-w ||e|| + w_bonus exp(-||e|| / scale)``; ``effort``
    (-w ||a / half-width||^2); ``termination`` (-w once, at the terminating step). Weights:
    ``reward_weights`` (a ``RewardWeights``, a mapping of its fields, or a preset name):

    | term         | v0 (``-v0`` ids)      | v1 (``-v1`` ids)                           |
    |--------------|-----------------------|--------------------------------------------|
    | alive        | +0.5                  | +3.1                                       |
    | position     | -2 ||e_p|| [m]        | -||e_p|| + exp(-||e_p|| / 0.3 m)           |
    | velocity     | -0.2 ||e_v|| [m/s]    | +0.5 exp(-||e_v|| / 0.5 m/s)               |
    | acceleration | 0                     | +0.25 exp(-||e_a|| / 2 m/s^2)              |
    | jerk         | 0                     | +0.25 exp(-||e_j|| / 10 m/s^3)             |
    | effort       | -0.01 ||a/h||^2       | -0.01 ||a/h||^2                            |
    | termination  | 0                     | -20                                        |

    v1 is bounded and >= 0 at every flying step inside the 3 m divergence bound (alive 3.1 =
    1 x 3 m + the largest effort cost), so ending never pays, and a crash costs 20; the linear
    position cost pulls from anywhere, the bonus rewards precision near the reference, and the
    derivative bonuses react to a snap command steps before the position does.

    ## Starting State
    ``start="reference"`` (``Track-v2``): on the reference's flat state at t = 0 -- position and
    velocity from the reference, attitude and thrust from its acceleration and yaw, body rates
    from its jerk (the inverse of the law's flat-output map,
    :func:`~quad_env.linearization.flat_state`), the v_z filter and lagged rotors consistent with
    it -- so a controller that tracks the reference starts with zero error, however fast the
    reference moves at t = 0. ``start="rest"`` (``-v0``, ``-v1``, and Hover, whose set point does
    not move): at rest at the reference's start point, level, yaw = reference yaw. Either is then
    perturbed uniformly by ``reset_noise_scale`` times (0.3 m, 0.3 m/s, 0.15 rad tilt, pi/6 yaw,
    0.3 rad/s; on the reference the tilt and yaw perturb the flat attitude in the body frame).
    ``reset_noise_scale=0`` starts exactly on that state. Defaults: Hover 1.0, Track 0.1.

    ## Episode End
    Terminated (``info["termination_reason"]``): ``crash`` (z < 0.05 m), ``tilt`` (> max_tilt,
    default 70 deg), ``arena`` (|x|, |y| > 4 m or z > 5 m), ``diverged`` (||e_p|| > 3 m),
    ``nonfinite_state``, the law's singular set ``singular_tilt`` (gamma >= -cos max_tilt:
    thrust axis towards horizontal, which also keeps q_p > 0.7 away from the upside-down
    singularity q_p = 0) and ``singular_thrust`` (S <= 5 % m g: the 2x2 input matrix 2 S W is
    singular at S = 0), ``nonfinite`` (law output), and ``saturation`` if
    ``terminate_on_saturation``. Outside its envelope the law never writes NaN/inf: the rotors
    get a finite fallback for the rest of that agent step and the episode ends. Truncated
    only by time (``max_episode_steps`` = 500 agent steps = 10 s at registration).

    ## Arguments
    ``task`` ("track" | "hover"), ``reference`` ("figure8" (default), "lemniscate", "circle",
    "random", "training" (per episode the figure-8 at a drawn speed or a random one),
    "crazyswarm_figure8" (the Crazyflie community's, at its own speed), or a Reference),
    ``action_layer`` ("linearized" | "wrench" | "rotors" | an ActionLayer), ``layer_options``
    (constructor arguments of the named layer, e.g.
    ``{"law": "sampled", "law_dt": 0.002}``), ``scenario`` (name, Scenario or list; see
    :data:`~quad_env.scenarios.SCENARIOS`), ``vehicle`` (a name of
    :data:`~quad_env.params.VEHICLES`, "hummingbird" (default) or "crazyflie", or a QuadParams: the
    model the *law* assumes and the plant is built from), ``ctrl_dt`` (agent period, 0.02 s), ``sim_dt`` (physics step,
    0.005 s, must divide ctrl_dt), ``reset_noise_scale``, ``max_tilt`` [rad],
    ``min_thrust_fraction``, ``arena``, ``yaw_gains`` ((k_p, k_d) of the twist PD law),
    ``terminate_on_saturation``, ``reward_weights`` (RewardWeights, mapping or "v0" / "v1"),
    ``observation`` ("flat" | "full"), ``start`` ("rest" | "reference"),
    ``render_mode`` ("rgb_array" | "human"),
    ``width``, ``height``, ``camera`` ("chase" | "side"). Unknown arguments raise ``TypeError``.

    ## Info
    ``time``, ``position`` and ``reference_position`` (world, m), ``velocity``, ``thrust`` S [N],
    ``gamma``, ``q_p``, ``tilt`` [rad], ``rotor_thrusts`` [N], ``saturation`` (fraction of law
    evaluations this step with a clipped rotor), ``linearization_valid``, ``virtual_input``,
    ``action_clipped``, ``effort`` (squared action / Box half-width), ``termination_reason``,
    ``reward_<term>``.

    ## Privileged information
    Not in the observation or ``info``: :meth:`true_observation` (the last observation before the
    scenario's noise) and ``fx`` (the episode's plant effects, :class:`quad_env.plant.Effects`), read
    only by the benchmark's privileged bound (:mod:`baselines.privileged`) and the critic's
    privileged block.

    ## Version History
    * v2 (``Track-v2``): starts on the reference (``start="reference"``); reward, observation,
      termination and dynamics as v1. The at-rest start stays reachable:
      ``gym.make("quad_env/Track-v2", start="rest")`` is ``Track-v1``.
    * v1: reward v1 (table above); observation, termination and dynamics unchanged. The v0
      reward stays reachable: ``gym.make("quad_env/Track-v1", reward_weights="v0")`` is v0.
    * v0: initial release.
    """

    metadata: ClassVar[dict] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        task: str = "track",
        reference: str | Reference | None = None,
        action_layer: str | ActionLayer = "linearized",
        layer_options: Mapping[str, Any] | None = None,
        scenario: str | Scenario | Iterable[str | Scenario] | None = None,
        vehicle: str | QuadParams = "hummingbird",
        ctrl_dt: float = 0.02,
        sim_dt: float = 0.005,
        reset_noise_scale: float | None = None,
        max_tilt: float = math.radians(70.0),
        min_thrust_fraction: float = 0.05,
        arena: tuple[float, float, float] = (4.0, 4.0, 5.0),
        yaw_gains: tuple[float, float] = (25.0, 10.0),
        terminate_on_saturation: bool = False,
        reward_weights: RewardWeights | Mapping[str, float] | str | None = None,
        observation: str = "flat",
        start: str = "rest",
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str = "chase",
    ) -> None:
        self.ctrl_dt, self.sim_dt = float(ctrl_dt), float(sim_dt)
        if not (math.isfinite(self.ctrl_dt) and math.isfinite(self.sim_dt) and 0 < self.sim_dt <= self.ctrl_dt):
            raise ValueError(f"need 0 < sim_dt <= ctrl_dt, got sim_dt={sim_dt!r}, ctrl_dt={ctrl_dt!r}")
        n_sub = self.ctrl_dt / self.sim_dt
        if abs(n_sub - round(n_sub)) > 1e-9:
            raise ValueError(f"sim_dt={sim_dt} must divide ctrl_dt={ctrl_dt}")
        self.n_substeps = round(n_sub)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
        if len(yaw_gains) != 2 or min(yaw_gains) < 0 or not all(map(math.isfinite, yaw_gains)):
            raise ValueError(f"yaw_gains must be two finite numbers >= 0, got {yaw_gains!r}")
        envelope = Envelope(max_tilt=max_tilt, min_thrust_fraction=min_thrust_fraction, arena=tuple(arena))
        self.params = vehicle_params(vehicle)
        speed = functools.partial(vehicle_speed, self.params)  # asked only for a moving reference named
        self.task = make_task(task, reference, reset_noise_scale, reward_weights, envelope, observation, start, speed)
        given = getattr(reference, "speed", None)  # a moving Reference object: flown as given
        try:
            slow = speed() if given is not None else 1.0
        except ValueError:  # no named reference suits this vehicle: the one given is the way
            slow = 1.0
        if given is not None and given > slow and slow < 1.0:
            warnings.warn(f"the {self.params.name} flies the named references at speed {slow:.3g}; this "
                          f"Reference is flown as given (speed {given:g})", UserWarning, stacklevel=2)  # fmt: skip
        self.scenario = make_scenario(scenario)
        self.scenario.check(self.params, envelope.max_tilt)
        self.physics = Physics(self.params, self.sim_dt, motor_lag=self.scenario.needs_motor_lag)
        self.plant = Plant(self.physics, wind_scale(self.params), max_mass_ratio(self.params))
        prm = K.pack_params(self.params, max_tilt, min_thrust_fraction * self.params.hover_thrust, yaw_gains)
        self.layer = make_layer(action_layer, dict(layer_options) if layer_options else None)
        self.layer.bind(LayerContext(self.physics, self.params, prm, self.ctrl_dt, self.sim_dt, self.task.reference))
        self.action_space = self.layer.action_space
        self.observation_space = self.task.observation_space
        self.terminate_on_saturation = bool(terminate_on_saturation)
        self.render_mode, self._render_size, self._camera = render_mode, (int(width), int(height)), camera
        self._renderer = None
        self._trail: list[np.ndarray] = []  # vehicle positions of the frames rendered
        self._diag = np.zeros(K.N_DIAG)
        self._line = np.zeros((0, self.action_space.shape[0]))  # the action delay line, oldest first
        self._true_obs: np.ndarray | None = None  # the last observation before the noise
        self.fx = Effects()
        self._needs_reset = True
        # "human" is offered only where a window can open (gymnasium's check_env renders every mode
        # listed); asked for without a display, render() says so instead of aborting in GLFW
        modes = [m for m in self.metadata["render_modes"] if m != "human" or has_display() or render_mode == m]
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.ctrl_dt), "render_modes": modes}
        #: The compiled step program (quad_env.program.Single) where the layer allows it, else None;
        #: built at the first reset (a vector env's sub-envs never build theirs: release_program).
        self.program: Single | None = None
        self._build_program = True

    # gymnasium's MuJoCo envs expose these
    @property
    def model(self):
        """The ``mujoco.MjModel``."""
        return self.physics.model

    @property
    def data(self):
        """The ``mujoco.MjData``."""
        return self.physics.data

    @property
    def dt(self) -> float:
        """The agent period ``ctrl_dt`` [s] (Gymnasium's MuJoCo envs call it ``dt``)."""
        return self.ctrl_dt

    @property
    def reference(self) -> Reference:
        """The task's reference trajectory."""
        return self.task.reference

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if self._build_program:
            self.program, self._build_program = Single.of(self), False
        self.fx = self.plant.reset(self.scenario, self.np_random)
        self.physics.ctrl[:] = self.params.hover_thrust / 4.0
        start = self.task.reset(self.np_random, self.physics)
        if start is not None:
            self.physics.ctrl[:] = start.thrust / 4.0
        self._trail.clear()
        self.layer.reset(start)
        self.layer.start_sensor(self.np_random)
        self._line = np.tile(self.layer.neutral_action().astype(np.float64), (self.fx.action_delay, 1))
        self._needs_reset = False
        self.layer.flat_outputs(self._diag)
        obs = self.task.observe(self.physics.time, self.physics, self._diag)
        self.task.terms[:] = 0.0
        info = self._info(obs, None, 0, self.physics.tilt(), 0.0)
        if self.program is not None:
            self.program.begin(self.fx.action_delay, self.layer.neutral_action())
        self._true_obs = obs
        return self.apply_noise(obs), info

    def true_observation(self) -> np.ndarray:
        """The last observation without the scenario's noise (a copy): privileged information
        that no real controller has, for a design that declares it reads the truth (the benchmark's
        privileged bound, :mod:`baselines.privileged`) and never for an agent's observation."""
        if self._true_obs is None:
            raise RuntimeError("call reset() before true_observation()")
        return np.array(self._true_obs, dtype=np.float64)

    def release_program(self) -> None:
        """Step through Python from now on: the layer's and plant's rows become a batch's (the
        vector env, which runs the same program over all its envs, calls it)."""
        self.program, self._build_program = None, False

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode has terminated)")
        if self.program is not None and self.program.on:
            return self._step_program(action)
        checked, n_clipped = self.layer.check(action)
        applied = self._delay(checked)
        self.layer.counters[:] = 0.0
        self.layer.begin(applied, self.physics.time)
        self._advance()
        self.layer.flat_outputs(self._diag)
        obs = self.task.observe(self.physics.time, self.physics, self._diag)
        effort = self.layer.effort(checked)
        reason, reward, tilt = self.task.score(self.physics, obs, self.layer.counters, effort,
                                               self.terminate_on_saturation)  # fmt: skip
        if reason is not None:
            self._needs_reset = True
        info = self._info(obs, reason, n_clipped, tilt, effort)
        if self.render_mode == "human":
            self.render()
        self._true_obs = obs
        return self.apply_noise(obs), reward, reason is not None, False, info

    def _step_program(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One agent step as the compiled program (:class:`quad_env.program.Single`): the same
        numbers as the Python path below, one compiled call."""
        prog = self.program
        prog.step(action, self.physics.data.time, self.task.reference, self.np_random)
        r, st = prog.rows, prog.state.copy()
        reason = ENDINGS[int(r.ending[0])] or None
        if reason is not None:
            self._needs_reset = True
        info = step_info(time=float(st[0]), position=st[1:4], reference_position=prog.ref0.copy(), velocity=st[8:11],
                         diag=prog.diag, counters=prog.counters, tilt=float(r.tilt[0]),
                         rotor_thrusts=prog.thrusts.copy(), virtual_input=prog.cmd[K.VIRTUAL_INPUT],
                         action_clipped=int(r.clipped[0]), effort=float(r.effort[0]), termination_reason=reason,
                         terms=prog.terms)  # fmt: skip
        if self.render_mode == "human":
            self.render()
        self._true_obs = prog.obs[0].copy()
        return self.apply_noise(self._true_obs), float(prog.reward[0]), reason is not None, False, info

    def _advance(self) -> None:
        """The physics steps of one agent step.

        Once the law is invalid the rotors hold its finite fallback to the end of the agent step
        and the step's counters say why (the batched vector env does the same, so both give
        identical results); :meth:`TrackingTask.score` turns that into the termination reason.
        """
        ph, layer, plant = self.physics, self.layer, self.plant
        model, data, mj_step = ph.model, ph.data, mujoco.mj_step
        hooks = layer.needs_substep_hook or plant.per_substep
        with installed_control(layer.callback):
            for k in range(self.n_substeps):
                if hooks:
                    layer.before_substep(k, data.time)
                    plant.before_substep(data.time)
                mj_step(model, data)

    def _delay(self, action: np.ndarray) -> np.ndarray:
        """The action that acts now: ``action`` itself, or the oldest of the scenario's delay line."""
        if not len(self._line):
            return action
        out = np.empty_like(action)
        K.delay_row(self._line, action, out)
        return out

    def apply_noise(self, obs: np.ndarray) -> np.ndarray:
        """The observation as the agent receives it: with the scenario's noise (drawn from this env's
        generator), or unchanged where the episode has none."""
        std = self.fx.noise_std
        if std is None:
            return obs
        std = std[: len(obs)]
        return (obs + std * self.np_random.standard_normal(obs.shape)).astype(np.float32)

    def _info(self, obs: np.ndarray, reason: str | None, n_clipped: int, tilt: float, effort: float) -> dict:
        ph = self.physics
        return step_info(time=ph.time, position=ph.position(), reference_position=self.task.last_reference[0].copy(),
                         velocity=ph.velocity(), diag=self._diag, counters=self.layer.counters, tilt=tilt,
                         rotor_thrusts=ph.rotor_thrusts(), virtual_input=self.layer.virtual_input,
                         action_clipped=n_clipped, effort=effort, termination_reason=reason,
                         terms=self.task.terms)  # fmt: skip

    def render(self) -> np.ndarray | None:
        """An RGB frame (``"rgb_array"``) or the viewer (``"human"``), with the reference drawn in:
        the target (red sphere at the reference position now), the reference path 4 s back and
        ahead (small red dots) and the vehicle's own trail over the frames rendered (blue dots)."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None")
            return None
        self._trail.append(self.physics.position())
        del self._trail[: max(0, len(self._trail) - _TRAIL)]
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                w, h = self._render_size
                try:
                    self._renderer = mujoco.Renderer(self.model, height=h, width=w)
                except Exception as e:  # mujoco.FatalError or an OpenGL error: no context could be made
                    gl = os.environ.get("MUJOCO_GL")
                    raise RuntimeError(
                        f"render_mode='rgb_array' could not create an OpenGL context (MUJOCO_GL={gl!r}): headless, "
                        "set MUJOCO_GL=egl (Debian: apt-get install libegl1) or MUJOCO_GL=osmesa before importing "
                        f"mujoco; the error was: {e}"
                    ) from e
            self._renderer.update_scene(self.data, camera=self._camera)
            for pos, size, rgba in self._markers():
                _add_sphere(self._renderer.scene, pos, size, rgba)
            return self._renderer.render()
        if self._renderer is None:
            if not has_display():
                raise RuntimeError("render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY is unset); use "
                                   "render_mode='rgb_array' headless (MUJOCO_GL=egl)")  # fmt: skip
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            w, h = self._render_size
            self._renderer = MujocoRenderer(self.model, self.data, None, w, h, camera_name=self._camera)
        viewer = self._renderer._get_viewer("human")
        for pos, size, rgba in self._markers():
            viewer.add_marker(pos=pos, size=np.full(3, size), rgba=rgba, type=mujoco.mjtGeom.mjGEOM_SPHERE, label="")
        return self._renderer.render("human")

    def _markers(self) -> list[tuple[np.ndarray, float, np.ndarray]]:
        """(position, radius, rgba) of the reference target, path and the vehicle's trail."""
        t = self.physics.time
        path = self.reference.derivatives_batch(t + np.linspace(-4.0, 4.0, 81))[:, 0]
        out = [(p, 0.012, _PATH_RGBA) for p in path]
        out += [(p, 0.01, _TRAIL_RGBA) for p in self._trail[::2]]
        out.append((self.reference.derivatives(t)[0], 0.04, _TARGET_RGBA))
        return out

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


#: Keys of ``info`` (of ``QuadEnv``; :class:`~quad_env.vector.QuadVectorEnv` gives each as an array).
def has_display() -> bool:
    """True where a window can open: always on macOS and Windows, on Linux when an X or Wayland
    display is set."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


_TRAIL = 100  # rendered frames the vehicle's trail keeps
_TARGET_RGBA = np.array([0.9, 0.1, 0.1, 0.9], dtype=np.float32)
_PATH_RGBA = np.array([0.9, 0.3, 0.3, 0.5], dtype=np.float32)
_TRAIL_RGBA = np.array([0.1, 0.4, 0.9, 0.7], dtype=np.float32)


def _add_sphere(scene: mujoco.MjvScene, pos: np.ndarray, size: float, rgba: np.ndarray) -> None:
    """Append a decorative sphere (no physics) to a rendered scene, if it has room."""
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, size),
                        np.asarray(pos, dtype=np.float64), np.eye(3).ravel(), rgba)  # fmt: skip
    scene.ngeom += 1
