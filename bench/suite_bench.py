"""The test suite's own figures: wall time of ``make test`` and its slowest tests.

    python -m bench.suite_bench [--json] [--junit FILE ...] [--top N]

``make test`` writes one JUnit XML file per pass (``out/test-parallel.xml``: everything not
marked ``mavlink``, ``realtime`` or ``browser``, on two xdist workers; ``out/test-wire.xml``:
the ``mavlink`` tests that are neither ``realtime`` nor ``browser``, on two workers side by
side; ``out/test-serial.xml``: ``realtime`` and ``browser``, serially) and the wall time of
the whole target (``out/test-wall.json``). This reads those
files (or the ones given) rather than running the suite again: ``make bench`` stays minutes
shorter, and the figures are the ones of the run that was judged.

Figures: ``wall_s`` (the target's wall clock if recorded, else the sum of the passes'
durations), per pass its duration, test/failure/error/skip counts, the ``slowest`` tests by
wall seconds (setup + call + teardown, as pytest's ``--durations`` sums them) with their
``cpu_s`` (tests/conftest.py records the CPU seconds of the pytest process and its reaped
children per test: on a shared machine wall figures swing with the load, CPU figures much
less), and ``cpu_s`` for the whole suite. Without the files: ``{"available": false, ...}``.
"""

from __future__ import annotations

import argparse
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from gcs.cli.output import emit_json

OUT = Path(__file__).resolve().parent.parent / "out"
DEFAULT_JUNIT = (OUT / "test-parallel.xml", OUT / "test-wire.xml", OUT / "test-serial.xml")
WALL_FILE = OUT / "test-wall.json"
TOP = 10


def _test_id(case: ET.Element) -> str:
    """pytest's node id back from JUnit's classname (dotted path + class) and name."""
    parts = case.get("classname", "").split(".")
    # tests.test_x.TestClass -> tests/test_x.py::TestClass; tests.test_x -> tests/test_x.py
    for i in range(len(parts), 0, -1):
        if parts[i - 1].startswith("test_"):
            path = "/".join(parts[:i]) + ".py"
            return "::".join([path, *parts[i:], case.get("name", "")])
    return "::".join([*parts, case.get("name", "")])


def read_junit(path: Path) -> dict[str, Any]:
    """One pass's figures from a pytest JUnit XML file."""
    root = ET.parse(path).getroot()
    suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
    cases = []
    for suite in suites:
        for case in suite.iter("testcase"):
            props = {p.get("name"): p.get("value") for p in case.iter("property")}
            outcome = "passed"
            for tag in ("failure", "error", "skipped"):
                if case.find(tag) is not None:
                    outcome = tag
            cases.append({
                "test": _test_id(case),
                "wall_s": float(case.get("time", 0.0)),
                "cpu_s": float(props["cpu_s"]) if "cpu_s" in props else None,
                "outcome": outcome,
            })
    return {
        "file": str(path),
        "duration_s": sum(float(s.get("time", 0.0)) for s in suites),
        "timestamp": suites[0].get("timestamp") if suites else None,
        "tests": len(cases),
        "failures": sum(c["outcome"] == "failure" for c in cases),
        "errors": sum(c["outcome"] == "error" for c in cases),
        "skipped": sum(c["outcome"] == "skipped" for c in cases),
        "cases": cases,
    }


def figures(paths: list[Path], wall_file: Path | None = WALL_FILE, top: int = TOP) -> dict:
    """The suite's figures from the passes' JUnit files (missing files are named, not fatal)."""
    present = [p for p in paths if p.exists()]
    if not present:
        return {"available": False,
                "reason": "no JUnit file: run make test first (it writes "
                          + ", ".join(str(p) for p in paths) + ")"}
    passes = [read_junit(p) for p in present]
    cases = [c for p in passes for c in p["cases"]]
    wall = None
    if wall_file is not None and wall_file.exists():
        wall = json.loads(wall_file.read_text()).get("wall_s")
    cpu = [c["cpu_s"] for c in cases if c["cpu_s"] is not None]
    slowest = sorted(cases, key=lambda c: c["wall_s"], reverse=True)[:top]
    return {
        "available": True,
        "wall_s": round(wall if wall is not None else sum(p["duration_s"] for p in passes), 1),
        "wall_source": "make test" if wall is not None else "sum of pass durations",
        "passes": [{k: (round(v, 1) if isinstance(v, float) else v)
                    for k, v in p.items() if k != "cases"} for p in passes],
        "missing": [str(p) for p in paths if not p.exists()],
        "tests": len(cases),
        "failed": sum(c["outcome"] in ("failure", "error") for c in cases),
        "cpu_s": round(sum(cpu), 1) if cpu else None,
        "slowest": [{"test": c["test"], "wall_s": round(c["wall_s"], 2),
                     "cpu_s": c["cpu_s"]} for c in slowest],
    }


def run() -> dict[str, Any]:
    """For bench.run_all: the figures of the last ``make test``."""
    return figures(list(DEFAULT_JUNIT))


def main(argv: list[str] | None = None) -> int:
    """CLI entry point (exit 0; 2 on a file that is not JUnit XML)."""
    parser = argparse.ArgumentParser(prog="python -m bench.suite_bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--junit", nargs="+", type=Path, metavar="FILE",
                        help="JUnit XML files of the passes (default: make test's)")
    parser.add_argument("--top", type=int, default=TOP, help="how many slowest tests")
    args = parser.parse_args(argv)
    paths = args.junit or list(DEFAULT_JUNIT)
    missing = [p for p in (args.junit or []) if not p.is_file()]
    if missing:
        problems = [{"loc": f"--junit {p}", "msg": "no such file"} for p in missing]
        if args.json:
            emit_json({"ok": False, "problems": problems})
        else:
            sys.stderr.write("".join(f"suite_bench: {p}: no such file\n" for p in missing))
        return 2
    try:
        result = figures(paths, wall_file=None if args.junit else WALL_FILE, top=args.top)
    except (ET.ParseError, OSError, ValueError) as exc:
        problem = {"ok": False, "problems": [{"loc": "--junit", "msg": str(exc)}]}
        if args.json:
            emit_json(problem)
        else:
            sys.stderr.write(f"suite_bench: {exc}\n")
        return 2
    if args.json:
        emit_json(result)
    elif not result["available"]:
        sys.stdout.write(result["reason"] + "\n")
    else:
        sys.stdout.write(f"make test: {result['wall_s']} s wall ({result['wall_source']}), "
                         f"{result['tests']} tests, {result['failed']} failed, "
                         f"cpu {result['cpu_s']} s\n")
        for c in result["slowest"]:
            sys.stdout.write(f"  {c['wall_s']:8.2f} s  cpu {c['cpu_s']}  {c['test']}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
