"""Controllers: one conformance test for all, and the analytic controller's designed behaviour."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import quad_env  # noqa: F401
from baselines import CONTROLLERS, LinearErrorController, make_controller
from baselines.base import Controller
from baselines.linear_error import poly_from_poles
from quad_env.bench.evaluation import evaluate
from quad_env.bench.stats import summarize
from quad_env.chain import chain_matrices, z_filter_matrices
from quad_env.params import QuadParams
from quad_env.references import Reference
from quad_env.tasks import OBS, OBS_DIM


def predict_closed_loop(
    controller: Controller,
    reference: Reference,
    n_steps: int,
    T: float,
    vz_bandwidth: float,
    p0: np.ndarray,
    v0: np.ndarray,
    action_high: np.ndarray | None = None,
) -> np.ndarray:
    """Positions of the *linear* closed loop: the controller on the exact integrator chains.

    x and y are quadruple integrators, z a double integrator behind the layer's v_z filter (or
    held v_z), each action held over T -- the plant the exact env must be on the nominal model.
    The controller sees the observation the env would build from that linear state; its action
    is clipped to +-``action_high`` (the env's Box) as the env does.

    Returns:
        (n_steps + 1, 3) positions, row 0 = p0 (start at rest, level).
    """
    A4, b4 = chain_matrices(4, T)
    Az, bz = z_filter_matrices(vz_bandwidth, T) if vz_bandwidth > 0 else chain_matrices(2, T)
    sx = np.array([p0[0], v0[0], 0.0, 0.0])
    sy = np.array([p0[1], v0[1], 0.0, 0.0])
    sz = np.zeros(len(bz))
    sz[0], sz[1] = p0[2], v0[2]
    obs = np.zeros(OBS_DIM)
    out = [np.array([sx[0], sy[0], sz[0]])]
    controller.reset()
    for k in range(n_steps):
        r = reference.derivatives(k * T)
        z_full = np.array([sz[0], sz[1], *(sz[2:4] if len(sz) == 4 else (0.0, 0.0))])
        for i, s in enumerate((sx, sy, z_full)):
            obs[[OBS.e_p.start + i, OBS.e_v.start + i, OBS.e_a.start + i, OBS.e_j.start + i]] = s - r[:4, i]
        obs[OBS.ref_acc], obs[OBS.ref_jerk], obs[OBS.ref_snap] = r[2], r[3], r[4]
        v = controller.predict(obs.astype(np.float32))[0].astype(np.float64)
        if action_high is not None:
            v = np.clip(v, -action_high, action_high)
        sx, sy, sz = A4 @ sx + b4 * v[0], A4 @ sy + b4 * v[1], Az @ sz + bz * v[2]
        out.append(np.array([sx[0], sy[0], sz[0]]))
    return np.array(out)


def env_for(ctrl, **kwargs):
    return gym.make("quad_env/Hover-v0", reset_noise_scale=0.0, **{**ctrl.env_kwargs(), **kwargs})


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_conformance_interface_and_hover(name):
    """Every controller: SB3-style predict on single and batched obs, reset, and at hover one
    step commands exactly the hover thrust (where its inner loop reads the IMU-like sensor: the
    total to 5 %; its rotors answer the sensor's noise and bias through the attitude law)."""
    ctrl = make_controller(name)
    env = env_for(ctrl)
    obs, _ = env.reset(seed=0)
    if getattr(ctrl, "privileged", False):  # the bound reads one env's truth: bound to it, no batch
        ctrl.bind(env)
    action, state = ctrl.predict(obs, deterministic=True)
    assert state is None and action.shape == env.action_space.shape and action.dtype == np.float32
    if ctrl.batched:
        batch, _ = ctrl.predict(np.stack([obs, obs]))
        np.testing.assert_array_equal(batch[0], action)
    else:
        with pytest.raises(ValueError, match="one env at a time"):
            ctrl.predict(np.stack([obs, obs]))
    ctrl.reset()
    _, _, terminated, _, info = env.step(action)
    assert not terminated
    sensed = name.endswith("_imu")
    assert info["thrust"] == pytest.approx(QuadParams().hover_thrust, rel=0.05 if sensed else 1e-6)
    if not sensed:
        np.testing.assert_allclose(info["rotor_thrusts"], QuadParams().hover_thrust / 4, rtol=1e-6)


def test_unknown_controller_raises():
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("lqr")


def test_gains_from_poles():
    c = LinearErrorController(poles_xy=(-1, -2, -3, -4), poles_z=(-5, -6))
    # (s+1)(s+2)(s+3)(s+4) = s^4 + 10 s^3 + 35 s^2 + 50 s + 24; (s+5)(s+6) = s^2 + 11 s + 30
    np.testing.assert_allclose(c.b, [24, 50, 35, 10])
    np.testing.assert_allclose(c.a, [30, 11])
    np.testing.assert_allclose(poly_from_poles([-2 + 1j, -2 - 1j]), [5, 4])
    with pytest.raises(ValueError):
        LinearErrorController(poles_z=(1.0, -1.0))


@pytest.mark.parametrize("reference", ["figure8", "circle", "lemniscate", "random"])
def test_agent_rate_controller_matches_its_discrete_time_design(reference):
    """On nominal, the env under the agent-rate controller is the linear closed loop
    (integrator chains, held v, the layer's v_z filter, same gains, same action Box)."""
    c = LinearErrorController()
    env = gym.make("quad_env/Track-v0", reset_noise_scale=0.0, reference=reference)
    obs, info = env.reset(seed=0)
    positions = [info["position"]]
    for _ in range(500):
        obs, _, terminated, _, info = env.step(c.predict(obs)[0])
        positions.append(info["position"])
        assert not terminated
    pred = predict_closed_loop(c, env.unwrapped.reference, 500, 0.02, 20.0, positions[0], np.zeros(3),
                               env.action_space.high.astype(float))  # fmt: skip
    assert np.abs(np.array(positions) - pred).max() <= 1e-6


def test_agent_rate_figure8_rmse_below_1mm_after_warmup():
    rows = summarize(evaluate(LinearErrorController(), "linear_error", ["nominal"], n_episodes=3))
    assert rows[0].rmse <= 1e-3 and rows[0].failure_rate == 0.0


def test_se3_tracks_nominal_figure8_and_pid_flies():
    """At their published gains (RotorPy's SE(3), PX4's PID): 6.96 and 15.7 cm measured."""
    recs = evaluate(make_controller("se3_rotorpy"), "se3", ["nominal"], n_episodes=2)
    recs += evaluate(make_controller("pid_px4"), "pid", ["nominal"], n_episodes=2)
    rows = {r.controller: r for r in summarize(recs)}
    assert rows["se3"].failure_rate == 0 and rows["se3"].rmse < 0.075
    assert rows["pid"].failure_rate == 0 and rows["pid"].rmse < 0.17


SINGLE = ["payload", "inertia", "thrust_coeff", "motor_lag", "wind_constant_8.5", "wind_sinusoidal_8.5",
          "wind_dryden_8.5", "quadratic_drag", "noise", "delay", "hard"]  # fmt: skip


def test_every_scenario_measurably_degrades_the_analytic_controller():
    recs = evaluate(LinearErrorController(), "linear_error", ["nominal", *SINGLE], n_episodes=2)
    rows = {r.scenario: r for r in summarize(recs)}
    nominal = rows["nominal"].rmse
    for name in SINGLE:
        assert rows[name].rmse > 2.0 * nominal, name


def test_in_loop_variant_is_at_least_as_good_on_nominal():
    recs = evaluate(make_controller("linear_error_in_loop"), "in_loop", ["nominal"], n_episodes=2)
    recs += evaluate(LinearErrorController(), "agent", ["nominal"], n_episodes=2)
    rows = {r.controller: r for r in summarize(recs)}
    assert rows["in_loop"].rmse <= rows["agent"].rmse * 1.01


def test_pid_velocity_integrator_holds_acceleration_clamped_at_one_g():
    """PX4's form: the integrator holds K_i int e_v [m/s^2], so a held unit velocity error grows it
    by K_i T a step up to the clamp (1 g by default) whatever K_i; a bad clamp is refused."""
    from baselines.pid import CascadedPID
    from quad_env.tasks import FULL_OBS_DIM

    obs = np.zeros((1, FULL_OBS_DIM))
    obs[0, OBS.quat] = (1.0, 0.0, 0.0, 0.0)
    obs[0, OBS.e_v] = (-1.0, 0.0, 0.0)  # the vehicle 1 m/s behind the reference along x: e_v = +1 there
    g = QuadParams().gravity
    for k_i in (0.5, 4.0):
        pid = CascadedPID(k_vel_i=(k_i, k_i, k_i))
        for k in range(1, 401):
            pid.act(obs)
            assert pid._i_vel[0, 0] == pytest.approx(min(k_i * 0.02 * k, g), rel=1e-12)
        assert pid._i_vel[0, 1] == 0.0
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="vel_i_limit"):
            CascadedPID(vel_i_limit=bad)
