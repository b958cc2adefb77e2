"""Suite-wide test settings: hypothesis profiles, the real-time marker's guard, CPU figures.

Hypothesis runs derandomized under ``make test`` (the profile ``ci``, the default): every
run draws the same examples, so the suite's verdict depends on the code alone and a red run
is reproducible. ``make fuzz`` selects the profile ``fuzz``: fresh random examples and many
more of them, to look for new failures; anything it finds is fixed and pinned as a named
example in the test it came from.

``make test`` runs in three passes (docs/testing.md): everything not marked ``realtime``,
``mavlink`` or ``browser`` on two pytest-xdist workers; then the ``mavlink`` tests that are
neither ``realtime`` nor ``browser`` on two workers side by side (``STREAMLINE_WIRE_PASS=1``);
then ``realtime`` and ``browser`` serially. A ``realtime`` test measures the wall clock (a
rate, a timeout, a radio's bytes per second), so it shares the cores with no other test; a
``mavlink`` test flies a simulator child paced at K x the wall clock with the vehicle's link
timers on the wall clock, so it may share them only with another such test (each needs a
fraction of a core), never with a CPU-bound lockstep flight. Collected inside a worker where
it may not run, a test is skipped with a reason, never run starved.

Every test's CPU seconds (this process plus the children it reaped: simulators, CLIs) go into
its report as the user property ``cpu_s`` (so into ``--junitxml``); wall figures on a shared
machine swing with the load, CPU figures much less (bench/suite_bench.py reads both).
"""

from __future__ import annotations

import os
import resource
import time

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("fuzz", derandomize=False, print_blob=True, max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

_CPU0 = pytest.StashKey[float]()

REALTIME_IN_WORKER = (
    "realtime: measures the wall clock, so it runs in make test's serial pass "
    "(pytest -m realtime), never beside another xdist worker"
)
MAVLINK_IN_WORKER = (
    "mavlink: a simulator child paced at K x the wall clock, so it runs in make test's wire "
    "pass (STREAMLINE_WIRE_PASS=1 pytest -n 2 -m mavlink), never beside a lockstep worker"
)
BROWSER_IN_WORKER = (
    "browser: Chromium's processes need the cores, so it runs in make test's serial pass "
    "(pytest -m browser), never beside another xdist worker"
)
NOT_WIRE_IN_WIRE_PASS = (
    "the wire pass (STREAMLINE_WIRE_PASS=1) runs only mavlink tests side by side; a lockstep "
    "flight would take a whole core from its neighbour's paced simulator"
)
WIRE_PASS_ENV = "STREAMLINE_WIRE_PASS"
"""Set by make test's second pass: its xdist workers run only K-paced ``mavlink`` tests
(neither ``realtime`` nor ``browser``), two side by side (docs/testing.md)."""


def _cpu_s() -> float:
    """CPU seconds of this process (all threads) and of its reaped children."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


REALTIME_ELSEWHERE = (
    # 100 Hz of SET_ATTITUDE_TARGET at 2x real time: 200 Hz of wall clock, the rate that
    # starved tests/test_fly_attitude_rate.py under load (its owner: move it to 1x + marker)
    "tests/test_geometric_rate.py::test_thesis_circle_attitude_rate_over_mavsdk",
    # SPEED = 1.0: a 5 s simulation-clock timeout measured against the wall clock
    "tests/clients/test_client_failure_injection.py::",
    # SPEED = 1.0: the joystick stream and COM_RC_LOSS_T run on the wall clock
    "tests/clients/test_client_joystick.py::",
)
"""Wall-clock tests in files this conftest's owner does not edit, marked ``realtime`` here by
node id (prefix) until their own files carry the marker."""


def worker_skip_reason(markers: set[str], *, in_worker: bool, wire_pass: bool) -> str | None:
    """Why a test with these marker names may not run here (None: it may).

    in_worker: inside a pytest-xdist worker (a neighbour runs beside it); wire_pass: the
    workers run make test's wire pass (``STREAMLINE_WIRE_PASS=1``). Outside a worker
    everything runs: the serial pass, or a developer's own pytest."""
    if not in_worker:
        return None
    if "realtime" in markers:
        return REALTIME_IN_WORKER
    if "browser" in markers:
        return BROWSER_IN_WORKER
    if "mavlink" in markers and not wire_pass:
        return MAVLINK_IN_WORKER
    if wire_pass and "mavlink" not in markers:
        return NOT_WIRE_IN_WIRE_PASS
    return None


@pytest.hookimpl(tryfirst=True)  # before -m deselects by marker
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.nodeid.startswith(REALTIME_ELSEWHERE):
            item.add_marker(pytest.mark.realtime)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item: pytest.Item):
    item.stash[_CPU0] = _cpu_s()
    # checked here, not at collection: every conftest (tests/clients/ marks its own) has
    # added its markers by now
    names = {m.name for m in item.iter_markers()}
    reason = worker_skip_reason(names, in_worker=bool(os.environ.get("PYTEST_XDIST_WORKER")),
                                wire_pass=os.environ.get(WIRE_PASS_ENV) == "1")
    if reason is not None:
        pytest.skip(reason)
    yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    if call.when == "teardown" and _CPU0 in item.stash:
        item.user_properties.append(("cpu_s", round(_cpu_s() - item.stash[_CPU0], 3)))
    yield

