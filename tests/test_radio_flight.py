"""The example mission flown by the GCS runner over the emulated 57600 radio (real time, ~80 s).

line-hover-circle-hover-line at 0.5 m/s, 5 % random air-packet loss, 100 ms latency, the ground
velocity-field loop at 10 Hz, the link budget applied with SET_MESSAGE_INTERVAL. The simulator
runs `--serial` on side A, MavsdkVehicle `serial://` on side B.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from sim_bridge.radio_link import RadioLinkConfig
from sim_bridge.radio_process import RadioEmulatorProcess

pytestmark = [pytest.mark.mavlink, pytest.mark.slow, pytest.mark.realtime]  # bytes per wall second

_spec = importlib.util.spec_from_file_location(
    "radio_bench", Path(__file__).resolve().parents[1] / "bench" / "radio_bench.py"
)
radio_bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(radio_bench)

SHARE = 0.5
CAPACITY_B_S = 5760.0


def test_example_mission_over_a_lossy_radio_completes_on_the_path_within_the_budget():
    config = RadioLinkConfig(loss=0.05, latency_s=0.1, seed=1)
    with RadioEmulatorProcess(config, tap=radio_bench.ReceivedTap) as emu:
        r = radio_bench.mission_flight(
            emu, config, emu.tap, speed_m_s=0.5, rate_hz=10.0, share=SHARE
        )
        counters = emu.counters()
        hb_gap_s = emu.tap.max_heartbeat_gap_s("b")
    # on failure, say where the heartbeats stopped: in the radio (the ground radio handed the
    # ground none), before it (its overflow counters) or in the ground host (handed, not read)
    starved = (
        f" (the machine starved the radio emulator for up to {counters['max_loop_gap_s']:.2f} s;"
        f" the ground radio's longest gap between autopilot HEARTBEATs {hb_gap_s:.2f} s;"
        f" downlink {counters['a_to_b']}; ground port {counters['ports']['b']})"
    )
    assert r["outcome"] == "completed", f"{r['outcome']}: {r['reason']}{starved}; {r['events']}"
    # every planned stream rate is requested and acknowledged over the lossy radio (the plan
    # less RADIO_STATUS, which the radio injects, and HEARTBEAT, whose 1 Hz PX4 refuses to
    # change: 14 of the budget's 16 streams)
    assert r["intervals_requested"] >= 14
    assert r["intervals_accepted"] == r["intervals_requested"]
    assert r["truth_cross_track_rms_m"] < 0.20
    assert r["cross_track_rms_m"] < 0.20
    assert r["downlink_bytes_s"] <= SHARE * CAPACITY_B_S
    assert r["uplink_bytes_s"] <= SHARE * CAPACITY_B_S
    # the budget is what flows: 10 Hz local position, truth at 5 Hz, setpoints at MAVSDK's 20+
    assert r["downlink_by_message"]["LOCAL_POSITION_NED"] > 0.85 * 400
    assert r["uplink_by_message"]["SET_POSITION_TARGET_LOCAL_NED"] > 0.85 * 1300
