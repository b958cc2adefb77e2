"""The two thesis safety scenarios over MAVLink, in real time: real MAVSDK + the mission runner
against `python -m sim_bridge --world ...` child processes on free loopback ports.

Each test flies path following (velocity) and trajectory tracking side by side (two
simulator processes, one MAVSDK instance each), so a ~40 s flight proves both halves of the
claim over the real link. The expectations are the scenario file's, as in-process.
"""

from __future__ import annotations

import asyncio

import pytest

from gcs.scenario.loader import load_scenario, resolve
from gcs.scenario.mavlink import fly_mavlink
from gcs.scenario.run import evaluate

pytestmark = [pytest.mark.mavlink, pytest.mark.slow, pytest.mark.realtime]  # 1x, 50 Hz


def fly_both(name: str):
    sc = load_scenario(resolve(name)[0])

    async def both():
        return await asyncio.gather(fly_mavlink(sc, "velocity", sc.seed),
                                    fly_mavlink(sc, "trajectory", sc.seed))

    traces = asyncio.run(both())
    return sc, [evaluate(sc, c, "mavlink", sc.seed, t)
                for c, t in zip(("velocity", "trajectory"), traces, strict=True)]


def _explain(r) -> str:
    return "; ".join(f"{c.requirement}: {c.value}" for c in r.checks) + \
        f" (ended by {r.metrics.get('ended_by')})"


@pytest.mark.timeout(240)
def test_wind_gust_circle_over_mavlink() -> None:
    sc, (pf, tt) = fly_both("wind-gust-circle")
    assert pf.passed, _explain(pf)
    assert tt.passed, _explain(tt)
    assert pf.metrics["collision"] is False and pf.metrics["max_deviation_m"] > 1.0
    assert pf.metrics["reconverge_s"] is not None
    assert tt.metrics["collision"] is True
    assert tt.metrics["collision_events"][0]["detail"] == "pillar"
    # the run used the simulator's clock: released at start_s, wind from the same world
    assert abs(pf.metrics["released_s"] - sc.start_s) < 0.2
    assert max(abs(w[1]) for w in pf.trace.wind_ned_m_s) == pytest.approx(4.95)


@pytest.mark.timeout(240)
def test_perceptual_aliasing_corridor_over_mavlink() -> None:
    sc, (pf, tt) = fly_both("perceptual-aliasing-corridor")
    assert pf.passed, _explain(pf)
    assert tt.passed, _explain(tt)
    assert pf.metrics["estimate_resets"] >= 1 and pf.metrics["reacquisitions"] >= 1
    assert pf.metrics["completed"] is True
    # ground truth over MAVLink is in the local frame even though home was set on a wrong
    # estimate: the run ends at corridor 2's east end, where it really is
    assert abs(pf.metrics["final_position_ned_m"][0]) < 0.25
    assert tt.metrics["collision_events"][0]["detail"] == "shelves-2-3"
