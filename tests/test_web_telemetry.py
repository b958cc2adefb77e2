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


# --- instruments and controls (issue 16) ---------------------------------------------------

def _instrument_snapshot(**kw) -> VehicleSnapshot:
    import math

    from contract.telemetry import GpsStatus, Health, RadioStatus

    half = math.radians(10.0) / 2  # 10 deg roll about body x
    base = dict(
        t_s=100.0, connected=True, pos_ned_m=(3.0, 4.0, -2.5), vel_ned_m_s=(0.3, 0.4, -0.5),
        pos_t_s=99.99, yaw_rad=0.5, q_wxyz=(math.cos(half), math.sin(half), 0.0, 0.0),
        health=Health(True, True, True, True, True), heartbeat_t_s=99.5, mode_t_s=99.5,
        gps=GpsStatus(3, 12, 0.8, 1.2), gps_t_s=99.8,
        radio=RadioStatus(rssi=180, remrssi=170, noise=40, remnoise=45, rxerrors=2, fixed=1),
        radio_t_s=99.0, origin_lla=(47.397742, 8.545594, 488.0),
    )
    base.update(kw)
    return VehicleSnapshot(**base)


def test_instruments_from_a_snapshot():
    import math

    from gcs.web.instruments import vehicle_part

    part = vehicle_part(_instrument_snapshot(), flight_time_s=12.34)
    ins = part["instruments"]
    assert ins["roll_rad"] == round(math.radians(10.0), 4) and ins["pitch_rad"] == 0.0
    assert ins["alt_m"] == 2.5 and ins["climb_m_s"] == 0.5
    assert ins["ground_speed_m_s"] == 0.5
    assert ins["course_rad"] == round(math.atan2(0.4, 0.3), 4)
    # home is the local origin: 5 m away, bearing from the vehicle back to it
    assert ins["home_distance_m"] == 5.0
    assert ins["home_bearing_rad"] == round(math.atan2(-4.0, -3.0) % (2 * math.pi), 4)
    assert ins["gps"] == {"fix_type": 3, "fix": "3D", "satellites": 12, "hdop": 0.8,
                          "vdop": 1.2, "age_s": 0.2}
    assert ins["radio"]["rssi"] == 180 and ins["radio"]["age_s"] == 1.0
    assert ins["flight_time_s"] == 12.3
    assert part["origin"] == {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0}
    json.dumps(part, allow_nan=False)
    bare = vehicle_part(VehicleSnapshot(t_s=1.0))["instruments"]
    assert bare["roll_rad"] is None and bare["radio"] is None and bare["gps"]["fix"] == "no GPS"


def test_gps_and_radio_parts_follow_mavlink_field_meanings():
    from gcs.offboard.snapshot_parts import gps_from_fields, radio_from_fields

    g = gps_from_fields({"fix_type": 3, "satellites_visible": 12, "eph": 80, "epv": 65535})
    assert (g.fix_type, g.satellites, g.hdop, g.vdop) == (3, 12, 0.8, None)
    assert gps_from_fields({"fix_type": 1, "satellites_visible": 255}).satellites is None
    r = radio_from_fields({"rssi": 200, "remrssi": 190, "noise": 50, "remnoise": 55,
                           "rxerrors": 3, "fixed": 4, "txbuf": 90})
    assert (r.rssi, r.remnoise, r.rxerrors, r.fixed, r.txbuf) == (200, 55, 3, 4, 90)


def test_flight_timer_runs_while_armed_and_keeps_the_last_flight():
    from gcs.web.instruments import FlightTimer

    timer = FlightTimer()
    assert timer.update(10.0, False) == 0.0
    assert timer.update(11.0, True) == 0.0
    assert timer.update(41.5, True) == 30.5
    assert timer.update(42.0, False) == 30.5  # landed: the flight's time stays shown
    assert timer.update(50.0, True) == 0.0  # armed again: a new flight


def _frame_parts(armed=False, landed="ON_GROUND", active=False, phase="idle", paused=False,
                 armable=True, link="ok", home=True):
    link_part = {"state": link}
    vehicle = {"armed": armed, "landed_state": landed,
               "health": {"armable": armable, "home_position_ok": home}}
    guidance = {"active": active, "state": phase, "paused": paused}
    return link_part, vehicle, guidance


def test_controls_follow_the_vehicle_state():
    from gcs.web.controls import COMMANDS, controls

    def enabled(**kw):
        c = controls(*_frame_parts(**kw))
        assert set(c) == set(COMMANDS)
        return {k for k, v in c.items() if v["enabled"]}

    # On the ground, disarmed, armable: arm or start a mission, nothing else.
    assert enabled() == {"arm", "mission/start"}
    # Armed on the ground: take off, start, hold/kill; no second arm, no land.
    assert enabled(armed=True) == {"takeoff", "mission/start", "hold", "kill"}
    # Flying a mission: live controls, hold/land/RTL/kill; no arm, take-off or start.
    assert enabled(armed=True, landed="IN_AIR", active=True, phase="follow") == {
        "mission/pause", "mission/reverse", "mission/speed", "hold", "land", "rtl", "kill"}
    assert "mission/resume" in enabled(armed=True, landed="IN_AIR", active=True,
                                       phase="follow", paused=True)
    # Not armable: the reason is the pre-flight checks.
    c = controls(*_frame_parts(armable=False))
    assert not c["arm"]["enabled"] and "pre-flight" in c["arm"]["reason"]
    assert c["takeoff"]["reason"] == "arm first: take-off needs armed motors"
    # Link lost: nothing, with the reason.
    lost = controls(*_frame_parts(armed=True, landed="IN_AIR", link="lost"))
    assert not any(v["enabled"] for v in lost.values())
    assert all("link lost" in v["reason"] for v in lost.values())
    assert not controls(*_frame_parts(armed=True, landed="IN_AIR", home=False))["rtl"]["enabled"]


def test_the_frame_carries_controls_and_instruments():
    svc = FlightService(connect_url="udpin://127.0.0.1:1")

    class Fake:
        def snapshot(self):
            return _instrument_snapshot()

    svc.vehicle = Fake()  # type: ignore[assignment]
    svc.connected_once = True
    frame = svc.telemetry()
    assert frame["controls"]["arm"] == {"enabled": True, "reason": None}
    assert frame["vehicle"]["instruments"]["gps"]["satellites"] == 12
    assert frame["guidance"]["state"] == "idle"
    json.dumps(frame, allow_nan=False)
