"""Telemetry fan-out and link state rules (no network, no clock: synthetic times)."""

from __future__ import annotations

import asyncio
import json

from contract.telemetry import VehicleSnapshot
from gcs.web.flight import LINK_LOST_AFTER_S, FlightService
from gcs.web.telemetry import Subscriber, TelemetryHub


def _feed(sub: Subscriber, hub_hz: float, seconds: float, jitter_s: float = 0.0) -> int:
    """Offer frames at hub_hz for `seconds` (late by up to jitter_s, alternating), draining
    the queue like a fast client."""
    taken = 0
    for k in range(int(seconds * hub_hz)):
        late = jitter_s * ((k + 2) % 3) / 2  # the first frame is the latest
        sub.offer(1000.0 + k / hub_hz + late, f"frame {k}", 1.0 / hub_hz)
        if not sub.queue.empty():
            sub.queue.get_nowait()
            taken += 1
    return taken


def test_subscriber_takes_its_own_rate_from_a_faster_hub():
    assert _feed(Subscriber(hz=10.0), hub_hz=50.0, seconds=10.0) == 100
    assert _feed(Subscriber(hz=50.0), hub_hz=50.0, seconds=10.0) == 500
    assert _feed(Subscriber(hz=20.0), hub_hz=50.0, seconds=10.0) in (200, 201)


def test_scheduling_jitter_does_not_cost_frames():
    # The hub wakes up late by 0..4 ms; a 10 Hz client of a 10 Hz hub still gets every frame.
    assert _feed(Subscriber(hz=10.0), hub_hz=10.0, seconds=10.0, jitter_s=0.004) == 100
    assert _feed(Subscriber(hz=10.0), hub_hz=50.0, seconds=10.0, jitter_s=0.004) == 100


def test_a_slow_client_keeps_only_the_newest_frame():
    sub = Subscriber(hz=50.0)
    for k in range(30):
        sub.offer(k / 50.0, f"frame {k}")
    assert sub.queue.qsize() == 1
    assert sub.queue.get_nowait() == "frame 29"
    assert sub.dropped == 29


def test_hub_builds_each_frame_once_for_all_clients():
    calls = []

    def build():
        calls.append(1)
        return {"type": "telemetry", "n": len(calls)}

    async def run():
        hub = TelemetryHub(build)
        subs = [hub.subscribe(50.0) for _ in range(20)]
        texts = [await asyncio.wait_for(s.queue.get(), 2.0) for s in subs]
        await hub.stop()
        return hub, texts

    hub, texts = asyncio.run(run())
    # The first frame is built once and the same text goes to all twenty clients.
    assert len({json.loads(t)["n"] for t in texts}) == 1
    assert hub.frames_built == len(calls)
    assert hub.subscribers == 0


def test_link_state_follows_qgroundcontrols_3_5_second_rule():
    svc = FlightService(connect_url="udpin://127.0.0.1:1")
    assert svc.link_state(None) == ("none", None)
    svc.vehicle = object()  # type: ignore[assignment]  (only its presence matters here)
    assert svc.link_state(None) == ("connecting", None)
    svc.connected_once = True
    fresh = VehicleSnapshot(t_s=100.0, connected=True, mode_t_s=99.2)
    state, age = svc.link_state(fresh)
    assert state == "ok" and abs(age - 0.8) < 1e-9
    just_ok = VehicleSnapshot(t_s=100.0, connected=True, mode_t_s=100.0 - LINK_LOST_AFTER_S)
    assert svc.link_state(just_ok)[0] == "ok"
    stale = VehicleSnapshot(t_s=100.0, connected=True, mode_t_s=96.4)
    assert svc.link_state(stale) == ("lost", stale.t_s - stale.mode_t_s)
    never = VehicleSnapshot(t_s=100.0, connected=False, mode_t_s=None)
    assert svc.link_state(never) == ("connecting", None)
