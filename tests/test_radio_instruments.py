"""The instruments' radio and GPS figures reach MavsdkVehicle's snapshot from a real link:
the MAVLink simulator behind the emulated SiK radio (5 % loss, 100 ms latency) and MAVSDK
on the radio's serial side. RADIO_STATUS comes from the radio's own system (sysid 51), which
MAVSDK lists apart from the autopilot (gcs.offboard.radio_status)."""

from __future__ import annotations

import asyncio
import subprocess
import sys

import pytest

from gcs.offboard.mavsdk_vehicle import MavsdkVehicle
from gcs.sim_launcher import free_udp_port
from sim_bridge.radio_link import RadioLinkConfig
from sim_bridge.radio_process import RadioEmulatorProcess

pytestmark = pytest.mark.mavlink


@pytest.fixture
def radio_link(tmp_path):
    """The simulator behind the emulated radio; yields the GCS side's serial device."""
    a, b = tmp_path / "ttyVehicle", tmp_path / "ttyGcs"
    emu = RadioEmulatorProcess(RadioLinkConfig(loss=0.05, latency_s=0.1, seed=5),
                               str(a), str(b)).start()
    sim = subprocess.Popen(
        [sys.executable, "-m", "sim_bridge", "--serial", f"{a}:57600", "--no-gcs-port",
         "--api-port", str(free_udp_port()), "--log-level", "WARNING"],
        stdout=subprocess.DEVNULL)
    try:
        yield str(b)
    finally:
        sim.terminate()
        try:
            sim.wait(timeout=10)
        except subprocess.TimeoutExpired:
            sim.kill()
        emu.stop()


async def test_radio_status_and_gps_reach_the_snapshot(radio_link: str):
    vehicle = MavsdkVehicle(f"serial://{radio_link}:57600", telemetry_rate_hz=None)
    try:
        await vehicle.connect(timeout_s=30.0)
        snap = vehicle.snapshot()
        for _ in range(150):  # the radio reports once a second; GPS_RAW_INT at 5 Hz
            snap = vehicle.snapshot()
            if snap.radio is not None and snap.gps_t_s is not None:
                break
            await asyncio.sleep(0.1)
        assert snap.radio is not None, "no RADIO_STATUS from the radio's system"
        # the emulator's SiK figures (sim_bridge.radio_link): 0..254 units, txbuf in %
        assert 0 < snap.radio.rssi < 255 and 0 < snap.radio.noise < 255
        assert 0 <= snap.radio.txbuf <= 100
        assert (snap.gps.fix_type, snap.gps.satellites, snap.gps.hdop) == (3, 12, 0.8)
        assert snap.origin_lla is not None
    finally:
        await vehicle.close()
