"""make test's three passes: every test runs in exactly one, and the workers' guard lets it.

The passes are the Makefile's pytest commands (``make -n test``), their ``-m`` expressions
evaluated by pytest's own expression parser over every combination of the markers that
decide a pass; the guard is tests/conftest.py's ``worker_skip_reason``.
"""

from __future__ import annotations

import functools
import itertools
import re
import shlex
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from _pytest.mark.expression import Expression

from tests.conftest import (
    MAVLINK_IN_WORKER,
    NOT_WIRE_IN_WIRE_PASS,
    REALTIME_IN_WORKER,
    WIRE_PASS_ENV,
    worker_skip_reason,
)

REPO = Path(__file__).resolve().parents[1]
DECIDING = ("mavlink", "realtime", "browser", "slow")


@dataclass(frozen=True)
class Pass:
    expr: str
    in_worker: bool
    wire_pass: bool
    junit: str


@functools.cache
def make_test_passes() -> tuple[Pass, ...]:
    """The pytest commands of ``make test``, as make would run them (read once per session)."""
    dry = subprocess.run(["make", "-n", "-s", "test"], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout
    # the recipe is one shell line continued with backslashes: join, then split at pytest
    script = dry.replace("\\\n", " ")
    wire_env = f"{WIRE_PASS_ENV}=1"
    passes = []
    for cmd in re.findall(rf"((?:{wire_env} )?\S*/pytest [^;|]*)", script):
        words = shlex.split(cmd)
        expr = words[words.index("-m") + 1]
        junit = next(w.split("=", 1)[1] for w in words if w.startswith("--junitxml="))
        in_worker = "-n" in words and words[words.index("-n") + 1] != "0"
        passes.append(Pass(expr, in_worker, words[0] == wire_env, junit))
    return tuple(passes)


def test_make_test_has_the_lockstep_wire_and_serial_passes():
    passes = make_test_passes()
    assert [p.junit for p in passes] == ["out/test-parallel.xml", "out/test-wire.xml",
                                        "out/test-serial.xml"]
    assert [(p.in_worker, p.wire_pass) for p in passes] == [(True, False), (True, True),
                                                            (False, False)]


@pytest.mark.parametrize("markers", [
    frozenset(c) for n in range(len(DECIDING) + 1) for c in itertools.combinations(DECIDING, n)
], ids=lambda m: "+".join(sorted(m)) or "none")
def test_every_test_runs_in_exactly_one_pass_and_is_not_skipped_there(markers):
    chosen = [p for p in make_test_passes()
              if Expression.compile(p.expr).evaluate(lambda name: name in markers)]
    assert len(chosen) == 1, (markers, chosen)
    p = chosen[0]
    assert worker_skip_reason(set(markers), in_worker=p.in_worker, wire_pass=p.wire_pass) is None
    # where the wall clock or Chromium is concerned, no neighbour at all
    if markers & {"realtime", "browser"}:
        assert not p.in_worker
    # a paced simulator shares the cores only with other paced simulators
    if "mavlink" in markers and p.in_worker:
        assert p.wire_pass


def test_the_guard_skips_what_a_worker_may_not_run_with_a_reason():
    assert worker_skip_reason({"realtime", "mavlink"}, in_worker=True,
                              wire_pass=True) == REALTIME_IN_WORKER
    assert worker_skip_reason({"mavlink"}, in_worker=True, wire_pass=False) == MAVLINK_IN_WORKER
    assert worker_skip_reason({"slow"}, in_worker=True, wire_pass=True) == NOT_WIRE_IN_WIRE_PASS
    assert worker_skip_reason({"mavlink"}, in_worker=True, wire_pass=True) is None
    # a developer's own serial pytest runs everything
    assert worker_skip_reason({"realtime", "browser"}, in_worker=False, wire_pass=False) is None
