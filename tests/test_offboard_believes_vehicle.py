"""Issue 15, the GCS believes the vehicle: an arm the vehicle accepts and then undoes (the
simulator did so right after a landing) ends the flight at once with the vehicle's state and
words, instead of waiting out the 60 s take-off timeout; the web's arm answers 409 with it.
In-process SimVehicle (lockstep clock) behind a wrapper whose arm is undone at once."""

from __future__ import annotations

import asyncio

from gcs.mission.model import Mission
from gcs.offboard.runner import MissionRunner, RunnerConfig
from gcs.offboard.sim_vehicle import SimVehicle
from gcs.web.flight import CommandRefused, FlightService


class UndoesArm:
    """A SimVehicle whose autopilot disarms right after every accepted arm (``arm``), or
    right after the take-off was accepted too (``after_takeoff``: the case of the issue,
    where nothing the GCS sent was refused)."""

    def __init__(self, inner: SimVehicle, after_takeoff: bool = False) -> None:
        self._inner = inner
        self._after_takeoff = after_takeoff

    def __getattr__(self, name):
        return getattr(self._inner, name)

    async def arm(self) -> None:
        await self._inner.arm()
        if not self._after_takeoff:
            await self._inner.disarm()

    async def takeoff(self, alt_m=None) -> None:
        await self._inner.takeoff(alt_m)
        if self._after_takeoff:
            await self._inner.disarm()


def _mission() -> Mission:
    return Mission.model_validate({"name": "m", "defaults": {"speed": 0.5}, "segments": [
        {"type": "line", "start": [0, 0, -2], "end": [3, 0, -2]}]})


async def test_an_undone_arm_fails_the_flight_at_once_with_the_reason():
    inner = SimVehicle(seed=2)
    runner = MissionRunner(UndoesArm(inner, after_takeoff=True), _mission(), RunnerConfig())
    try:
        t0 = inner.clock.now()
        summary = await runner.run()
        took = inner.clock.now() - t0
    finally:
        await inner.close()
    assert summary.outcome == "failed", summary.reason
    assert "telemetry shows the vehicle disarmed" in summary.reason
    assert took < 15.0  # preflight + 3 s confirmation, not the 60 s take-off timeout


async def test_the_web_arm_is_a_409_when_the_vehicle_undoes_it():
    inner = SimVehicle(seed=2)
    flight = FlightService("sim://inprocess", vehicle_factory=lambda url: UndoesArm(inner))
    await flight.start()
    for _ in range(10):
        await asyncio.sleep(0)
    try:
        try:
            await flight.arm()
            raise AssertionError("arm reported done")
        except CommandRefused as e:
            assert e.status_code == 409
            assert e.reason.startswith("accepted, but telemetry did not show armed") or \
                e.reason.startswith("accepted, then undone"), e.reason
    finally:
        await flight.stop()


def test_no_verdict_before_two_heartbeats_since_the_command():
    """At 3x real time the 3 s confirmation is one heartbeat period (HEARTBEAT is 1 Hz of wall
    clock): the verdict "not shown" waits for two heartbeats after the command, or for three
    times the timeout on a silent link (a MAVLink flight failed as disarmed while taking off)."""
    from contract.telemetry import VehicleSnapshot
    from gcs.offboard.confirm import heard_enough

    def snap(heartbeats: int) -> VehicleSnapshot:
        return VehicleSnapshot(t_s=0.0, heartbeats=heartbeats)

    assert not heard_enough(snap(12), 10, 2.9, 3.0)  # heard plenty, too early
    assert not heard_enough(snap(11), 10, 3.1, 3.0)  # one heartbeat: its armed report may lag
    assert heard_enough(snap(12), 10, 3.1, 3.0)
    assert not heard_enough(snap(10), 10, 8.9, 3.0)  # silent link ...
    assert heard_enough(snap(10), 10, 9.0, 3.0)  # ... until 3 x the timeout
