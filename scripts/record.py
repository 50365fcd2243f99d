"""Record videos: one MP4 per controller and scenario, headless (MUJOCO_GL=egl).

    quad-env record --controllers linear_error --agents runs/<run>/final_model.zip \\
        --scenarios nominal wind_constant_8.5 --out videos/
    quad-env record --agents runs/<run>/final_model.zip        # the agent alone, on the nominal figure-8
    quad-env record --controllers linear_error --agents runs/<run>/final_model.zip \\
        --scenarios wind_constant_8.5 --strip docs/strip_wind.png --out videos/

Each frame is the env's own ``rgb_array`` render (side camera by default: the figure-8 lies in
the x-z plane) with the reference drawn in -- the target now (red sphere), the reference path
4 s back and ahead (red dots) and the vehicle's trail (blue dots) -- and the time and tracking
error written over it. The episode is the first fixed evaluation seed, so a video shows an
episode the benchmark scored. ``--strip`` also writes one PNG with a row per controller and a
column per time in ``--strip-times``. Videos are named ``<controller or run>_<scenario>.mp4``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from quad_env.bench.cli import (
    add_shared,
    agent_labels,
    check_agents,
    check_controllers,
    check_scenarios,
    command_line,
    parser,
)

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
from PIL import Image, ImageDraw

import quad_env  # noqa: F401
from quad_env.bench.evaluation import eval_seeds


def _policies(controllers: list[str], agents: list[str]) -> list[tuple[str, object]]:
    """(name, policy) per baseline and saved agent; an agent is named after its run
    (:func:`quad_env.bench.cli.agent_labels`), so two agents never share a video."""
    from baselines import make_controller

    out = [(name, make_controller(name)) for name in controllers]
    if agents:
        from agents.policy import load_policy

        out += [(label, load_policy(path)) for label, path in zip(agent_labels(agents), agents, strict=True)]
    return out


def record_episode(policy: object, name: str, scenario: str, seconds: float, fps: int, width: int, height: int,
                   camera: str, env_id: str) -> tuple[list[np.ndarray], np.ndarray]:  # fmt: skip
    """Frames (every ``1/fps`` s) of one episode and the times they show."""
    kwargs = dict(policy.env_kwargs()) if hasattr(policy, "env_kwargs") else {}
    env = gym.make(env_id, scenario=scenario, render_mode="rgb_array", width=width, height=height, camera=camera,
                   **kwargs)  # fmt: skip
    obs, _ = env.reset(seed=eval_seeds(1)[0])
    if hasattr(policy, "reset"):
        policy.reset()
    dt = env.unwrapped.ctrl_dt
    every = max(1, round(1.0 / (fps * dt)))
    frames, times = [], []
    for k in range(round(seconds / dt)):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if k % every == 0:
            err = 100 * float(np.linalg.norm(info["position"] - info["reference_position"]))
            frame = Image.fromarray(env.render())
            ImageDraw.Draw(frame).text(
                (8, 6), f"{name} | {scenario} | t = {info['time']:4.1f} s | error {err:5.1f} cm", fill=(255, 255, 255)
            )
            frames.append(np.asarray(frame))
            times.append(info["time"])
        if terminated or truncated:
            if terminated:
                print(f"{name} / {scenario}: terminated ({info['termination_reason']}) at {info['time']:.2f} s")
            break
    env.close()
    return frames, np.array(times)


def write_mp4(frames: list[np.ndarray], path: Path, fps: int) -> None:
    import imageio.v2 as imageio

    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=8) as w:
        for f in frames:
            w.append_data(f)


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--controllers", nargs="*", default=None, metavar="NAME",
                    help="baselines by name (default: linear_error without --agents, none with them)")  # fmt: skip
    add_shared(ap, "--agents")
    ap.add_argument("--scenarios", nargs="+", default=["nominal"], help="scenarios")
    ap.add_argument("--env-id", default="quad_env/Track-v2", help="env id")
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each video [s]")
    ap.add_argument("--fps", type=int, default=25, help="frames per second")
    ap.add_argument("--width", type=int, default=640, help="frame width [px]")
    ap.add_argument("--height", type=int, default=480, help="frame height [px]")
    ap.add_argument("--camera", default="side", choices=["side", "chase"], help="camera")
    ap.add_argument("--out", default="videos", help="output directory")
    ap.add_argument("--strip", default=None, help="also write this PNG: a row per controller, a column per time")
    ap.add_argument(
        "--strip-times",
        type=float,
        nargs="+",
        default=[1.0, 3.0, 5.0, 7.0, 9.0],
        help="times [s] of the strip's columns",
    )
    args = ap.parse_args(argv)
    if not args.seconds > 0 or args.fps < 1 or min(args.width, args.height) < 16:
        ap.error(f"need --seconds > 0, --fps >= 1 and a frame of at least 16 px, got {args.seconds}, {args.fps}, "
                 f"{args.width}x{args.height}")  # fmt: skip
    args.agents = check_agents(ap, args.agents)
    if args.controllers is None:
        args.controllers = [] if args.agents else ["linear_error"]
    args.scenarios = check_scenarios(ap, args.scenarios)
    check_controllers(ap, args.controllers)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, policy in _policies(args.controllers, args.agents):
        for scenario in args.scenarios:
            frames, times = record_episode(policy, name, scenario, args.seconds, args.fps, args.width, args.height,
                                           args.camera, args.env_id)  # fmt: skip
            path = out / f"{name}_{scenario}.mp4"
            write_mp4(frames, path, args.fps)
            print(f"wrote {path} ({len(frames)} frames)")
            if args.strip:
                picks = [frames[int(np.argmin(np.abs(times - t)))] for t in args.strip_times]
                rows.append(np.concatenate(picks, axis=1))
    if args.strip:
        Image.fromarray(np.concatenate(rows, axis=0)).save(args.strip)
        print(f"wrote {args.strip}")
    (out / "command.txt").write_text(command_line("record", argv) + "\n")


if __name__ == "__main__":
    main()
