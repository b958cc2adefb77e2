"""`gcs` entry point: builds the argparse tree from one module per command family."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from typing import NoReturn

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
from gcs.cli.output import EXIT_BAD_INPUT, emit_problems, problem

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


class GcsArgumentParser(argparse.ArgumentParser):
    """argparse with the `gcs` convention for its errors: exit 2 (bad input), and under --json
    the one error shape on stdout instead of the usage text (gcs.cli.output.emit_problems).

    Subparsers inherit the class (argparse creates them with the parent's class)."""

    json_mode = False  # set by main() when --json is on the command line

    def error(self, message: str) -> NoReturn:
        if GcsArgumentParser.json_mode:
            loc, msg = "arguments", message
            if message.startswith("argument ") and ": " in message:  # "argument --share: ..."
                loc, msg = message.removeprefix("argument ").split(": ", 1)
            emit_problems(self.prog.removeprefix("gcs "), [problem(loc, msg)], json_mode=True)
            sys.exit(EXIT_BAD_INPUT)
        super().error(message)


def build_parser() -> argparse.ArgumentParser:
    """The full `gcs` argument parser."""
    parser = GcsArgumentParser(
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
    argv = list(sys.argv[1:] if argv is None else argv)
    GcsArgumentParser.json_mode = "--json" in argv
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    return int(func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
