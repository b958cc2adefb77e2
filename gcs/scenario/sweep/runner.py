"""Running a sweep: plan the runs, skip those already in the rows file, fly, write rows.

``run_sweep(sweep, engine, out_dir, resume, progress)`` writes ``<out>/sweep.json`` (what
was swept, its digest, the software version) and ``<out>/rows.jsonl`` (one row per run as it
completes, :mod:`gcs.scenario.sweep.rows`). With ``resume`` it checks that the folder holds
the same sweep (digest) and flies only the runs that have no row yet, so a killed sweep
resumed never repeats or loses a finished run. ``progress(done, total, row)`` is called
after every row (the CLI draws rate and ETA from it).
"""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.atomic_write import atomic_write_text
from gcs.scenario.sweep.cells import runs
from gcs.scenario.sweep.engines import Engine
from gcs.scenario.sweep.rows import RowLog, read_rows
from gcs.scenario.sweep.spec import Sweep

ProgressFn = Callable[[int, int, dict[str, Any]], None]
ROWS_FILE = "rows.jsonl"
META_FILE = "sweep.json"


class SweepStateError(ValueError):
    """The output folder cannot take this sweep (holds another, or rows without --resume)."""


@dataclass
class SweepRun:
    """What a sweep run did: the rows (all, resumed ones included) and the counts."""

    rows: list[dict[str, Any]]
    total: int
    flown: int
    resumed: int
    wall_s: float
    out_dir: Path


def software_version() -> str:
    """``streamline-gcs <version>`` plus the git commit of the checkout when there is one."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("streamline-gcs")
    except PackageNotFoundError:
        v = "unknown"
    try:
        rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).parent, check=False)
        if rev.returncode == 0 and rev.stdout.strip():
            v += f"+g{rev.stdout.strip()}"
    except (OSError, subprocess.SubprocessError):
        pass
    return v


def _meta(sweep: Sweep, version: str) -> dict[str, Any]:
    return {"schema": "streamline.sweep-run/1", "name": sweep.name, "source": sweep.source,
            "digest": sweep.digest(), "fine": sweep.fine, "runs": sweep.n_runs,
            "cells": sweep.n_cells, "version": version,
            "axes": [{"name": a.name, "path": a.path, "unit": a.unit, "values": list(a.values)}
                     for a in sweep.axes],
            "controllers": list(sweep.controllers), "transports": list(sweep.transports),
            "repeats": sweep.repeats, "seed": sweep.seed, "metrics": list(sweep.metrics),
            "envelope": sweep.envelope.model_dump()}


def prepare(sweep: Sweep, out_dir: Path, resume: bool) -> None:
    """Check the folder fits (SweepStateError) and write sweep.json."""
    meta_path, rows_path = out_dir / META_FILE, out_dir / ROWS_FILE
    if resume and meta_path.is_file():
        old = json.loads(meta_path.read_text())
        if old.get("digest") != sweep.digest():
            raise SweepStateError(f"{out_dir} holds another sweep ({old.get('name')}, digest "
                                  f"{old.get('digest')}; this one is {sweep.digest()}): "
                                  "use another --out")
    elif not resume and rows_path.is_file() and read_rows(rows_path):
        raise SweepStateError(f"{rows_path} already has rows: --resume to go on, or use "
                              "another --out")


def run_sweep(sweep: Sweep, engine: Engine, out_dir: str | Path, resume: bool = False,
              progress: ProgressFn | None = None) -> SweepRun:
    """Fly every run of the sweep not yet in ``<out>/rows.jsonl``; returns all rows."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prepare(sweep, out, resume)
    version = software_version()
    atomic_write_text(out / META_FILE, json.dumps(_meta(sweep, version), indent=2) + "\n")
    log = RowLog(out / ROWS_FILE)
    done = log.open(resume)
    have = {r["run_id"] for r in done}
    todo = [r for r in runs(sweep, version) if r.run_id not in have]
    rows = list(done)
    total = len(rows) + len(todo)
    t0 = time.perf_counter()

    def on_row(row: dict[str, Any]) -> None:
        log.write(row)
        rows.append(row)
        if progress is not None:
            progress(len(rows), total, row)

    try:
        engine.run(todo, on_row)
    finally:
        log.close()
    return SweepRun(rows, total, len(rows) - len(done), len(done),
                    time.perf_counter() - t0, out)
