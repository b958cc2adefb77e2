"""Altitude and geofence metrics of a scenario run (pure, synthetic traces): the vertical
error against the path, breaches counted as separate excursions, the floor only in the
metrics window, and the implicit rule that a breach fails the run unless it is expected."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.mission.geometry import compile_path
from gcs.mission.io import mission_from_dict
from gcs.mission.model import Geofence
from gcs.scenario.metrics import (
    FENCE_RULE,
    RunContext,
    altitude_error_m,
    check_expectations,
    compute_metrics,
    fence_excess_m,
)
from gcs.scenario.model import Expectation
from gcs.scenario.trace import TraceBuilder

LINE = compile_path(mission_from_dict({
    "schema": "streamline.mission/1", "name": "line",
    "segments": [{"type": "line", "start": [0, 0, -1], "end": [10, 0, -1]}]}))
FENCE = Geofence(max_horizontal_m=8.0, max_altitude_m=2.0, min_altitude_m=0.5,
                 polygon=[(-1.0, -1.0), (-1.0, 1.0), (11.0, 1.0), (11.0, -1.0)])


def trace_of(alts, transit_rows: int = 0, dt: float = 0.1):
    """Along the line at 1 m/s at the given altitudes (up); the first rows in transit."""
    b = TraceBuilder()
    for k, a in enumerate(alts):
        t = k * dt
        p = (t, 0.0, -a)
        b.add(t, "transit" if k < transit_rows else "follow", p, p, (t, 0.0, -1.0),
              (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0, t / 10.0, 1.0)
    return b.build(released_s=transit_rows * dt, ended_by="end_s")


def test_altitude_error_is_signed_against_the_closest_path_point():
    pts = np.array([[2.0, 0.0, -1.7], [5.0, 0.3, -0.6], [np.nan, 0.0, 0.0]])
    err = altitude_error_m(LINE, pts)
    assert err[0] == pytest.approx(0.7) and err[1] == pytest.approx(-0.4)
    assert np.isnan(err[2])


def test_fence_excess_by_kind():
    pts = np.array([[1.0, 0.0, -1.0], [1.0, 0.0, -2.6], [1.0, 0.0, -0.2], [1.0, 1.5, -1.0],
                    [9.0, 0.0, -1.0]])
    excess, kinds = fence_excess_m(FENCE, pts, np.ones(len(pts), bool))
    assert excess[0] == 0.0 and kinds[0] == ""
    assert (excess[1], kinds[1]) == (pytest.approx(0.6), "ceiling")
    assert (excess[2], kinds[2]) == (pytest.approx(0.3), "floor")
    assert (excess[3], kinds[3]) == (pytest.approx(0.5), "polygon")
    assert (excess[4], kinds[4]) == (pytest.approx(1.0), "distance")
    # below the floor outside the metrics window (take-off): no breach
    excess, _ = fence_excess_m(FENCE, pts[2:3], np.zeros(1, bool))
    assert excess[0] == 0.0


def test_breaches_are_counted_per_excursion_and_fail_unless_expected():
    # two climbs through the 2 m ceiling; the low transit start (0.1 m) is not a breach
    alts = [0.1] * 3 + [1.0] * 10 + [2.3] * 5 + [1.0] * 10 + [2.1] * 3 + [1.0] * 5
    ctx = RunContext(LINE, (), 0.3, None, geofence=FENCE)
    m = compute_metrics(trace_of(alts, transit_rows=3), ctx)
    assert m["fence_breaches"] == 2
    assert m["fence_breach_max_m"] == pytest.approx(0.3)
    assert m["fence_breach_first"] == {"t_s": pytest.approx(1.3), "kind": "ceiling"}
    assert m["max_altitude_m"] == pytest.approx(2.3)
    assert m["max_altitude_error_m"] == pytest.approx(1.3)
    checks = check_expectations([], m)
    assert [(c.metric, c.requirement, c.passed) for c in checks] == [
        ("fence_breaches", FENCE_RULE, False)]
    # a scenario that expects the breach says so, and then its expectation decides
    expected = check_expectations([Expectation("fence_breaches", "bound", (1, None))], m)
    assert [(c.metric, c.passed) for c in expected] == [("fence_breaches", True)]
    # no fence: no breach metrics, no implicit check
    plain = compute_metrics(trace_of(alts, 3), RunContext(LINE, (), 0.3, None))
    assert plain["fence_breaches"] is None and check_expectations([], plain) == []
