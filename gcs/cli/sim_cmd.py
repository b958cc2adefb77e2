"""`gcs sim`: run the simulated vehicle on MAVLink like PX4 SITL (same options as
``python -m sim_bridge``).

Bad input (a missing --world/--params/--signing-key file, an unknown vehicle, a bad --home, a
port in use) exits 2 before anything is served, with the `gcs` --json error shape; with --json
the link counters are printed on exit as one JSON object.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from gcs.cli.output import (
    EXIT_OK,
    emit_json,
    emit_problems,
    fail,
    input_file_problem,
    unknown_vehicle_problem,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs sim` to the `gcs` parser."""
    from sim_bridge.__main__ import add_bridge_arguments

    p = sub.add_parser(
        "sim",
        help="run the simulated vehicle as a MAVLink endpoint (UDP 14540/14550 like PX4 SITL)",
        description="Simulated PX4 multirotor speaking MAVLink 2: offboard API on UDP 14540+I, "
        "ground station on 14550+I, optional serial device.",
        epilog="exit status: 0 served until stopped, 2 bad input (files, vehicle, options).",
    )
    add_bridge_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from contract.geodetic import GeodeticError
    from sim_bridge.__main__ import config_from_args
    from sim_bridge.mavlink import BridgeConfigError, MavlinkBridge

    problems = [p for p in (
        args.world and input_file_problem(args.world, "--world"),
        args.params and input_file_problem(args.params, "--params"),
        args.signing_key and input_file_problem(args.signing_key, "--signing-key"),
        unknown_vehicle_problem(args.vehicle),
    ) if p]
    if problems:
        return emit_problems("sim", problems, json_mode=args.json)
    logging.basicConfig(level=getattr(logging, args.log_level),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        stream=sys.stderr, force=True)
    try:
        bridge = MavlinkBridge(config_from_args(args))
    except (BridgeConfigError, GeodeticError, ValueError, OSError) as exc:
        return fail("sim", "sim", str(exc), json_mode=args.json)
    signal.signal(signal.SIGTERM, lambda *_: bridge.stop())
    try:
        bridge.run(duration_s=args.duration)
    except KeyboardInterrupt:
        logging.getLogger("sim_bridge").info("interrupted")
    if args.json:
        emit_json({"ok": True, **bridge.stats()})
    return EXIT_OK
