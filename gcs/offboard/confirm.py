"""Believe the vehicle, not the request: a command is done when telemetry shows it.

An accepted COMMAND_ACK only says the autopilot took the request; PX4 (or a simulator) can
still undo it a moment later (an arm undone right after a landing, a takeoff denied by a
failsafe). ``confirm`` waits until the snapshot shows the command's effect and keeps showing
it for ``hold_s``; otherwise it raises VehicleError with what telemetry showed and the
vehicle's own words (STATUSTEXT since the command). Time is the vehicle's clock [s].

The armed state and the flight mode ride on HEARTBEAT, which an autopilot sends at 1 Hz of
wall-clock time; a simulator run faster than real time (PX4 SITL's speed factor) sends
fewer per second of the vehicle's clock. So a verdict that telemetry did *not* show an
effect also waits until HEARTBEATS_TO_BELIEVE heartbeats have arrived since the command
(``heard_enough``): at 3x, CONFIRM_TIMEOUT_S alone is one heartbeat period, and a verdict
after a single heartbeat raced its delivery (a flight failed as "disarmed" while the vehicle
was taking off).
"""

from __future__ import annotations

from collections.abc import Callable

from contract.modes import FlightMode, LandedState
from contract.telemetry import VehicleSnapshot
from gcs.offboard.vehicle import Vehicle, VehicleError

POLL_S = 0.02  # one 50 Hz guidance tick
CONFIRM_TIMEOUT_S = 3.0
ARM_HOLD_S = 0.5
HEARTBEATS_TO_BELIEVE = 2
SILENT_LINK_FACTOR = 3.0  # with no heartbeats, the verdict comes at this x the timeout


def heard_enough(s: VehicleSnapshot, heartbeats_at_start: int, elapsed_s: float,
                 timeout_s: float) -> bool:
    """Telemetry has had its chance to show a command's effect: ``timeout_s`` [s, vehicle
    clock] has passed since the command and HEARTBEATS_TO_BELIEVE heartbeats arrived since
    (``heartbeats_at_start``: the snapshot's count when the command was sent), or
    SILENT_LINK_FACTOR x ``timeout_s`` passed whatever was heard."""
    if elapsed_s < timeout_s:
        return False
    return (s.heartbeats - heartbeats_at_start >= HEARTBEATS_TO_BELIEVE
            or elapsed_s >= SILENT_LINK_FACTOR * timeout_s)

Shows = Callable[[VehicleSnapshot], bool]


def armed(s: VehicleSnapshot) -> bool:
    """The vehicle reports armed."""
    return bool(s.armed)


def taking_off(s: VehicleSnapshot) -> bool:
    """Armed and in TAKEOFF mode or off the ground."""
    return bool(s.armed) and (s.flight_mode == FlightMode.TAKEOFF
                              or s.landed_state in (LandedState.TAKEOFF, LandedState.IN_AIR))


def in_mode(*modes: FlightMode) -> Shows:
    """The vehicle reports one of these flight modes (or, for LAND, is down and disarmed)."""

    def shows(s: VehicleSnapshot) -> bool:
        if s.flight_mode in modes:
            return True
        return FlightMode.LAND in modes and not s.armed
    return shows


def vehicle_says(vehicle: Vehicle, since_s: float) -> str:
    """' (vehicle says: ...)' from the status texts since since_s, or ''."""
    said = [m.text for m in vehicle.snapshot().status_texts if m.t_s >= since_s][-3:]
    return f" (vehicle says: {'; '.join(said)})" if said else ""


async def confirm(vehicle: Vehicle, action: str, shows: Shows, since_s: float,
                  what: str, timeout_s: float = CONFIRM_TIMEOUT_S, hold_s: float = 0.0
                  ) -> VehicleSnapshot:
    """The snapshot once ``shows`` has held for ``hold_s`` [s] (within ``timeout_s`` of now);
    VehicleError "<what> not shown ..." or "... undone ..." with the vehicle's words."""
    clock = vehicle.clock
    start = clock.now()
    heartbeats0 = vehicle.snapshot().heartbeats
    seen_at: float | None = None
    while True:
        s = vehicle.snapshot()
        now = clock.now()
        if shows(s):
            seen_at = now if seen_at is None else seen_at
            if now - seen_at >= hold_s:
                return s
        elif seen_at is not None:
            raise VehicleError(action, f"accepted, then undone by the vehicle: {what} for "
                                       f"only {now - seen_at:.2f} s"
                                       + vehicle_says(vehicle, since_s))
        if heard_enough(s, heartbeats0, now - start, timeout_s):
            raise VehicleError(action, f"accepted, but telemetry did not show {what} within "
                                       f"{now - start:.1f} s (armed={s.armed}, mode "
                                       f"{s.flight_mode.label}, {s.landed_state.label})"
                                       + vehicle_says(vehicle, since_s))
        await clock.sleep(POLL_S)
