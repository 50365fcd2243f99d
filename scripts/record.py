"""Record videos: one MP4 per controller and scenario, headless (MUJOCO_GL=egl).

    quad-env record --controllers linear_error --agents runs/<run>/final_model.zip \\
        --scenarios nominal wind_constant_8.5 --out videos/
    quad-env record --agents runs/<run>/final_model.zip        # the agent alone, on the nominal figure-8
    quad-env record --controllers linear_error --agents runs/<run>/final_model.zip \\
        --scenarios wind_constant_8.5 --strip docs/strip_wind.png --out videos/

Each frame is the env's own render (side camera by default: the figure-8 lies in the x-z plane)
with the reference drawn in and the time and tracking error written over it, on the first fixed
evaluation seed (quad_env.bench.video). ``--strip`` also writes one PNG with a row per controller
and a column per time in ``--strip-times``. Videos are named ``<controller or run>_<scenario>.mp4``.
"""

from __future__ import annotations

import os
from pathlib import Path

from quad_env.bench.cli import add_shared, check_agents, check_controllers, check_scenarios, command_line, parser
from quad_env.bench.video import Frames, record

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv: list[str] | None = None) -> None:
    d = Frames()
    ap = parser(__doc__)
    ap.add_argument("--controllers", nargs="*", default=None, metavar="NAME",
                    help="baselines by name (default: linear_error without --agents, none with them)")  # fmt: skip
    add_shared(ap, "--agents")
    ap.add_argument("--scenarios", nargs="+", default=["nominal"], help="scenarios")
    ap.add_argument("--env-id", default=d.env_id, help="env id")
    ap.add_argument("--seconds", type=float, default=d.seconds, help="length of each video [s]")
    ap.add_argument("--fps", type=int, default=d.fps, help="frames per second")
    ap.add_argument("--width", type=int, default=d.width, help="frame width [px]")
    ap.add_argument("--height", type=int, default=d.height, help="frame height [px]")
    ap.add_argument("--camera", default=d.camera, choices=["side", "chase"], help="camera")
    ap.add_argument("--out", default="videos", help="output directory")
    ap.add_argument("--strip", default=None, help="also write this PNG: a row per controller, a column per time")
    ap.add_argument("--strip-times", type=float, nargs="+", default=[1.0, 3.0, 5.0, 7.0, 9.0],
                    help="times [s] of the strip's columns")  # fmt: skip
    args = ap.parse_args(argv)
    if not args.seconds > 0 or args.fps < 1 or min(args.width, args.height) < 16:
        ap.error(f"need --seconds > 0, --fps >= 1 and a frame of at least 16 px, got {args.seconds}, {args.fps}, "
                 f"{args.width}x{args.height}")  # fmt: skip
    agents = check_agents(ap, args.agents)
    controllers = ([] if agents else ["linear_error"]) if args.controllers is None else args.controllers
    check_controllers(ap, controllers)
    framing = Frames(args.seconds, args.fps, args.width, args.height, args.camera, args.env_id)
    record(controllers, agents, check_scenarios(ap, args.scenarios), framing, args.out, args.strip, args.strip_times)
    (Path(args.out) / "command.txt").write_text(command_line("record", argv) + "\n")


if __name__ == "__main__":
    main()
