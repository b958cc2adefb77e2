"""`gcs sim-run MISSION.json`: fly a mission in-process on the simulator and summarise it.

The direct in-process driver (gcs.offboard.inprocess) flies it with --controller, one of the
registered plug-ins (gcs.offboard.controllers.registry): velocity (the field's V into the
PX4-like velocity cascade) and trajectory (the trajectory-tracking baseline's position
reference into the PX4-like position cascade), at 50 Hz like the MAVLink offboard stream;
geometric (thesis eq. 3.5, (f, M) straight into the mixer) and attitude-rate (eq. 3.5's
body rates + thrust into the PX4-like rate loop), at 100 Hz.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from gcs.cli.output import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    Progress,
    emit_json,
    emit_problems,
    fail,
    format_length_m,
    input_file_problem,
    unknown_vehicle_problem,
)
from gcs.mission.io import load_mission
from gcs.mission.validation import MissionError
from gcs.offboard.controllers.registry import GEOMETRIC as GEOMETRIC_CONTROLLERS
from gcs.offboard.controllers.registry import IN_PROCESS as CONTROLLERS

VELOCITY_GUIDANCE_HZ = 50.0
GEOMETRIC_GUIDANCE_HZ = 100.0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs sim-run`."""
    p = sub.add_parser(
        "sim-run",
        help="fly a mission in-process (JSBSim + PX4-like inner loops), lockstep",
        description="Arm, take off to the mission's start altitude, hold over the start, "
        "fly the velocity field with the chosen controller on the simulator in lockstep, "
        "then land or hold; prints duration, RMS/max cross-track error against truth and "
        "collisions.",
        epilog="exit status: 0 completed without collision, 1 not completed or a collision, "
        "2 bad input (a missing file, an invalid mission, an unknown vehicle).",
    )
    p.add_argument("mission", metavar="MISSION.json")
    p.add_argument("--vehicle", default="custom_hexa", help="vehicle spec (default custom_hexa)")
    wind = p.add_mutually_exclusive_group()
    wind.add_argument(
        "--wind", default=None, metavar="N,E,D", help="constant wind (air velocity) [m/s, NED]"
    )
    wind.add_argument(
        "--world",
        default=None,
        metavar="FILE",
        help="world JSON (wind, obstacles, estimation faults)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--speed",
        type=float,
        default=None,
        metavar="M_S",
        help="override every segment's traversal speed eta_trav [m/s]",
    )
    p.add_argument(
        "--finish",
        choices=("land", "hold"),
        default=None,
        help="after the mission (default: the mission's own 'finish')",
    )
    p.add_argument(
        "--max-time",
        type=float,
        default=None,
        metavar="S",
        help="bound on the path phase [s] (default: 3x nominal + 30 s)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="velocity",
        help="velocity: V into the PX4-like velocity cascade (default); trajectory: the "
        "trajectory-tracking baseline (position + velocity + acceleration reference); "
        "geometric: thesis eq. 3.5, (f, M) straight into the mixer; attitude-rate: eq. "
        "3.5's body rates + thrust into the PX4-like rate loop",
    )
    p.add_argument(
        "--gains",
        default=None,
        metavar="FILE",
        help="geometric gains JSON overriding the vehicle's Table 4.1 preset",
    )
    p.add_argument(
        "--no-field-ff",
        action="store_true",
        help="geometric: leave out the velocity field's rate of change as feed-forward",
    )
    p.add_argument(
        "--no-drag-ff",
        action="store_true",
        help="geometric: leave out the airframe-drag feed-forward",
    )
    p.set_defaults(func=cmd_sim_run)


def _parse_vec(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"--wind: expected three finite numbers N,E,D, got {text!r}")
    return values  # type: ignore[return-value]


def _fail(args: argparse.Namespace, loc: str, message: str, code: int = EXIT_BAD_INPUT) -> int:
    return fail("sim-run", loc, message, json_mode=args.json, code=code)


def _summary(args: argparse.Namespace, mission: Any, result: Any) -> dict[str, Any]:
    s: dict[str, Any] = {
        "ok": True,
        "mission": mission.name,
        "vehicle": result.vehicle,
        "controller": result.controller,
        "complete": result.completed,
        "duration_s": round(result.follow_time_s, 3),
        "total_s": round(result.sim_time_s, 3),
        "rms_xte_m": round(result.cross_track_rms_m, 6),  # 1 um: a 0.4 mm RMS keeps 3 digits
        "max_xte_m": round(result.cross_track_max_m, 6),
        "landed": result.landed,
        "events": [
            {"t_s": round(e.t_s, 3), "kind": e.kind, "detail": e.detail} for e in result.events
        ],
    }
    if args.controller in GEOMETRIC_CONTROLLERS:
        s["gains"] = args.gains or f"preset {args.vehicle}"
        s["collisions"] = result.collisions
        s["feed_forward"] = result.feed_forward
        s["drag_feed_forward"] = result.drag_feed_forward
    else:
        s["collisions"] = [
            {
                "t_s": round(e.t_s, 3),
                "position_ned_m": [round(v, 3) for v in e.position_ned_m],
                "obstacle": e.detail,
            }
            for e in result.collision_events
        ]
    return s


def _print_text(args: argparse.Namespace, mission: Any, result: Any, gains: str | None) -> None:
    out = sys.stdout
    out.write(f"mission        {mission.name or args.mission}  ({result.vehicle})\n")
    out.write(f"controller     {result.controller}"
              f"{f' ({gains})' if gains is not None else ''}\n")  # fmt: skip
    out.write(f"complete       {'yes' if result.completed else 'NO'}\n")
    out.write(f"path duration  {result.follow_time_s:.1f} s (whole run "
              f"{result.sim_time_s:.1f} s)\n")  # fmt: skip
    out.write(f"cross-track    RMS {format_length_m(result.cross_track_rms_m)}, "
              f"max {format_length_m(result.cross_track_max_m)} (truth)\n")  # fmt: skip
    if result.collision_events:
        for e in result.collision_events:
            n, ea, d = e.position_ned_m
            out.write(f"COLLISION      t={e.t_s:.2f} s at N {n:.2f} E {ea:.2f} "
                      f"D {d:.2f} m with {e.detail}\n")  # fmt: skip
    else:
        out.write("collisions     none\n")
    out.write(f"landed         {'yes' if result.landed else 'no'}\n")


def cmd_sim_run(args: argparse.Namespace) -> int:
    """Handler of `gcs sim-run`."""
    from airframe.spec import VehicleSpecError
    from gcs.offboard.controllers.gains import GainsError, gains_for_vehicle
    from gcs.offboard.inprocess import InProcessFlightError, fly_mission  # loads the simulator
    from sim_bridge.jsbsim_aircraft import ModelMismatchError
    from sim_bridge.world import World, WorldError, load_world

    geometric = args.controller in GEOMETRIC_CONTROLLERS
    if not geometric and (args.gains is not None or args.no_field_ff or args.no_drag_ff):
        return _fail(
            args,
            "--controller",
            "--gains/--no-field-ff/--no-drag-ff need --controller geometric or attitude-rate",
        )
    missing = [p for p in (input_file_problem(args.mission, "MISSION.json"),
                           args.world and input_file_problem(args.world, "--world"),
                           args.gains and input_file_problem(args.gains, "--gains"),
                           unknown_vehicle_problem(args.vehicle)) if p]
    if missing:
        return emit_problems("sim-run", missing, json_mode=args.json)
    try:
        mission = load_mission(args.mission)
    except MissionError as exc:
        return emit_problems("sim-run", exc.problems, json_mode=args.json,
                             source=str(args.mission))
    except (OSError, ValueError) as exc:
        return _fail(args, "MISSION.json", f"{args.mission}: {exc}")
    try:
        if args.world is not None:
            world = load_world(args.world)
        elif args.wind is not None:
            world = World.constant_wind(*_parse_vec(args.wind))
        else:
            world = World()
    except (WorldError, ValueError) as exc:
        return _fail(args, "--world" if args.world is not None else "--wind", str(exc))
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0):
        return _fail(args, "--speed", f"must be > 0 with --controller {args.controller}")
    gains = None
    if geometric:
        try:
            gains = gains_for_vehicle(args.vehicle, args.gains)
        except GainsError as exc:
            return _fail(args, "--gains", str(exc))
    bar = Progress(total=1.0, label="sim-run", enabled=not args.json)

    def progress(done_s: float, total_s: float) -> None:
        bar.total = max(total_s, 1e-9)
        bar.update(min(done_s, bar.total), f"mission t={done_s:.0f}s")

    try:
        result = fly_mission(
            mission,
            args.vehicle,
            args.controller,
            speed_m_s=args.speed,
            gains=gains,
            feed_forward=not args.no_field_ff,
            drag_feed_forward=not args.no_drag_ff,
            world=world,
            seed=args.seed,
            guidance_hz=GEOMETRIC_GUIDANCE_HZ if geometric else VELOCITY_GUIDANCE_HZ,
            max_time_s=args.max_time,
            finish=args.finish if args.finish is not None else mission.finish,
            progress=progress,
        )
    except (VehicleSpecError, ModelMismatchError) as exc:
        bar.close()
        return _fail(args, "--vehicle", str(exc))
    except InProcessFlightError as exc:
        bar.close()
        return _fail(args, "flight", str(exc), EXIT_FAILED)
    bar.close()
    if args.json:
        emit_json(_summary(args, mission, result))
    else:
        _print_text(args, mission, result, (args.gains or f"preset {args.vehicle}")
                    if geometric else None)  # fmt: skip
    return 0 if result.completed and not result.collisions else EXIT_FAILED
