"""``python -m sim_bridge``: run the simulated vehicle as a MAVLink 2 endpoint like PX4 SITL.

The same options serve ``gcs sim`` (gcs/cli/sim_cmd.py imports ``add_bridge_arguments`` and
``run_from_args``).
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from contract.geodetic import GeodeticError, parse_origin
from sim_bridge.mavlink import (
    API_PORT_BASE,
    GCS_PORT_BASE,
    PX4_SITL_HOME,
    BridgeConfig,
    BridgeConfigError,
    MavlinkBridge,
)

log = logging.getLogger("sim_bridge")


def add_bridge_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the bridge options to ``parser``."""
    o = PX4_SITL_HOME
    parser.add_argument("--vehicle", default="custom_hexa",
                        help="airframe name (airframe/data/<name>.json); default custom_hexa")
    parser.add_argument("--params", type=Path, default=None, metavar="FILE",
                        help="QGC .params file (default firmware_params/<vehicle>.params)")
    parser.add_argument("--world", type=Path, default=None, metavar="FILE",
                        help="world JSON: wind, obstacles, estimation faults")
    parser.add_argument("--home", default=f"{o.lat_deg},{o.lon_deg},{o.alt_m}",
                        metavar="LAT,LON,ALT",
                        help="origin of the local frame and home, degrees and metres AMSL "
                             "(default PX4 SITL's Zurich home)")
    parser.add_argument("--speed", type=float, default=1.0, metavar="K",
                        help="simulated seconds per wall-clock second (timers stay on wall "
                             "clock); default 1")
    parser.add_argument("--instance", type=int, default=0, metavar="I",
                        help="vehicle instance: sysid 1+I, ports 14540+I / 14550+I")
    parser.add_argument("--api-host", default="127.0.0.1",
                        help="host of the offboard API peer (default 127.0.0.1)")
    parser.add_argument("--api-port", type=int, default=None, metavar="P",
                        help=f"UDP port of the offboard API peer (default {API_PORT_BASE}+I)")
    parser.add_argument("--gcs-host", default="127.0.0.1",
                        help="host of the ground station (default 127.0.0.1)")
    parser.add_argument("--gcs-port", type=int, default=None, metavar="P",
                        help=f"UDP port of the ground station (default {GCS_PORT_BASE}+I)")
    parser.add_argument("--no-gcs-port", action="store_true", help="no ground-station link")
    parser.add_argument("--serial", default=None, metavar="DEV:BAUD",
                        help="also serve a serial device, e.g. /dev/ttyUSB0:57600")
    parser.add_argument("--bind-host", default="127.0.0.1", metavar="ADDR",
                        help="local address of the UDP links (default 127.0.0.1, loopback "
                             "only; 0.0.0.0 serves other hosts, which can then command it)")
    parser.add_argument("--partner-any", action="store_true",
                        help="PX4's partner rule: answer the first address heard from (any "
                             "port on loopback) instead of only --api-port/--gcs-port")
    parser.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                        help="MAVLink 2 signing key file (32 bytes, mode 0600; PX4's layout, "
                             "SETUP_SIGNING stores new keys there); signs every message sent")
    parser.add_argument("--sign-cfg", type=int, default=None, choices=[0, 1, 2],
                        help="PX4 MAV_SIGN_CFG: 0 unsigned accepted, 1 signed required except "
                             "on USB, 2 always (default 1 with --signing-key, else 0)")
    parser.add_argument("--log-dir", type=Path, default=None, metavar="DIR",
                        help="write a ULog per flight (arm..disarm) here and serve them over "
                             "MAVLink like PX4 (LOG_REQUEST_LIST/DATA; default a new temp dir)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the simulation")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S wall-clock seconds (default: until interrupted)")
    parser.add_argument("--log-level", default="INFO",
                        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
                        help="logging level on stderr (INFO logs every received command)")
    parser.add_argument("--json", action="store_true",
                        help="on exit print one JSON object with the link counters")


def config_from_args(args: argparse.Namespace) -> BridgeConfig:
    """BridgeConfig from parsed options; BridgeConfigError/GeodeticError say what is wrong."""
    return BridgeConfig(
        vehicle=args.vehicle,
        params_file=args.params,
        world_file=args.world,
        origin=parse_origin(args.home),
        speed=args.speed,
        instance=args.instance,
        api_host=args.api_host,
        api_port=args.api_port,
        gcs_host=args.gcs_host,
        gcs_port=args.gcs_port,
        gcs_enabled=not args.no_gcs_port,
        serial=args.serial,
        bind_host=args.bind_host,
        partner_any=args.partner_any,
        signing_key_file=args.signing_key,
        sign_cfg=args.sign_cfg,
        seed=args.seed,
    )


def run_from_args(args: argparse.Namespace) -> int:
    """Build and serve the bridge; returns the exit status."""
    logging.basicConfig(level=getattr(logging, args.log_level),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        stream=sys.stderr, force=True)
    try:
        config = config_from_args(args)
        bridge = MavlinkBridge(config, log_dir=args.log_dir)
    except (BridgeConfigError, GeodeticError, ValueError, OSError) as exc:
        sys.stderr.write(f"sim_bridge: error: {exc}\n")
        return 2
    signal.signal(signal.SIGTERM, lambda *_: bridge.stop())
    try:
        bridge.run(duration_s=args.duration)
    except KeyboardInterrupt:
        log.info("interrupted")
    if args.json:
        sys.stdout.write(json.dumps(bridge.stats(), default=float) + "\n")
        sys.stdout.flush()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m sim_bridge``."""
    parser = argparse.ArgumentParser(
        prog="python -m sim_bridge",
        description="Simulated PX4 multirotor speaking MAVLink 2 (like PX4 SITL).",
    )
    add_bridge_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
