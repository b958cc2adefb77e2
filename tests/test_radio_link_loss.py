"""Link loss and line noise over the emulated 57600 radio: real MAVSDK against
`python -m sim_bridge --serial` (real time, about 40 s per flight).

A 5 s "link down" window mid-mission: the simulated PX4 runs its own failsafe from
firmware_params/custom_hexa.params (COM_OF_LOSS_T, then COM_OBL_RC_ACT), the GCS reports the
link lost within 4 s by autopilot heartbeats alone (the ground radio keeps injecting
RADIO_STATUS meanwhile), sends nothing while it is down (no command queued, no setpoint
streamed), and once the link is back the operator resumes (the mission completes) or lands
(the vehicle lands and disarms); the flights are bench/link_loss_bench.py's. Then garbage and
truncated frames on both serial lines: neither MAVSDK nor the simulator stops.
"""

from __future__ import annotations

import asyncio
import importlib.util
import random
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from bench.radio_kit import SerialSimulator
from contract.setpoints import VelocitySetpoint
from contract.telemetry import LINK_LOST_AFTER_S
from gcs.offboard.mavsdk_vehicle import MavsdkVehicle
from sim_bridge.radio import RadioEmulator
from sim_bridge.radio_link import RadioLinkConfig

pytestmark = [pytest.mark.mavlink, pytest.mark.slow, pytest.mark.realtime]  # wall-clock failsafes

_spec = importlib.util.spec_from_file_location(
    "link_loss_bench", Path(__file__).resolve().parents[1] / "bench" / "link_loss_bench.py"
)
link_loss_bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(link_loss_bench)

OUTAGE_S = 5.0
# PX4's COM_OBL_RC_ACT: 0 Position, 1 Altitude, 2 Manual (no RC here: hold), 3 RTL, 4 Land,
# 5 Hold, 6 Terminate, 7 Disarm
OBL_MODE = {0: "HOLD", 1: "HOLD", 2: "HOLD", 3: "RETURN_TO_LAUNCH", 4: "LAND", 5: "HOLD"}




@pytest.fixture
def radio(tmp_path):
    """(emulator, ground device) with the simulator on the vehicle side."""
    link_a, link_b = tmp_path / "ttyVehicle", tmp_path / "ttyGcs"
    config = RadioLinkConfig(loss=0.05, latency_s=0.1, seed=11)
    emu = RadioEmulator(config, str(link_a), str(link_b)).start()
    try:
        with SerialSimulator(str(link_a)):
            yield emu, str(link_b)
    finally:
        emu.stop()


def _check_the_outage(r: dict) -> None:
    fs = r["failsafe_params"]
    assert fs["COM_OF_LOSS_T"] < 1.0 and fs["COM_DL_LOSS_T"] > OUTAGE_S  # offboard loss acts
    after = r["seconds_after_link_down"]
    # streaming stopped once the position was 1 s old (COM_OF_LOSS_T had fired by then)
    assert 0.9 < after["suspended"] < 2.0
    # the GCS calls the link lost by autopilot heartbeats within 4 s (3.5 s after the last
    # one, which came up to ~1 s before the outage, 2 s if the radio lost one), while the
    # ground radio kept injecting RADIO_STATUS (sysid 51) that did not count
    for key in ("snapshot_lost", "runner_lost"):
        assert after[key] <= 4.0, (key, after)
    # ... at its 3.5 s threshold: the check before the one that declared it saw a younger
    # heartbeat (structure, not a wall-clock margin: a stalled check declares late, not wrongly)
    before = r["heartbeat_age_at_the_check_before_s"]
    for who, age in r["heartbeat_age_when_declared_lost_s"].items():
        assert before[who] is not None and before[who] < 3.5 <= age, (who, before[who], age)
    assert r["radio_status_frames_until_declared_lost"] >= 2
    # the vehicle's failsafe engaged as configured: it reports the COM_OBL_RC_ACT mode and
    # held where the link went (flying on at 0.5 m/s for 5 s would be 2.5 m further)
    expected = OBL_MODE[int(fs["COM_OBL_RC_ACT"])]
    assert r["mode_on_reconnection"] == expected
    assert f"link-restored: resumable (vehicle {expected}, armed, in air" in r["restored_message"]
    assert OUTAGE_S < after["restored"] < OUTAGE_S + 2.5
    assert r["truth_drift_across_outage_m"] < 1.0
    # commands issued while it was lost were refused at once, and never went out later
    assert "not queued" in r["while_lost"]["runner_land"]
    assert "link lost: no HEARTBEAT" in r["while_lost"]["vehicle_land"]
    assert r["while_lost"]["vehicle_land_s"] < 0.2
    assert r["flight_commands_received_while_lost"] == []
    # ... and streaming stayed stopped: no setpoint reached the vehicle once the link was back
    assert r["setpoints_received_after_the_outage_before_the_decision"] == 0


def test_outage_mid_mission_then_resume_completes_the_mission():
    r = link_loss_bench.outage_flight("resume", outage_s=OUTAGE_S)
    assert r["outcome"] == "completed", r
    _check_the_outage(r)
    assert len(r["resumed_events"]) == 1
    assert r["seconds_after_link_down"]["following_again"] < OUTAGE_S + 6.0
    assert r["landed"] and r["disarmed"]
    assert r["truth_cross_track_rms_m"] < 0.20


def test_outage_mid_mission_then_land_lands_and_disarms():
    r = link_loss_bench.outage_flight("land", outage_s=OUTAGE_S)
    assert r["outcome"] == "aborted" and "land after the link loss" in r["reason"], r
    _check_the_outage(r)
    assert r["landed"] and r["disarmed"]
    assert "following_again" not in r["seconds_after_link_down"]


async def _stream_setpoints(vehicle: MavsdkVehicle) -> None:
    while True:
        await vehicle.send_setpoint(VelocitySetpoint((0.0, 0.0, 0.0), 0.0))
        await asyncio.sleep(0.1)


async def _until_delivered(
    emu: RadioEmulator, direction: str, nbytes: int, timeout_s: float
):
    """Seconds until `nbytes` more crossed the radio in `direction` (timeout_s at most)."""
    start, t0 = emu.counters()[direction]["bytes_delivered"], time.monotonic()
    for _ in range(int(timeout_s / 0.05)):
        if emu.counters()[direction]["bytes_delivered"] - start >= nbytes:
            break
        await asyncio.sleep(0.05)
    return time.monotonic() - t0


def _noise(rng: random.Random) -> bytes:
    """Random bytes, a HEARTBEAT cut after 11 bytes, bogus MAVLink 2 / 1 headers."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    truncated = bytes(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav))[:11]
    return rng.randbytes(120) + b"\xfd\xff\x00\x00" + truncated + b"\xfe\x20" + rng.randbytes(40)


async def test_garbage_and_truncated_frames_on_both_lines_stop_neither_mavsdk_nor_the_simulator(
    radio,
):
    emu, path_ground = radio
    vehicle = MavsdkVehicle(f"serial://{path_ground}:57600", telemetry_rate_hz=10.0)
    await vehicle.connect(timeout_s=30)
    try:
        for _ in range(300):
            s = vehicle.snapshot()
            if s.health.armable and s.position_samples > 20:
                break
            await asyncio.sleep(0.1)
        # the uplink carries what a ground loop sends: 10 Hz setpoints (650 B/s)
        streamer = asyncio.create_task(_stream_setpoints(vehicle))
        # rates over 4 s windows: a 2 s window of a 5 Hz stream on a 5 % lossy link holds
        # about 10 samples, too few for a 0.8 ratio (a quiet run measured 5.5 Hz before,
        # 4.3 Hz after in 2 s / 2.5 s windows and failed it, where a 4 s window holds ~20)
        await asyncio.sleep(1.0)  # the setpoint stream's first datagrams are on their way
        baseline = vehicle.snapshot()
        await asyncio.sleep(4.0)
        before = vehicle.snapshot()
        rng = random.Random(3)
        injected = 0
        for _ in range(16):  # 4 s of noise, both directions, 4 bursts a second
            for side in ("a", "b"):
                junk = _noise(rng)
                emu.inject(side, junk)
                injected += len(junk)
            await asyncio.sleep(0.25)
        during = vehicle.snapshot()
        # a bogus header makes a MAVLink parser (pymavlink's, PX4's) swallow up to 280 bytes
        # after it: let that much reach the simulator, then everything must decode again
        flushed_s = await _until_delivered(emu, "b_to_a", 2 * 280, timeout_s=10.0)
        # the downlink's parser resynchronised by the flush (the last bogus header's 280 B
        # are through); a 4 s window holds three or four 1 Hz heartbeats, one may be lost (5 %)
        resynced = vehicle.snapshot()
        await asyncio.sleep(4.0)
        after = vehicle.snapshot()
        # the simulator still parses commands, and MAVSDK its acks and the new state
        await vehicle.arm()
        for _ in range(30):
            if vehicle.snapshot().armed:
                break
            await asyncio.sleep(0.1)
        armed = vehicle.snapshot().armed
        await vehicle.disarm()
        for _ in range(30):
            if not vehicle.snapshot().armed:
                break
            await asyncio.sleep(0.1)
        disarmed = not vehicle.snapshot().armed
        streamer.cancel()
        await vehicle.stop_streaming()
    finally:
        await vehicle.close()
    rate = lambda a, b: (b.position_samples - a.position_samples) / (b.t_s - a.t_s)  # noqa: E731
    print(
        f"positions {rate(baseline, before):.1f} Hz before, {rate(before, during):.1f} Hz in the "
        f"noise, {rate(resynced, after):.1f} Hz after; heartbeats in the noise "
        f"{during.heartbeats - before.heartbeats}; 560 B flushed to the simulator in "
        f"{flushed_s:.2f} s"
    )
    assert injected == 16 * 2 * 177
    assert flushed_s < 2.0  # the setpoint stream carries 650 B/s up
    # MAVSDK kept decoding through the noise and after it. The noise costs frames (each
    # bogus header swallows up to 280 B, ~0.1 s of downlink, so a 1 Hz heartbeat may miss the
    # whole 4 s and MAVSDK call the system lost meanwhile); positions still get through, and
    # afterwards heartbeats and the position rate are back
    assert after.heartbeats > resynced.heartbeats
    assert after.link_ok(LINK_LOST_AFTER_S)
    assert rate(baseline, before) > 1.0  # 10 Hz asked; the 5 Hz default if the request was lost
    assert rate(before, during) > 0.5
    assert rate(resynced, after) > 0.8 * rate(baseline, before)
    assert armed and disarmed
    assert emu.error is None
