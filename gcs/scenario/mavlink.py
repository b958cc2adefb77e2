"""A scenario flown over MAVLink: MAVSDK + the mission runner against ``python -m sim_bridge``.

The simulator runs as a child process (``gcs.sim_launcher``) on free loopback UDP ports with
the scenario's world (written to a file) and seed, in real time. The runner flies it through
MavsdkVehicle; the scenario's timeline runs on the simulator's own clock (ODOMETRY
time_usec, see ``MavsdkVehicle.vehicle_time_s``), so world events and scheduled commands
line up as they do in-process. Ground truth comes from HIL_STATE_QUATERNION; collisions and
estimator resets from the simulator's STATUSTEXT; the wind (not reported over MAVLink) is
replayed from the same world and seed for the figures.
"""

from __future__ import annotations

import logging
from typing import Any

from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock
from gcs.scenario.model import Scenario
from gcs.scenario.runner_flight import ProgressFn, ScenarioRunError, fly_with_runner
from gcs.scenario.sim_adapter import WorldWind
from gcs.scenario.trace import Trace, TraceBuilder
from gcs.sim_launcher import SimLaunchError, SimProcess

log = logging.getLogger(__name__)

COLLISION_PREFIX = "Collision with "
RESET_PREFIX = "Estimator reset"


class MavlinkHooks:
    """TransportHooks over a MavsdkVehicle talking to the simulator."""

    def __init__(self, vehicle: MavsdkVehicle, wind: WorldWind):
        self.vehicle = vehicle
        self.wind = wind
        self._seen: set[tuple[float, str]] = set()

    def vehicle_time_s(self) -> float | None:
        return self.vehicle.vehicle_time_s()

    def wind_ned_m_s(self, t_s: float) -> Any:
        return self.wind.at(t_s)

    def poll_events(self, builder: TraceBuilder, t_s: float) -> None:
        snap = self.vehicle.snapshot()
        for msg in snap.status_texts:
            key = (msg.t_s, msg.text)
            if key in self._seen:
                continue
            self._seen.add(key)
            if msg.text.startswith(COLLISION_PREFIX):
                builder.event(t_s, "collision", msg.text[len(COLLISION_PREFIX):],
                              snap.truth_pos_ned_m)
            elif msg.text.startswith(RESET_PREFIX):
                builder.event(t_s, "estimate_reset", msg.text, snap.truth_pos_ned_m)

    def stop_requested(self) -> bool:
        return False


async def fly_mavlink(scenario: Scenario, controller: str, seed: int,
                      progress: ProgressFn | None = None) -> Trace:
    """Fly ``scenario`` with ``controller`` over MAVLink against a fresh simulator process."""
    bridge = SimProcess(world=scenario.world_raw, seed=seed, vehicle=scenario.vehicle)
    try:
        url = await bridge.start_async()
    except SimLaunchError as exc:
        bridge.cleanup()
        raise ScenarioRunError(f"the simulator did not start: {exc}") from exc
    vehicle = MavsdkVehicle(url, clock=RealClock(), telemetry_rate_hz=50.0)
    hooks = MavlinkHooks(vehicle, WorldWind(scenario.world, seed))
    try:
        trace = await fly_with_runner(scenario, controller, vehicle, hooks, progress=progress)
    except ScenarioRunError as exc:
        if not bridge.alive():
            raise ScenarioRunError(f"{exc}; the simulator exited early:\n"
                                   f"{bridge.log_text()[-3000:]}") from exc
        raise
    finally:
        try:
            await vehicle.close()
        finally:
            bridge.cleanup()
    return trace
