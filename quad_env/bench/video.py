"""Videos of controllers and saved agents (``quad-env record``), headless.

Each frame is the env's own ``rgb_array`` render with the reference drawn in (the target, the path
4 s back and ahead, the vehicle's trail) and the time and tracking error written over it; the
episode is the first fixed evaluation seed, so a video shows an episode the benchmark scored.
Needs the ``[video]`` extra (imageio with ffmpeg, Pillow)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Frames:
    """How a video is framed: length [s], frame rate, size [px], camera, env id."""

    seconds: float = 10.0
    fps: int = 25
    width: int = 640
    height: int = 480
    camera: str = "side"
    env_id: str = "quad_env/Track-v2"


def policies(controllers: Sequence[str], agents: Sequence[str]) -> list[tuple[str, object]]:
    """(name, policy) per baseline and saved agent; an agent is named after its run
    (:func:`quad_env.bench.cli.agent_labels`), so two agents never share a video."""
    from baselines import make_controller
    from quad_env.bench.cli import agent_labels

    out = [(name, make_controller(name)) for name in controllers]
    if agents:
        from agents.policy import load_policy

        out += [(label, load_policy(path)) for label, path in zip(agent_labels(agents), agents, strict=True)]
    return out


def record_episode(policy: object, name: str, scenario: str, framing: Frames) -> tuple[list[np.ndarray], np.ndarray]:
    """Frames (every ``1/fps`` s) of one episode and the times they show."""
    import gymnasium as gym
    from PIL import Image, ImageDraw

    import quad_env  # noqa: F401
    from quad_env.bench.evaluation import eval_seeds

    kwargs = dict(policy.env_kwargs()) if hasattr(policy, "env_kwargs") else {}
    env = gym.make(framing.env_id, scenario=scenario, render_mode="rgb_array", width=framing.width,
                   height=framing.height, camera=framing.camera, **kwargs)  # fmt: skip
    obs, _ = env.reset(seed=eval_seeds(1)[0])
    if hasattr(policy, "bind"):  # a privileged controller reads this env's truth
        policy.bind(env)
    if hasattr(policy, "reset"):
        policy.reset()
    dt = env.unwrapped.ctrl_dt
    every = max(1, round(1.0 / (framing.fps * dt)))
    frames, times = [], []
    for k in range(round(framing.seconds / dt)):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if k % every == 0:
            err = 100 * float(np.linalg.norm(info["position"] - info["reference_position"]))
            frame = Image.fromarray(env.render())
            text = f"{name} | {scenario} | t = {info['time']:4.1f} s | error {err:5.1f} cm"
            ImageDraw.Draw(frame).text((8, 6), text, fill=(255, 255, 255))
            frames.append(np.asarray(frame))
            times.append(info["time"])
        if terminated or truncated:
            if terminated:
                print(f"{name} / {scenario}: terminated ({info['termination_reason']}) at {info['time']:.2f} s")
            break
    env.close()
    return frames, np.array(times)


def write_mp4(frames: Sequence[np.ndarray], path: Path, fps: int) -> None:
    """An H.264 MP4 of ``frames``."""
    import imageio.v2 as imageio

    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=8) as w:
        for f in frames:
            w.append_data(f)


def record(controllers: Sequence[str], agents: Sequence[str], scenarios: Sequence[str], framing: Frames,
           out: str | Path, strip: str | None = None, strip_times: Sequence[float] = ()) -> list[Path]:  # fmt: skip
    """``<out>/<controller or run>_<scenario>.mp4`` per policy and scenario, and with ``strip`` one
    PNG with a row per video and a column per time of ``strip_times``; returns the files written."""
    from PIL import Image

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, written = [], []
    for name, policy in policies(controllers, agents):
        for scenario in scenarios:
            frames, times = record_episode(policy, name, scenario, framing)
            path = out / f"{name}_{scenario}.mp4"
            write_mp4(frames, path, framing.fps)
            print(f"wrote {path} ({len(frames)} frames)")
            written.append(path)
            if strip:
                rows.append(np.concatenate([frames[int(np.argmin(np.abs(times - t)))] for t in strip_times], axis=1))
    if strip:
        Image.fromarray(np.concatenate(rows, axis=0)).save(strip)
        print(f"wrote {strip}")
        written.append(Path(strip))
    return written
