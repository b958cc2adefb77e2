"""MavsdkVehicle discovery: nothing answering fails within the timeout with a clear message."""

from __future__ import annotations

import time

import pytest

from gcs.offboard.mavsdk_vehicle import MavsdkVehicle
from gcs.offboard.vehicle import VehicleConnectError, VehicleError
from gcs.sim_launcher import free_udp_port

pytestmark = pytest.mark.mavlink




@pytest.mark.parametrize("scheme", ["udpin://127.0.0.1", "udpout://127.0.0.1"])
async def test_nothing_answers_fails_within_timeout_with_clear_message(scheme):
    url = f"{scheme}:{free_udp_port()}"
    vehicle = MavsdkVehicle(url)
    t0 = time.monotonic()
    with pytest.raises(VehicleConnectError) as err:
        await vehicle.connect(timeout_s=1.0)
    elapsed = time.monotonic() - t0
    assert str(err.value) == f"connect: no autopilot at {url}: nothing answered within 1 s"
    assert 0.9 <= elapsed < 3.0, f"gave up after {elapsed:.2f} s for a 1 s timeout"
    # Nothing was left connected: commands say so instead of hanging.
    with pytest.raises(VehicleError, match="not connected"):
        await vehicle.arm()
    assert vehicle.snapshot().connected is False


async def test_invalid_url_is_refused_at_once():
    vehicle = MavsdkVehicle("carrier-pigeon://loft")
    t0 = time.monotonic()
    with pytest.raises(VehicleConnectError, match="cannot open carrier-pigeon://loft"):
        await vehicle.connect(timeout_s=5.0)
    assert time.monotonic() - t0 < 2.0
