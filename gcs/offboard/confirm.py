"""Believe the vehicle, not the request: a command is done when telemetry shows it.

An accepted COMMAND_ACK only says the autopilot took the request; PX4 (or a simulator) can
still undo it a moment later (an arm undone right after a landing, a takeoff denied by a
failsafe). ``confirm`` waits until the snapshot shows the command's effect and keeps showing
it for ``hold_s``; otherwise it raises VehicleError with what telemetry showed and the
vehicle's own words (STATUSTEXT since the command). Time is the vehicle's clock [s].
"""

from __future__ import annotations

from collections.abc import Callable

from contract.modes import FlightMode, LandedState
from contract.telemetry import VehicleSnapshot
from gcs.offboard.vehicle import Vehicle, VehicleError

POLL_S = 0.02  # one 50 Hz guidance tick
CONFIRM_TIMEOUT_S = 3.0
ARM_HOLD_S = 0.5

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
    deadline = clock.now() + timeout_s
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
        if now >= deadline:
            raise VehicleError(action, f"accepted, but telemetry did not show {what} within "
                                       f"{timeout_s:g} s (armed={s.armed}, mode "
                                       f"{s.flight_mode.label}, {s.landed_state.label})"
                                       + vehicle_says(vehicle, since_s))
        await clock.sleep(POLL_S)
