"""Issue 15, the event loop is never blocked by input: `gcs serve --sim` (real uvicorn,
simulator child, MAVSDK) flies a mission, then flies it again while three threads send every
hostile request class of bench.abuse_bench (50 MB bodies with and without the token, a 553 km
and a 100 km line to /mission/start while flying, 1e12 turns, 10 MB names, NaN / "1.0" /
true / 1e308 numbers, malformed .plan shapes, 1e18 m previews, ...).

Asserted: every hostile request answered 4xx (0 x 5xx); two missions back to back through
the web API (the second start is a 200 and completes, or a 409 carrying the vehicle's
reason); the abused flight completes and its guidance tick interval p99 stays under
ABUSED_P99_BOUND_S. Before: one 553 km start blocked the loop 5.15 s and the running flight
failed over to Hold ("missed its deadline by 0.52 s"). Measured on this 2-core machine with
three other sessions (load ~6-9): quiet p99 27-28 ms, abused p99 48 ms without and 80 ms with
the 50 MB uploads; the watchdog fires at 20 ms + 500 ms. The bound 0.15 s is a third of the
watchdog margin and ~2x the worst measured.
"""

from __future__ import annotations

import pytest

from bench.abuse_bench import flights

pytestmark = [pytest.mark.mavlink, pytest.mark.realtime]  # a tick-interval p99 bound

ABUSED_P99_BOUND_S = 0.15


def test_hostile_requests_are_4xx_while_two_flights_in_a_row_keep_their_period():
    out = flights(seconds=6.0, threads=3)
    assert out["requests_tried"] >= 21
    assert out["answered_5xx"] == 0, out["per_class"]
    assert out["answered_4xx"] + out["connection_closed"] == out["requests_tried"]
    assert out["quiet"]["outcome"] == "completed", out["quiet"]
    start = out["second_start"]
    if start["status"] == 409:  # the simulator undid the re-arm: the vehicle's reason shown
        assert start["body"]["detail"]["reason"], start
        return
    assert start["status"] == 200, start
    abused = out["abused"]
    assert abused["outcome"] == "completed", abused
    assert abused["tick_interval_p99_s"] < ABUSED_P99_BOUND_S, (out["quiet"], abused)
