"""The batched vector env and the native law: same numbers as N single envs / the Python law."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import quad_env  # noqa: F401
from quad_env import native
from quad_env.env import QuadEnv
from quad_env.info import INFO_KEYS
from quad_env.params import QuadParams
from quad_env.physics import Physics
from quad_env.vector import QuadVectorEnv


def test_native_offsets_are_the_tested_layout_and_verified():
    """The installed MuJoCo is a tested release: its layout is used, and every layout's fields lie
    inside its struct (the checks never read past sizeof(mjData))."""
    off = native.offsets()
    assert off == {k: native.LAYOUTS[mujoco.__version__][k] for k in native.FIELDS}
    for layout in native.LAYOUTS.values():
        assert all(layout[k] >= 0 and layout[k] + 8 <= layout["size"] for k in native.FIELDS)
    for lag in (False, True):  # models with and without actuator states (different aliasing)
        assert native.verify(Physics(QuadParams(), 0.005, lag).data)


@pytest.mark.parametrize("scenario", ["nominal", "hard"])
def test_native_and_python_callbacks_are_bit_identical(scenario):
    rng = np.random.default_rng(0)
    actions = (rng.uniform(-1, 1, (150, 3)) * [30, 30, 3]).astype(np.float32)
    runs = []
    for use_native in (True, False):
        env = QuadEnv(scenario=scenario, layer_options={"native": use_native})
        out = [env.reset(seed=4)[0]]
        for a in actions:
            obs, r, terminated, _, _ = env.step(a)
            out.append(np.append(obs, r))
            if terminated:
                break
        runs.append(out)
    assert len(runs[0]) == len(runs[1])
    for x, y in zip(*runs, strict=True):
        np.testing.assert_array_equal(x, y)


def test_pyproject_admits_exactly_the_tested_mujoco_releases():
    from pathlib import Path

    import tomllib
    from packaging.requirements import Requirement

    deps = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    (spec,) = [Requirement(d).specifier for d in deps["dependencies"] if Requirement(d).name == "mujoco"]
    assert all(v in spec for v in native.LAYOUTS), (spec, sorted(native.LAYOUTS))
    assert mujoco.__version__ in spec


def test_an_untested_mujoco_release_warns_once_and_flies_the_python_callback():
    """No layout for the release: no native read at all, one warning per process (not one per
    env), and the vector env steps every env singly with the same numbers."""
    import subprocess
    import sys

    code = (
        "import warnings, mujoco, numpy as np\n"
        "mujoco.__version__ = '0.0.0'\n"
        "from quad_env.vector import QuadVectorEnv\n"
        "from quad_env.env import QuadEnv\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    venv = QuadVectorEnv(6)\n"
        "    e = QuadEnv()\n"
        "msgs = [str(x.message) for x in w if 'native law callback' in str(x.message)]\n"
        "assert len(msgs) == 1 and '0.0.0' in msgs[0], msgs\n"
        "assert venv.physics_path == 'single' and not e.layer.native\n"
        "o, _ = venv.reset(seed=3)\n"
        "o2, _ = e.reset(seed=3)\n"
        "a = np.zeros((6, 3), np.float32)\n"
        "assert (venv.step(a)[0][0] == e.step(a[0])[0]).all()\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stdout + proc.stderr


def test_native_callback_is_restored_after_stepping():
    env = QuadEnv()
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    assert mujoco.get_mjcb_control() is None


@pytest.mark.parametrize(
    ("scenario", "options", "path"),
    [
        ("nominal", {}, "native"),
        ("payload", {}, "native"),  # per-episode plants: one MjModel per env
        ("hard", {}, "native"),  # lag states, Dryden gusts, drag, noise, one-step delay: all compiled
        ("randomized", {}, "native"),  # a new plant, wind kind, lag, noise and delay draw per episode
        ("wind_sinusoidal_8.5", {}, "native"),
        ("hard", {}, "threads"),  # the thread pool cannot run the plant's per-step effects: stepped singly
        ("nominal", {"layer_options": {"command_yaw": True}}, "native"),  # 4th action: twist acceleration
        ("nominal", {}, "threads"),
        ("payload", {}, "threads"),
        ("nominal", {"layer_options": {"native": False}}, "single"),
        ("hard", {"start": "reference"}, "native"),  # started on the reference: thrust, lag states, filter
    ],
)
@pytest.mark.filterwarnings("ignore:QuadVectorEnv")
def test_vector_env_equals_n_single_envs(scenario, options, path, monkeypatch):
    n = 5
    stepped: list[int] = []  # the envs stepped singly, through their own QuadEnv.step
    single_step = QuadEnv.step
    monkeypatch.setattr(QuadEnv, "step", lambda self, a: (stepped.append(id(self)), single_step(self, a))[1])
    physics = "auto" if path == "native" else path
    venv = QuadVectorEnv(n, threads=2, scenario=scenario, physics=physics, **options)
    assert venv.physics_path == path
    singles = [QuadEnv(scenario=scenario, **options) for _ in range(n)]
    vobs, _ = venv.reset(seed=20)
    np.testing.assert_array_equal(vobs, np.array([e.reset(seed=20 + i)[0] for i, e in enumerate(singles)]))
    rng = np.random.default_rng(1)
    high = np.array([40, 40, 4, 10][: venv.single_action_space.shape[0]])
    ends = 0
    for k in range(80):
        a = (rng.uniform(-1, 1, (n, len(high))) * high).astype(np.float32)
        a[0, 0] = 1e3  # out of the Box: clipped, counted
        if k >= 40:
            a[:, 2] = -8.0  # full descent: every env that still flies crashes (endings and autoresets)
        vobs, vrew, vterm, vtrunc, info = venv.step(a)
        if k == 0:  # the batch path is used where it can be: no sub-env stepped singly
            singly = {id(e) for e in venv.envs} & set(stepped)
            assert (not singly) == (path == "native" or (path == "threads" and scenario != "hard"))
        for i, e in enumerate(singles):
            obs, r, term, _, inf = e.step(a[i])
            assert set(inf) == set(INFO_KEYS)
            for key in INFO_KEYS:  # every key of the single env's info, with its value, before any autoreset
                np.testing.assert_array_equal(np.asarray(info[key][i], dtype=object if key == "termination_reason"
                                                         else None), inf[key], err_msg=key)  # fmt: skip
            if term:
                ends += 1
                np.testing.assert_array_equal(info["final_obs"][i], obs)
                assert info["final_info"][i].keys() == inf.keys()
                for key in INFO_KEYS:
                    np.testing.assert_array_equal(info["final_info"][i][key], inf[key], err_msg=key)
                obs, _ = e.reset()
            np.testing.assert_array_equal(vobs[i], obs)
            assert vrew[i] == r and vterm[i] == term
    assert ends >= n  # the ending and autoreset path was exercised for every env
    # The sub-envs' own MjData are brought up to date when read through ``envs``.
    for e, s in zip(venv.envs, singles, strict=True):
        np.testing.assert_array_equal(e.data.qpos, s.data.qpos)
        np.testing.assert_array_equal(e.data.qvel, s.data.qvel)
        assert e.data.time == s.data.time
    venv.close()


def test_vector_env_copies_object_arguments_and_warns_without_native_law():
    from quad_env.layers import Linearized
    from quad_env.references import Figure8

    layer, ref = Linearized(v_max=(50.0, 50.0, 4.0)), Figure8(a=1.0)
    venv = QuadVectorEnv(3, action_layer=layer, reference=ref)
    layers = [e.layer for e in venv.envs]
    assert len({id(x) for x in layers}) == 3 and layer.ctx is None  # copies, the given object untouched
    assert len({id(e.task.reference) for e in venv.envs}) == 3
    np.testing.assert_array_equal(venv.single_action_space.high, [50.0, 50.0, 4.0])
    assert all(x.native for x in layers) and venv.physics_path == "native"
    venv.close()
    with pytest.warns(RuntimeWarning, match="stepped singly"):
        QuadVectorEnv(2, layer_options={"native": False}).close()
    env = QuadEnv()
    with pytest.raises(ValueError, match="bound to an env already"):
        QuadEnv(action_layer=env.layer)


def test_vector_env_autoresets_and_truncates():
    venv = QuadVectorEnv(3, max_episode_steps=7)
    venv.reset(seed=0)
    for _ in range(7):
        _, _, term, trunc, info = venv.step(np.zeros((3, 3), np.float32))
    assert trunc.all() and not term.any() and info["_final_obs"].all()
    with pytest.raises(ValueError, match="NaN"):
        venv.step(np.full((3, 3), np.nan, np.float32))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 3), np.float32))


def test_make_vec_vector_entry_point():
    v = gym.make_vec("quad_env/Track-v0", num_envs=3, vectorization_mode="vector_entry_point", scenario="payload")
    assert isinstance(v, QuadVectorEnv) and v.observation_space.shape == (3, 23)
    obs, _ = v.reset(seed=1)
    obs, rew, *_ = v.step(np.zeros((3, 3), np.float32))
    assert np.isfinite(obs).all() and rew.shape == (3,)
    v.close()


def test_next_step_autoreset_is_the_same_stream_and_takes_gymnasium_wrappers():
    """``autoreset_mode=NEXT_STEP``: each env's stream of observations is the ``SAME_STEP`` one
    with the last observation in place and the reset one a step later (reward 0, neither ended);
    gymnasium's vector ``NormalizeObservation`` and ``RecordEpisodeStatistics`` take it (they
    refuse ``SAME_STEP``)."""
    from gymnasium.vector import AutoresetMode
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

    n, steps = 3, 200  # a constant snap leaves the arena after some 50 steps: several episodes per env
    same = QuadVectorEnv(num_envs=n)
    nxt = QuadVectorEnv(num_envs=n, autoreset_mode="NextStep")
    assert nxt.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    streams = {"same": [[] for _ in range(n)], "next": [[] for _ in range(n)]}
    push = np.tile(np.array([20.0, -10.0, 0.0], dtype=np.float32), (n, 1))
    for name, venv in (("same", same), ("next", nxt)):
        obs, _ = venv.reset(seed=5)
        for i in range(n):
            streams[name][i].append(obs[i].copy())
        was_done = np.zeros(n, dtype=bool)
        for _ in range(steps):
            obs, reward, term, trunc, info = venv.step(push)
            for i in range(n):
                if name == "same" and (term[i] or trunc[i]):
                    streams[name][i].append(info["final_obs"][i])
                if name == "next" and was_done[i]:
                    assert reward[i] == 0.0 and not term[i] and not trunc[i]
                streams[name][i].append(obs[i].copy())
            was_done = term | trunc
    for i in range(n):
        k = len(streams["next"][i])
        assert np.array_equal(np.array(streams["next"][i]), np.array(streams["same"][i][:k]))
        assert k < len(streams["same"][i])  # it reset at least once
    with pytest.raises(ValueError, match="NEXT_STEP or DISABLED"):
        NormalizeObservation(QuadVectorEnv(num_envs=2))
    wrapped = RecordEpisodeStatistics(NormalizeObservation(QuadVectorEnv(num_envs=2, autoreset_mode="NextStep")))
    wrapped.reset(seed=0)
    lengths = []
    for _ in range(120):
        *_, info = wrapped.step(push[:2])
        if "episode" in info:
            lengths += list(info["episode"]["l"][info["_episode"]])
    assert lengths and all(5 < x < 120 for x in lengths)
    with pytest.raises(ValueError, match="autoreset_mode"):
        QuadVectorEnv(num_envs=1, autoreset_mode="Sometimes")


def test_a_scenario_defined_here_runs_in_the_vector_env_unchanged():
    """A new scenario is one Scenario subclass: it runs in the batched env as in N single envs,
    bit for bit, with no change to the vector env (here: heavier, laggier, in a side wind)."""
    from quad_env.plant import WindModel
    from quad_env.scenarios import Scenario

    class HeavyCrosswind(Scenario):
        name = "heavy_crosswind"
        needs_motor_lag = True

        def apply(self, rng, fx):
            fx.mass_scale *= 1.15
            fx.motor_lag = (0.02, 0.04)
            fx.winds.append(WindModel("dryden", 5.0, 0.5 * np.pi, rng))

    n = 3
    venv = QuadVectorEnv(n, scenario=HeavyCrosswind(), start="reference")
    singles = [QuadEnv(scenario=HeavyCrosswind(), start="reference") for _ in range(n)]
    vobs, _ = venv.reset(seed=7)
    np.testing.assert_array_equal(vobs, np.array([e.reset(seed=7 + i)[0] for i, e in enumerate(singles)]))
    rng = np.random.default_rng(2)
    for _ in range(60):
        a = (rng.uniform(-1, 1, (n, 3)) * (30, 30, 3)).astype(np.float32)
        vobs, vrew, vterm, _, _ = venv.step(a)
        for i, e in enumerate(singles):
            obs, r, term, _, _ = e.step(a[i])
            if term:
                obs, _ = e.reset()
            np.testing.assert_array_equal(vobs[i], obs)
            assert vrew[i] == r
