"""Write the linearising law as flight code in C for one vehicle, check that it compiles cleanly.

    quad-env export-c                                  # the Hummingbird, into flight_c/
    quad-env export-c --vehicle crazyflie --out cf_c --bench
    quad-env export-c --agents runs/<run>/final_model.zip --out agent_c   # and its actor, quad_actor.h
    quad-env export-c --design kalman --vehicle crazyflie --out cf_c --bench   # and the Kalman design

Writes ``quad_law.h``, ``quad_law.c`` (float32, no allocation, only ``<math.h>``) and
``quad_vehicle.h`` (the vehicle's model and the law's envelope as the env packs them), then
compiles them with every warning an error. ``--bench`` also times one evaluation of the law on
this machine (docs/performance.md, "Flight code in C"). ``--agents ZIP`` adds ``quad_actor.h``, the saved
agent's actor (its normalisation and network, :mod:`agents.flight`; needs the [train] extra), for
the vehicle it was trained on. ``--design NAME`` adds the Kalman design (``kalman``: its filter,
law and guards, :mod:`baselines.flight`) as ``quad_kalman.h``, ``quad_kalman.c`` and its two
headers, compiled and, with ``--bench``, timed per agent step.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from quad_env.bench.cli import add_shared, parser
from quad_env.flight import compile_library, export, measure_cost
from quad_env.params import VEHICLES


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--vehicle", default=None, choices=sorted(VEHICLES),
                    help="the vehicle (default: the agent's with --agents, else the hummingbird)")  # fmt: skip
    ap.add_argument("--out", default="flight_c", help="folder the C files are written to")
    ap.add_argument("--bench", action="store_true", help="also time one evaluation of the law")
    ap.add_argument("--cc", default=os.environ.get("CC", "cc"), help="C compiler ($CC if set)")
    ap.add_argument(
        "--design",
        default=None,
        metavar="NAME",
        help="also write this Kalman design (one filter: kalman, kalman_no_rate, ...) for the vehicle",
    )
    add_shared(ap, "--agents")
    args = ap.parse_args(argv)
    if args.agents is not None and len(args.agents) != 1:
        ap.error("--agents takes one saved agent here (its actor is quad_actor.h)")
    agent_zip = args.agents[0] if args.agents else None
    vehicle, env_kwargs = args.vehicle or "hummingbird", {}
    if agent_zip is not None:
        from agents.flight import actor_header
        from agents.policy import load_policy

        agent = load_policy(agent_zip)
        trained = agent.env_kwargs().get("vehicle", "hummingbird")
        if args.vehicle is not None and trained != args.vehicle:
            ap.error(f"the agent was trained on the {trained}, not the {args.vehicle}")
        vehicle = trained  # and the law's row as the agent's env packs it (its yaw gains, envelope)
        env_kwargs = {k: v for k, v in agent.env_kwargs().items() if k != "vehicle"}
    design = None
    if args.design is not None:
        from baselines import CONTROLLERS, make_controller
        from baselines.flight import check_exportable

        if args.design not in CONTROLLERS:
            ap.error(f"unknown controller {args.design!r}; choose one of {sorted(CONTROLLERS)}")
        design = make_controller(args.design, params=vehicle)
        try:
            check_exportable(design)
        except (TypeError, ValueError) as e:
            ap.error(str(e))
    paths = export(args.out, vehicle, **env_kwargs)
    if agent_zip is not None:
        paths.append(Path(args.out) / "quad_actor.h")
        paths[-1].write_text(actor_header(agent, label=agent_zip))
    if design is not None:
        from baselines.flight import export_design

        paths += export_design(args.out, design)
    for path in paths:
        print(f"wrote {path}")
    libs = [compile_library(args.out, cc=args.cc)]
    if design is not None:
        libs.append(compile_library(args.out, cc=args.cc, source="quad_kalman.c"))
    for lib in libs:
        print(f"compiled {lib} without a warning")
    if args.bench:
        cost = measure_cost(args.out, cc=args.cc)
        if design is not None:
            cost.update(measure_cost(args.out, cc=args.cc, program="bench_kalman.c", sources=("quad_kalman.c",)))
        print(json.dumps({"vehicle": vehicle, **({"design": args.design} if design else {}), **cost}))


if __name__ == "__main__":
    main()
