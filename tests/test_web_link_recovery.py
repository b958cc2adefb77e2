"""Issue 15: the web GCS recovers its link by itself. A link whose heartbeats stopped reaching
the GCS (the simulator was talking to whoever sent last; MAVSDK's state for it went stale)
stayed "lost" until a restart. Now, with no mission flying, FlightService reopens the link
after RECONNECT_AFTER_S and the state goes back to "ok" once real heartbeats arrive."""

from __future__ import annotations

import asyncio
import time

import gcs.web.flight as flight_mod
from contract.telemetry import VehicleSnapshot
from gcs.web.flight import FlightService


class _Clock:
    def now(self) -> float:
        return time.monotonic()

    async def sleep(self, dt_s: float) -> None:
        await asyncio.sleep(dt_s)


class StaleLinkVehicle:
    """Heartbeats every 0.1 s on a good link; `stale()` stops them reaching this link object
    until it is closed and opened again (as a stolen/stale MAVSDK link did)."""

    def __init__(self) -> None:
        self.clock = _Clock()
        self.url = "fake://"
        self.connects = 0
        self.healthy = True
        self.last_hb = time.monotonic()

    async def connect(self, timeout_s: float = 5.0) -> None:
        self.connects += 1
        self.healthy = True

    async def close(self) -> None:
        self.healthy = False

    def stale(self) -> None:
        self.healthy = False

    def snapshot(self) -> VehicleSnapshot:
        now = time.monotonic()
        if self.healthy and now - self.last_hb >= 0.1:
            self.last_hb = now
        return VehicleSnapshot(t_s=now, connected=True, heartbeat_t_s=self.last_hb)


async def test_a_stale_lost_link_is_reopened_and_shows_ok_again(monkeypatch):
    monkeypatch.setattr(flight_mod, "LINK_CHECK_S", 0.1)
    monkeypatch.setattr(flight_mod, "RECONNECT_AFTER_S", 1.0)
    monkeypatch.setattr(flight_mod, "LINK_LOST_AFTER_S", 0.5)
    vehicle = StaleLinkVehicle()
    flight = FlightService("fake://", vehicle_factory=lambda url: vehicle)
    await flight.start()
    try:
        await asyncio.sleep(0.3)
        assert flight.telemetry()["link"]["state"] == "ok"
        vehicle.stale()
        await asyncio.sleep(0.8)
        assert flight.telemetry()["link"]["state"] == "lost"
        states = []
        for _ in range(100):  # up to 5 s
            states.append(flight.telemetry()["link"]["state"])
            if states[-1] == "ok":
                break
            await asyncio.sleep(0.05)
        assert states[-1] == "ok", states
        assert flight.reconnects >= 1 and vehicle.connects >= 2
    finally:
        await flight.stop()
