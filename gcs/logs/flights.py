"""The ground station's flight list: one directory, every flight's files under one id.

A flight ``<id>`` is ``<id>.csv`` (the flight record, docs/flight-record.md), ``<id>.tlog``
(its MAVLink traffic, gcs.logs.tlog) and ``<id>.json`` (its summary), any of them present.
Ids are ``<UTC start, YYYYMMDDTHHMMSSZ>-<mission name, slugged>`` from ``new_flight``; any
file stem of the allowed characters counts (``gcs fly --record DIR/x.csv`` makes flight
``x``). Lookups take an id and a kind from the outside (web, CLI), so they are checked before
any path is built: ``FLIGHT_ID`` characters only, a kind from ``KINDS``, and the file must be
a regular file directly in the directory (no ``..``, no separators, no symlink out).
"""

from __future__ import annotations

import datetime as dt
import json
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from common.atomic_write import atomic_write_text

KINDS = {"csv": "text/csv", "tlog": "application/octet-stream", "json": "application/json"}
"""File kinds of a flight and their media types."""
FLIGHT_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")


class FlightLogError(Exception):
    """A flight file cannot be given: ``loc`` names the input, ``status`` the HTTP status
    (404 no such flight or file, 422 a malformed id or kind)."""

    def __init__(self, loc: str, msg: str, status: int) -> None:
        super().__init__(msg)
        self.loc, self.msg, self.status = loc, msg, status


@dataclass(frozen=True)
class FlightFiles:
    """One flight: id, its files' sizes [bytes] by kind, last change [s since the epoch],
    and the summary's outcome / reason / duration when a summary was written."""

    id: str
    files: dict[str, int]
    modified_s: float
    outcome: str | None = None
    reason: str | None = None
    duration_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return asdict(self)


def slug(name: str) -> str:
    """A mission name as id characters (letters, digits, '-'; at most 40)."""
    s = re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-")
    return (s or "flight")[:40]


class FlightLogDir:
    """The flights in ``root`` (created on the first new flight)."""

    def __init__(self, root: Path | str):
        self.root = Path(root)

    def new_flight(self, name: str, now: dt.datetime | None = None) -> str:
        """A fresh flight id for a mission ``name`` started ``now`` (UTC); no file of it
        exists yet."""
        now = now or dt.datetime.now(dt.UTC)
        self.root.mkdir(parents=True, exist_ok=True)
        base = f"{now.strftime('%Y%m%dT%H%M%SZ')}-{slug(name)}"
        fid, n = base, 1
        while any((self.root / f"{fid}.{k}").exists() for k in KINDS):
            n += 1
            fid = f"{base}-{n}"
        return fid

    def file(self, flight_id: str, kind: str) -> Path:
        """Where ``kind`` of ``flight_id`` lives (not checked to exist): for writers."""
        check_id(flight_id)
        check_kind(kind)
        return self.root / f"{flight_id}.{kind}"

    def write_summary(self, flight_id: str, summary: dict[str, Any]) -> Path:
        """Write the flight's summary (``<id>.json``) atomically."""
        path = self.file(flight_id, "json")
        atomic_write_text(path, json.dumps(summary, indent=1, default=str) + "\n")
        return path

    def flights(self) -> list[FlightFiles]:
        """Every flight in the directory, newest first."""
        if not self.root.is_dir():
            return []
        found: dict[str, dict[str, int]] = {}
        mtimes: dict[str, float] = {}
        for p in self.root.iterdir():
            kind = p.suffix[1:]
            if kind not in KINDS or not FLIGHT_ID.fullmatch(p.stem) or not _regular(p):
                continue
            st = p.stat()
            found.setdefault(p.stem, {})[kind] = int(st.st_size)
            mtimes[p.stem] = max(mtimes.get(p.stem, 0.0), st.st_mtime)
        out = [self._entry(fid, files, mtimes[fid]) for fid, files in found.items()]
        return sorted(out, key=lambda f: (f.modified_s, f.id), reverse=True)

    def _entry(self, fid: str, files: dict[str, int], mtime: float) -> FlightFiles:
        extra: dict[str, Any] = {}
        if "json" in files:
            try:
                s = json.loads((self.root / f"{fid}.json").read_text())
                extra = {"outcome": s.get("outcome"), "reason": s.get("reason"),
                         "duration_s": s.get("duration_s")}
            except (OSError, ValueError, AttributeError):
                pass
        return FlightFiles(fid, dict(sorted(files.items())), mtime, **extra)

    def open_path(self, flight_id: str, kind: str) -> Path:
        """The existing file ``kind`` of ``flight_id``, checked (FlightLogError otherwise)."""
        path = self.file(flight_id, kind)
        if not _regular(path):
            if not any(_regular(self.root / f"{flight_id}.{k}") for k in KINDS):
                raise FlightLogError("flight_id", f"no flight {flight_id!r}", 404)
            raise FlightLogError("kind", f"flight {flight_id!r} has no {kind} file", 404)
        return path


def check_id(flight_id: str) -> None:
    """FlightLogError (422) unless ``flight_id`` is a well-formed flight id."""
    if not isinstance(flight_id, str) or not FLIGHT_ID.fullmatch(flight_id) \
            or ".." in flight_id:
        raise FlightLogError("flight_id", "a flight id is 1..128 letters, digits, '.', '_' "
                             "or '-', starting with a letter or digit", 422)


def check_kind(kind: str) -> None:
    """FlightLogError (422) unless ``kind`` is one of KINDS."""
    if kind not in KINDS:
        raise FlightLogError("kind", f"kind must be one of {', '.join(KINDS)}", 422)


def _regular(path: Path) -> bool:
    """A regular file that is not a symlink."""
    try:
        return path.is_file() and not path.is_symlink()
    except OSError:
        return False
