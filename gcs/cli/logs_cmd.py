"""`gcs logs list|download`: recorded flights (CSV record, .tlog, summary) and the vehicle's
ULog files (docs/logs.md).

    gcs logs list [--dir flights]                    the flights recorded there, newest first
    gcs logs list --connect URL                      the vehicle's logs (MAVSDK LogFiles)
    gcs logs download FLIGHT_ID [--kind tlog] [-o FILE]
    gcs logs download LOG_ID --connect URL [-o FILE] the vehicle's log, byte for byte

Exit codes: 0 ok, 1 the vehicle did not answer or the download failed, 2 bad input (malformed
or unknown flight id, kind or log id, a file that cannot be written). With --json exactly one
JSON object; errors as ``{"ok": false, "problems": [{"loc", "msg"}]}``.
"""

from __future__ import annotations

import argparse
import asyncio
import shutil
import sys
from pathlib import Path
from typing import Any

from gcs.cli.output import emit_json
from gcs.logs.flights import KINDS, FlightLogDir, FlightLogError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


DEFAULT_DIR = Path("flights")  # gcs serve's default beside ./missions


class _Problem(Exception):
    def __init__(self, loc: str, msg: str, code: int) -> None:
        super().__init__(msg)
        self.loc, self.msg, self.code = loc, msg, code


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs logs ...` to the `gcs` parser."""
    from gcs.offboard.signing_proxy import add_signing_argument

    p = sub.add_parser("logs", help="flight logs: recorded flights and the vehicle's ULogs")
    lsub = p.add_subparsers(dest="logs_command", metavar="ACTION", required=True)

    def common(q: argparse.ArgumentParser) -> None:
        q.add_argument("--dir", type=Path, default=None, metavar="DIR",
                       help="the flights directory (gcs serve --flights; default ./flights)")
        q.add_argument("--connect", default=None, metavar="URL",
                       help="the vehicle's logs instead, over MAVSDK (e.g. udpin://0.0.0.0:14540)")
        q.add_argument("--timeout", type=float, default=30.0, metavar="S",
                       help="seconds to connect and to list (default 30)")
        q.add_argument("--json", action="store_true", help="print one JSON object")
        add_signing_argument(q)

    q = lsub.add_parser("list", help="list recorded flights, or the vehicle's logs")
    common(q)
    q.set_defaults(func=run_list)
    q = lsub.add_parser("download", help="copy a flight's file, or download a vehicle log")
    q.add_argument("id", metavar="ID", help="flight id (gcs logs list), or the vehicle's log id "
                                             "with --connect")
    q.add_argument("--kind", choices=sorted(KINDS), default="tlog",
                   help="which file of the flight (default tlog)")
    q.add_argument("-o", "--output", type=Path, default=None, metavar="FILE",
                   help="where to write it (default: its name in the current directory)")
    common(q)
    q.set_defaults(func=run_download)


def _finish(args: argparse.Namespace, out: dict[str, Any], text: str) -> int:
    if args.json:
        emit_json({"ok": True, **out})
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _fail(args: argparse.Namespace, p: _Problem) -> int:
    if args.json:
        emit_json({"ok": False, "problems": [{"loc": p.loc, "msg": p.msg}]})
    else:
        sys.stderr.write(f"gcs logs: {p.loc}: {p.msg}\n")
    return p.code


def _flights_dir(args: argparse.Namespace) -> Path:
    """--dir (which must exist when given), else ./flights (may not exist yet: no flights)."""
    if args.dir is None:
        return DEFAULT_DIR
    if not args.dir.is_dir():
        raise _Problem("--dir", f"{args.dir}: no such directory", 2)
    return args.dir


def run_list(args: argparse.Namespace) -> int:
    """Handler of `gcs logs list`."""
    try:
        if args.connect:
            logs = asyncio.run(_with_vehicle(args, lambda v: v.entries(args.timeout)))
            rows = [e.to_dict() for e in logs]
            text = "".join(f"{e['id']:>4}  {e['date']}  {e['size_bytes']:>10} B\n"
                           for e in rows) or "the vehicle has no logs\n"
            return _finish(args, {"vehicle": args.connect, "logs": rows}, text)
        folder = _flights_dir(args)
        flights = FlightLogDir(folder).flights()
    except _Problem as p:
        return _fail(args, p)
    rows = [f.to_dict() for f in flights]
    text = "".join(
        f"{f.id}  {f.outcome or '-':<14} "
        + "  ".join(f"{k} {n} B" for k, n in f.files.items()) + "\n" for f in flights
    ) or f"no flights in {folder}\n"
    return _finish(args, {"dir": str(folder), "flights": rows}, text)


def run_download(args: argparse.Namespace) -> int:
    """Handler of `gcs logs download`."""
    try:
        if args.connect:
            out = _download_vehicle(args)
        else:
            out = _copy_flight_file(args)
    except _Problem as p:
        return _fail(args, p)
    return _finish(args, out, f"wrote {out['path']} ({out['size_bytes']} B)\n")


def _copy_flight_file(args: argparse.Namespace) -> dict[str, Any]:
    try:
        src = FlightLogDir(_flights_dir(args)).open_path(args.id, args.kind)
    except FlightLogError as e:
        raise _Problem("id" if e.loc == "flight_id" else e.loc, e.msg, EXIT_BAD_INPUT) from None
    dest = args.output or Path(src.name)
    try:
        shutil.copyfile(src, dest)
    except OSError as e:
        raise _Problem("output", f"cannot write {dest}: {e.strerror}", EXIT_BAD_INPUT) from None
    return {"flight": args.id, "kind": args.kind, "path": str(dest),
            "size_bytes": dest.stat().st_size}


def _download_vehicle(args: argparse.Namespace) -> dict[str, Any]:
    try:
        log_id = int(args.id)
    except ValueError:
        log_id = -1
    if not 0 <= log_id <= 65535:
        raise _Problem("id", f"a vehicle log id is an integer 0..65535, got {args.id!r}",
                       EXIT_BAD_INPUT)
    dest = args.output or Path(f"vehicle_log_{log_id}.ulg")
    if dest.is_dir() or not dest.parent.is_dir():
        raise _Problem("output", f"cannot write {dest}", EXIT_BAD_INPUT)
    entry = asyncio.run(_with_vehicle(args, lambda v: v.download(log_id, dest)))
    return {"vehicle": args.connect, "log": entry.to_dict(), "path": str(dest),
            "size_bytes": dest.stat().st_size}


async def _with_vehicle(args: argparse.Namespace, call: Any) -> Any:
    """Connect (through a signing link with --signing-key), run ``call(VehicleLogs)``."""
    from gcs.logs.vehicle_logs import VehicleLogError, VehicleLogs
    from gcs.offboard.mavsdk_vehicle import MavsdkVehicle
    from gcs.offboard.signing_proxy import signing_link_problem, start_signing_link
    from gcs.offboard.vehicle import VehicleError

    problem = signing_link_problem(args.connect, args.signing_key)
    if problem is not None:
        raise _Problem("--signing-key", problem, EXIT_BAD_INPUT)
    url, proxy = start_signing_link(args.connect, args.signing_key)
    vehicle = MavsdkVehicle(url, telemetry_rate_hz=None)
    try:
        try:
            await vehicle.connect(timeout_s=args.timeout)
        except VehicleError as e:
            raise _Problem("--connect", e.reason, EXIT_FAILED) from None
        logs = VehicleLogs(vehicle.system)
        try:
            return await call(logs)
        except VehicleLogError as e:
            code = EXIT_BAD_INPUT if "has no log" in str(e) else EXIT_FAILED
            raise _Problem("id" if code == EXIT_BAD_INPUT else "--connect", str(e),
                           code) from None
        finally:
            logs.close()
    finally:
        await vehicle.close()
        if proxy is not None:
            proxy.stop()
