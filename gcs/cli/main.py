"""`gcs` entry point: builds the argparse tree from one module per command family."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from gcs.cli import (
    fly_cmd,
    link_cmd,
    logs_cmd,
    mission_cmd,
    params_cmd,
    scenario_cmd,
    serve_cmd,
    sim_cmd,
    simrun_cmd,
)

# Each module exposes register(subparsers); a registered parser sets `func(args) -> int`.
COMMAND_MODULES = (
    mission_cmd,
    sim_cmd,
    simrun_cmd,
    fly_cmd,
    scenario_cmd,
    serve_cmd,
    params_cmd,
    link_cmd,
    logs_cmd,
)


def build_parser() -> argparse.ArgumentParser:
    """The full `gcs` argument parser."""
    parser = argparse.ArgumentParser(
        prog="gcs", description="Streamline GCS: velocity-field path following for PX4."
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run `gcs` with argv; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    return int(func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
