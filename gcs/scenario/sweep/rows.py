"""The rows file: one JSON line per finished run, appended and flushed as each completes.

``RowLog(path)`` appends rows (``write`` flushes and fsyncs each line, so a killed sweep
keeps every row it reported). ``read_rows`` reads a rows file back; a last line cut off by a
kill (no newline, not JSON) is not a finished run: ``RowLog.open(resume=True)`` drops it
from the file before appending. Rows are deduplicated by ``run_id`` on reading.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, TextIO


class RowsError(ValueError):
    """A rows file that cannot be used (a line in the middle is not a row)."""


def _parse(text: str, path: Path) -> tuple[list[dict[str, Any]], int]:
    """Rows and the byte length of the complete lines (a torn last line excluded)."""
    rows: list[dict[str, Any]] = []
    good = 0
    lines = text.split("\n")
    for i, line in enumerate(lines):
        last = i == len(lines) - 1
        if last and line == "":
            break
        try:
            row = json.loads(line)
            if not isinstance(row, dict) or "run_id" not in row:
                raise ValueError("not a row")
        except ValueError:
            if last:  # torn by a kill mid-write: not a finished run
                break
            raise RowsError(f"{path}: line {i + 1} is not a result row") from None
        if last:  # complete JSON without its newline: keep it, the newline is added
            rows.append(row)
            good += len(line.encode())
            break
        rows.append(row)
        good += len(line.encode()) + 1
    return rows, good


def read_rows(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The finished runs in a rows file, first occurrence of each run_id."""
    p = Path(path)
    if not p.is_file():
        return []
    rows, _ = _parse(p.read_text(encoding="utf-8"), p)
    seen: set[str] = set()
    out = []
    for r in rows:
        if r["run_id"] not in seen:
            seen.add(r["run_id"])
            out.append(r)
    return out


class RowLog:
    """Append-only writer of a rows file (one fsynced line per row)."""

    def __init__(self, path: str | os.PathLike[str]):
        self.path = Path(path)
        self._fh: TextIO | None = None

    def open(self, resume: bool) -> list[dict[str, Any]]:
        """Open for appending; with ``resume`` return the rows already there (torn tail
        removed), else start an empty file."""
        done: list[dict[str, Any]] = []
        if resume and self.path.is_file():
            text = self.path.read_text(encoding="utf-8")
            _, good = _parse(text, self.path)
            with self.path.open("r+b") as fh:
                fh.truncate(good)
                if good and not text.encode()[:good].endswith(b"\n"):
                    fh.seek(good)
                    fh.write(b"\n")
            done = read_rows(self.path)
        else:
            self.path.write_text("")
        self._fh = self.path.open("a", encoding="utf-8")
        return done

    def write(self, row: dict[str, Any]) -> None:
        """Append one row and push it to the disk."""
        assert self._fh is not None, "open() first"
        self._fh.write(json.dumps(row, sort_keys=True, allow_nan=False) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        """Close the file."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
