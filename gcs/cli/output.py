"""Shared CLI output helpers: the --json convention, the exit-code convention, the one --json
error shape and a progress line on stderr.

Every `gcs` command: exit 0 ok, 1 a flight/check/expectation failed, 2 bad input (a missing
file is 2 in every command). Under --json exactly one JSON object goes to stdout; an error is
``{"ok": false, "problems": [{"loc": "...", "msg": "..."}]}`` (:func:`emit_problems`).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any


def emit_json(obj: Any) -> None:
    """Print exactly one JSON object on stdout (the project-wide --json convention)."""
    sys.stdout.write(json.dumps(obj, default=_default, allow_nan=False) + "\n")
    sys.stdout.flush()


def _default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if hasattr(o, "__dict__"):
        return o.__dict__
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


class Progress:
    """A one-line progress bar on stderr; silent when disabled (e.g. under --json)."""

    def __init__(self, total: float, label: str = "", enabled: bool = True, width: int = 30):
        self.total = max(float(total), 1e-12)
        self.label = label
        self.enabled = enabled
        self.width = width
        self._last = 0.0

    def update(self, done: float, extra: str = "") -> None:
        """Redraw at most 10 times a second with `done` out of `total`."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < 0.1 and done < self.total:
            return
        self._last = now
        frac = min(max(done / self.total, 0.0), 1.0)
        filled = int(frac * self.width)
        bar = "#" * filled + "-" * (self.width - filled)
        sys.stderr.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}% {extra}\x1b[K")
        sys.stderr.flush()

    def close(self) -> None:
        """End the progress line."""
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


# --- the exit-code convention and the one --json error shape ----------------------------------
EXIT_OK = 0  # the command did what was asked
EXIT_FAILED = 1  # a flight, a check or an expectation failed (the input was fine)
EXIT_BAD_INPUT = 2  # bad input: a missing/unreadable file, a malformed value, an unknown name


def problem(loc: str, msg: str) -> dict[str, str]:
    """One problem in the --json error shape: ``loc`` (where: an option, a file, a path into
    a document such as ``segments[2].radius``) and ``msg`` (what is wrong)."""
    return {"loc": str(loc), "msg": str(msg)}


def as_problems(items: Iterable[Any], source: str | None = None) -> list[dict[str, str]]:
    """Normalise problems to ``[{"loc", "msg"}]``.

    Accepts gcs.mission.validation.Problem-like objects (``location``/``message``), dicts with
    loc/msg or location/message, (loc, msg) pairs and plain strings (loc ``source`` or "").
    A problem with an empty location is located at ``source`` (the file it came from).
    """
    out = []
    for item in items:
        if isinstance(item, str):
            loc, msg = "", item
        elif isinstance(item, tuple):
            loc, msg = item
        elif isinstance(item, dict):
            loc = item.get("loc", item.get("location", ""))
            msg = item.get("msg", item.get("message", ""))
        else:
            loc, msg = getattr(item, "location", ""), getattr(item, "message", str(item))
        out.append(problem(loc or source or "", msg))
    return out


def emit_problems(
    command: str,
    problems: Iterable[Any],
    *,
    json_mode: bool,
    code: int = EXIT_BAD_INPUT,
    source: str | None = None,
    **extra: Any,
) -> int:
    """Report problems and return the exit status ``code`` (default 2, bad input).

    With ``json_mode``: one JSON object ``{"ok": false, **extra, "problems": [{"loc", "msg"}]}``
    on stdout. Otherwise one line per problem on stderr: ``gcs COMMAND: LOC: MSG``.
    """
    items = as_problems(problems, source)
    if json_mode:
        emit_json({"ok": False, **extra, "problems": items})
    else:
        for p in items:
            where = f"{p['loc']}: " if p["loc"] else ""
            sys.stderr.write(f"gcs {command}: {where}{p['msg']}\n")
        sys.stderr.flush()
    return code


def fail(command: str, loc: str, msg: str, *, json_mode: bool, code: int = EXIT_BAD_INPUT,
         **extra: Any) -> int:
    """One problem: :func:`emit_problems` with ``[problem(loc, msg)]``."""
    return emit_problems(command, [problem(loc, msg)], json_mode=json_mode, code=code, **extra)


def input_file_problem(path: str | os.PathLike[str], loc: str) -> dict[str, str] | None:
    """A problem when ``path`` is not a readable regular file (missing, a directory, no read
    permission), located at ``loc`` (the argument: "MISSION.json", "--world"); else None."""
    p = Path(path)
    if not p.exists():
        return problem(loc, f"{p}: no such file")
    if not p.is_file():
        return problem(loc, f"{p}: not a regular file")
    if not os.access(p, os.R_OK):
        return problem(loc, f"{p}: not readable (permission denied)")
    return None


def unknown_vehicle_problem(name: str, loc: str = "--vehicle") -> dict[str, str] | None:
    """A problem naming the known vehicles when ``name`` has no spec file; else None."""
    from airframe.spec import available_vehicles

    known = available_vehicles()
    if name in known:
        return None
    return problem(loc, f"unknown vehicle {name!r}; known: {', '.join(known)}")


def format_length_m(value_m: float | None, digits: int = 3) -> str:
    """A length [m] with ``digits`` significant figures in a unit that shows them: m from
    1 m, cm from 1 cm, else mm (0.0004 m -> "0.400 mm", never "0.0 cm"); "-" for None."""
    if value_m is None:
        return "-"
    if not math.isfinite(value_m):
        return f"{value_m} m"
    mag = abs(value_m)
    if mag >= 1.0:
        scale, unit = 1.0, "m"
    elif mag >= 0.01:
        scale, unit = 100.0, "cm"
    else:
        scale, unit = 1000.0, "mm"
    v = float(f"{value_m * scale:.{digits - 1}e}")  # rounded first: 9.999 mm -> 10.0 mm
    if v == 0.0:
        return f"0 {unit}"
    decimals = max(digits - 1 - math.floor(math.log10(abs(v))), 0)
    return f"{v:.{decimals}f} {unit}"
