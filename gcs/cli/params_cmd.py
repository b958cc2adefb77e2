"""`gcs params show|list|diff|upload|download`: PX4 parameter files and a live vehicle.

FILE is a QGC .params file, or a vehicle name (custom_hexa, typhoon_h480) meaning
firmware_params/<name>.params; an unknown name lists the known ones. `list` prints every
parameter with its metadata (what the browser's parameter screen shows): with --connect the
vehicle's values and the vehicle's own metadata (COMPONENT_METADATA, gcs.params), else FILE's
values with the built-in table; `metadata.source` says which. Exit codes: 0 ok (diff: no
differences; upload: vehicle matches the file), 1 differences or failed/unverified writes, 2
bad input (file errors, unknown vehicle, no vehicle, armed vehicle). Errors under --json are
`{"ok": false, "problems": [{"loc", "msg"}]}`.
"""

from __future__ import annotations

import argparse
import asyncio
import atexit
import sys
from pathlib import Path
from typing import Any

from airframe.param_meta import PARAM_META
from airframe.params import (
    ParamError,
    ParamFileError,
    ParamSet,
    ParamType,
    available_param_vehicles,
    default_param_path,
    load_param_file,
    save_param_file,
    values_equal,
)
from gcs.cli.output import Progress, emit_json, input_file_problem
from gcs.offboard.signing_proxy import (
    add_signing_argument,
    signing_link_problem,
    start_signing_link,
)

DEFAULT_URL = "udpin://0.0.0.0:14540"


async def _connect(args: argparse.Namespace, connect: Any) -> Any:
    """``params_sync.connect`` to --connect, through a signing link with --signing-key.

    The proxy lives until the process exits (its thread is a daemon; counters logged then).
    """
    from gcs.offboard.params_sync import ParamSyncError

    url = args.connect
    key_file = getattr(args, "signing_key", None)
    if key_file is not None:
        problem = signing_link_problem(url, key_file)
        if problem is not None:
            raise ParamSyncError(problem)
        url, proxy = start_signing_link(url, key_file)
        atexit.register(proxy.stop)
    return await connect(url, args.timeout)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs params ...` to the `gcs` parser."""
    p = sub.add_parser("params", help="PX4 parameter files: show, diff, upload, download")
    psub = p.add_subparsers(dest="params_command", metavar="ACTION", required=True)

    def common(sp: argparse.ArgumentParser, live: bool, file_help: str) -> None:
        sp.add_argument("file", metavar="FILE", help=file_help)
        sp.add_argument("--json", action="store_true", help="print one JSON object")
        if live:
            sp.add_argument(
                "--connect", metavar="URL", default=DEFAULT_URL,
                help=f"MAVSDK connection URL (default {DEFAULT_URL})",
            )
            sp.add_argument(
                "--timeout", type=float, default=10.0, metavar="S",
                help="seconds to wait for the autopilot (default 10)",
            )
            add_signing_argument(sp)

    show = psub.add_parser("show", help="validate a parameter file and print it")
    common(show, False, "parameter file or vehicle name")
    show.add_argument("--all", action="store_true", help="list every parameter, not only changed")
    show.add_argument("--allow-unknown", action="store_true", help="accept names not in metadata")
    show.set_defaults(func=cmd_show)

    diff = psub.add_parser("diff", help="compare a parameter file with a live vehicle")
    common(diff, True, "parameter file or vehicle name")
    diff.add_argument("--allow-unknown", action="store_true", help="accept names not in metadata")
    diff.add_argument("--exclude", action="append", default=[], metavar="GLOB",
                      help="skip parameters matching GLOB (repeatable), e.g. 'CA_*'")
    diff.set_defaults(func=cmd_diff)

    up = psub.add_parser("upload", help="write a parameter file to a vehicle (dry run by default)")
    common(up, True, "parameter file or vehicle name")
    up.add_argument("--apply", action="store_true", help="really write (default: dry run)")
    up.add_argument("--allow-unknown", action="store_true", help="accept names not in metadata")
    up.add_argument("--exclude", action="append", default=[], metavar="GLOB",
                    help="skip parameters matching GLOB (repeatable), e.g. 'SYS_AUTOSTART'")
    up.set_defaults(func=cmd_upload)

    lst = psub.add_parser("list", help="every parameter with its metadata (vehicle or file)")
    lst.add_argument("file", metavar="FILE", nargs="?", default=None,
                     help="parameter file or vehicle name (offline: the built-in metadata)")
    lst.add_argument("--connect", metavar="URL", default=None,
                     help="read values and metadata from the vehicle at URL instead")
    lst.add_argument("--timeout", type=float, default=10.0, metavar="S",
                     help="seconds to wait for the autopilot (default 10)")
    lst.add_argument("--search", metavar="TEXT", default="",
                     help="only names, descriptions or groups containing TEXT")
    lst.add_argument("--json", action="store_true", help="print one JSON object")
    add_signing_argument(lst)
    lst.set_defaults(func=cmd_list)

    down = psub.add_parser("download", help="save all of a vehicle's parameters to FILE")
    common(down, True, "output .params file")
    down.add_argument("--force", action="store_true", help="overwrite an existing FILE")
    down.set_defaults(func=cmd_download)


# ---------------------------------------------------------------------------------------------
# helpers


def resolve_file(text: str) -> Path:
    """A path as given, or firmware_params/<vehicle>.params for a bare vehicle name."""
    path = Path(text)
    if path.exists() or path.suffix or "/" in text:
        return path
    if text in available_param_vehicles():
        return default_param_path(text)
    return path


def unknown_vehicle(text: str) -> str | None:
    """The message for a bare name that is neither a file nor a known vehicle (else None)."""
    path = Path(text)
    if path.exists() or path.suffix or "/" in text or text in available_param_vehicles():
        return None
    known = ", ".join(available_param_vehicles()) or "none"
    return f"unknown vehicle {text!r} and no such file; known vehicles: {known}"


def _fail(args: argparse.Namespace, message: str, code: int = 2, loc: str = "vehicle",
          **extra: Any) -> int:
    if getattr(args, "json", False):
        emit_json({"ok": False, "problems": [{"loc": loc, "msg": message}], **extra})
    else:
        sys.stderr.write(f"gcs params: {loc}: {message}\n")
    return code


def _load(args: argparse.Namespace) -> ParamSet | int:
    unknown = unknown_vehicle(args.file)
    if unknown is not None:
        return _fail(args, unknown, loc="FILE")
    path = resolve_file(args.file)
    missing = input_file_problem(path, str(args.file))
    if missing is not None:  # bad input, reported before any connection is tried
        return _fail(args, missing["msg"].removeprefix(f"{path}: "), loc=missing["loc"])
    try:
        return load_param_file(path, allow_unknown=getattr(args, "allow_unknown", False))
    except ParamFileError as exc:
        problems = [{"loc": f"{path}:{ln}" if ln else str(path), "msg": msg, "line": ln}
                    for ln, msg in exc.problems]
        if args.json:
            emit_json({"ok": False, "file": str(path), "problems": problems})
        else:
            sys.stderr.write(f"{exc}\n")
        return 2


def _fmt(value: float | int | None) -> str:
    if value is None:
        return "-"
    return str(value) if isinstance(value, int) else f"{value:.6g}"


def _run(coro):
    return asyncio.run(coro)


# ---------------------------------------------------------------------------------------------
# show


def cmd_show(args: argparse.Namespace) -> int:
    """Validate FILE and print its parameters (changed ones, or all with --all)."""
    params = _load(args)
    if isinstance(params, int):
        return params
    path = resolve_file(args.file)
    rows = []
    for name, value, ptype in params.entries():
        meta = PARAM_META.get(name)
        default = None if meta is None else meta.default
        changed = meta is not None and not _same(value, default, ptype)
        rows.append({
            "name": name, "value": value, "type": ptype.name,
            "default": default, "changed": changed,
            "unit": "" if meta is None else meta.unit,
            "min": None if meta is None else meta.min,
            "max": None if meta is None else meta.max,
            "description": "" if meta is None else meta.description,
        })
    n_changed = sum(r["changed"] for r in rows)
    if args.json:
        emit_json({"ok": True, "file": str(path), "count": len(rows), "changed": n_changed,
                   "params": rows if args.all else [r for r in rows if r["changed"]]})
        return 0
    shown = rows if args.all else [r for r in rows if r["changed"]]
    print(f"{path}: {len(rows)} parameters, valid; {n_changed} differ from PX4 defaults")
    if shown:
        print(f"{'NAME':<17}{'VALUE':>12} {'DEFAULT':>10}  {'TYPE':<7}{'UNIT':<14}DESCRIPTION")
    for r in shown:
        mark = "*" if r["changed"] else " "
        print(f"{r['name']:<16}{mark}{_fmt(r['value']):>12} {_fmt(r['default']):>10}  "
              f"{r['type']:<7}{r['unit']:<14}{r['description']}")
    return 0


def _same(a: float | int, b: float | int | None, ptype: ParamType) -> bool:
    return b is not None and values_equal(a, b, ptype)


# ---------------------------------------------------------------------------------------------
# live commands


def cmd_diff(args: argparse.Namespace) -> int:
    """Compare FILE with the vehicle at --connect; exit 1 if anything differs."""
    from gcs.offboard.params_sync import ParamSyncError, connect, diff_live

    wanted = _load(args)
    if isinstance(wanted, int):
        return wanted

    async def run():
        link = await _connect(args, connect)
        try:
            return await diff_live(link, wanted, args.exclude)
        finally:
            link.close()

    try:
        d = _run(run())
    except ParamSyncError as exc:
        return _fail(args, str(exc))
    out = d.to_dict()
    if args.json:
        emit_json({"file": str(resolve_file(args.file)), "connect": args.connect, **out})
        return 0 if d.clean else 1
    print(f"{resolve_file(args.file)} vs {args.connect}: {d.same} equal, {len(d.changed)} "
          f"changed, {len(d.missing)} missing on vehicle, {len(d.type_mismatch)} type "
          f"mismatches, {len(d.extra)} on vehicle only")
    for name, fv, vv in d.changed:
        print(f"  changed   {name:<16} file {_fmt(fv):>10}  vehicle {_fmt(vv):>10}")
    for name in d.missing:
        print(f"  missing   {name:<16} (the vehicle has no such parameter)")
    for name, ft, vt in d.type_mismatch:
        print(f"  type      {name:<16} file {ft.name}, vehicle {vt.name}")
    return 0 if d.clean else 1


def cmd_upload(args: argparse.Namespace) -> int:
    """Write FILE's differing values to the vehicle (with --apply) and verify by read-back."""
    from gcs.offboard.params_sync import ParamSyncError, VehicleArmedError, connect, upload

    wanted = _load(args)
    if isinstance(wanted, int):
        return wanted
    bar = Progress(1, "upload", enabled=not args.json and args.apply)

    def progress(done: int, total: int, name: str) -> None:
        bar.total = max(float(total), 1e-12)
        bar.update(done, name)

    async def run():
        link = await _connect(args, connect)
        try:
            return await upload(link, wanted, apply=args.apply, exclude=args.exclude,
                                progress=progress)
        finally:
            link.close()

    try:
        report = _run(run())
    except VehicleArmedError as exc:
        return _fail(args, str(exc), armed=True)
    except ParamSyncError as exc:
        return _fail(args, str(exc))
    finally:
        bar.close()
    out = report.to_dict()
    if args.json:
        emit_json({"file": str(resolve_file(args.file)), "connect": args.connect, **out})
        return 0 if report.ok else 1
    verb = "wrote" if args.apply else "would write (dry run; add --apply to write)"
    print(f"{resolve_file(args.file)} -> {args.connect}: {report.unchanged} already equal, "
          f"{verb} {len(report.planned)}")
    for name, old, new in report.planned:
        state = ""
        if args.apply:
            state = "verified" if name in report.verified else "FAILED"
        print(f"  {name:<16} {_fmt(old):>10} -> {_fmt(new):<10} {state}")
    for name, reason in report.failed:
        print(f"  FAILED    {name:<16} {reason}")
    for name in report.missing:
        print(f"  missing   {name:<16} (not on the vehicle; not written)")
    for name, ft, vt in report.type_mismatch:
        print(f"  type      {name:<16} file {ft}, vehicle {vt} (not written)")
    if report.excluded:
        print(f"  excluded  {len(report.excluded)} parameter(s) by --exclude")
    if args.apply:
        print(f"summary: {len(report.verified)}/{len(report.planned)} written and verified")
    return 0 if report.ok else 1


def cmd_download(args: argparse.Namespace) -> int:
    """Save every parameter of the vehicle at --connect to FILE (QGC format)."""
    from gcs.offboard.params_sync import ParamSyncError, connect, download

    path = Path(args.file)
    if path.exists() and not args.force:
        return _fail(args, f"{path} exists; add --force to overwrite", loc="FILE")
    if not path.parent.is_dir():  # bad input, before connecting
        return _fail(args, f"{path.parent}: no such directory", loc="FILE")

    async def run():
        link = await _connect(args, connect)
        try:
            return await download(link)
        finally:
            link.close()

    try:
        params = _run(run())
    except ParamSyncError as exc:
        return _fail(args, str(exc))
    try:
        save_param_file(path, params, comment=f"Downloaded from {args.connect}")
    except (OSError, ParamError) as exc:
        return _fail(args, f"cannot write {path}: {exc}", loc="FILE")
    known = sum(1 for n in params.names() if n in PARAM_META)
    if args.json:
        emit_json({"ok": True, "file": str(path), "connect": args.connect, "count": len(params),
                   "described": known})
        return 0
    print(f"saved {len(params)} parameters from {args.connect} to {path} "
          f"({known} described in airframe.param_meta)")
    return 0


# ---------------------------------------------------------------------------------------------
# list


def cmd_list(args: argparse.Namespace) -> int:
    """Every parameter with its metadata: the vehicle's (--connect) or FILE's with the table."""
    from gcs.params.metadata import MetadataError, table_metadata
    from gcs.params.screen import row

    if args.connect is None and args.file is None:
        return _fail(args, "give a parameter FILE (or vehicle name) or --connect URL",
                     loc="FILE")
    if args.connect is not None:
        from gcs.offboard.params_sync import ParamSyncError, connect, download
        from gcs.params.vehicle_metadata import fetch_vehicle_metadata

        async def run():
            link = await _connect(args, connect)
            try:
                values = await download(link)
                try:
                    meta = await fetch_vehicle_metadata(link.system, max(args.timeout, 5.0))
                except MetadataError as exc:
                    meta = table_metadata(f"built-in table: {exc}")
                return values, meta
            finally:
                link.close()

        try:
            values, meta = _run(run())
        except ParamSyncError as exc:
            return _fail(args, str(exc))
        origin = args.connect
    else:
        loaded = _load(args)
        if isinstance(loaded, int):
            return loaded
        values, meta = loaded, table_metadata("built-in table (offline: a file, no vehicle)")
        origin = str(resolve_file(args.file))
    q = args.search.lower()
    rows = [row(n, v, t, meta.get(n), None) for n, v, t in values.entries()]
    rows = [r for r in rows if not q or q in r["name"].lower()
            or q in r["short_desc"].lower() or q in r["group"].lower()]
    if args.json:
        emit_json({"ok": True, "from": origin, "count": len(rows),
                   "metadata": {"source": meta.source, "note": meta.note}, "params": rows})
        return 0
    print(f"{origin}: {len(rows)} parameters; metadata from the {meta.source} ({meta.note})")
    group = None
    for r in sorted(rows, key=lambda r: (r["group"], r["name"])):
        if r["group"] != group:
            group = r["group"]
            print(f"[{group}]")
        lo = "-inf" if r["min"] is None else _fmt(r["min"])
        hi = "inf" if r["max"] is None else _fmt(r["max"])
        rng = "" if r["min"] is None and r["max"] is None else f"{lo}..{hi}"
        mark = "*" if r["non_default"] else " "
        desc = r["short_desc"] or ("(unknown: no metadata)" if not r["known"] else "")
        print(f"  {r['name']:<16}{mark}{_fmt(r['value']):>12} {r['units']:<12}{rng:<18}{desc}")
    return 0
