"""The Vehicle protocol the mission runner flies, its clock and its errors.

Everything here is plain data and typing: no MAVSDK, no simulator. Two implementations exist:
``gcs.offboard.mavsdk_vehicle.MavsdkVehicle`` (a real or simulated autopilot over MAVLink) and
``gcs.offboard.sim_vehicle.SimVehicle`` (the simulator in-process, lockstep clock).

Frames and units: local NED metres and m/s relative to the autopilot's local origin; yaw in
radians, 0 = north, clockwise positive. Times are seconds on the vehicle's ``clock``.

Setpoints (``contract.setpoints``), flight modes (``contract.modes``) and the telemetry snapshot
(``contract.telemetry``) are the shared contract with the aircraft side.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

from contract.setpoints import Setpoint
from contract.telemetry import VehicleSnapshot


# ---------------------------------------------------------------------------------------------
# Errors
# ---------------------------------------------------------------------------------------------
class VehicleError(Exception):
    """A vehicle command or link failed; ``action`` names what was attempted."""

    def __init__(self, action: str, reason: str):
        super().__init__(f"{action}: {reason}")
        self.action = action
        self.reason = reason


class VehicleConnectError(VehicleError):
    """Nothing answered at the connection URL within the timeout, or the URL is invalid."""


# ---------------------------------------------------------------------------------------------
# Clock
# ---------------------------------------------------------------------------------------------
@runtime_checkable
class Clock(Protocol):
    """The time base a runner flies on: real time (MAVLink) or simulated time (lockstep)."""

    def now(self) -> float:
        """Current time [s] (monotonic; origin arbitrary)."""
        ...

    async def sleep(self, dt_s: float) -> None:
        """Let ``dt_s`` seconds of this clock's time pass."""
        ...

    async def sleep_until(self, t_s: float) -> None:
        """Sleep until ``now() >= t_s`` (returns at once if already past)."""
        ...

    def start_monitor(self, period_s: float, check: Callable[[float], None]) -> Callable[[], None]:
        """Call ``check(now)`` every ``period_s`` independently of the event loop's tasks
        (a thread in real time, a step hook in simulation). Returns a function that stops it.
        """
        ...


# ---------------------------------------------------------------------------------------------
# Vehicle protocol
# ---------------------------------------------------------------------------------------------
@runtime_checkable
class Vehicle(Protocol):
    """What the mission runner needs from a vehicle. Commands raise VehicleError on failure,
    and at once (without sending) while the link is lost (``link_lost_refusal``).

    Constructors do no I/O; ``connect`` does. ``snapshot`` never blocks: it returns the latest
    state the vehicle has heard. ``emergency_hold`` is synchronous and safe to call from any
    thread (the guidance watchdog calls it when the event loop may be stuck).
    """

    @property
    def clock(self) -> Clock: ...

    @property
    def url(self) -> str: ...

    async def connect(self, timeout_s: float = 5.0) -> None:
        """Open the link and wait for the autopilot (VehicleConnectError after timeout_s)."""
        ...

    async def close(self) -> None:
        """Stop telemetry and release the link (idempotent)."""
        ...

    def snapshot(self) -> VehicleSnapshot:
        """The latest telemetry, stamped on ``clock``."""
        ...

    async def arm(self) -> None: ...

    async def disarm(self) -> None: ...

    async def takeoff(self, alt_m: float | None = None) -> None:
        """Command takeoff to ``alt_m`` above home [m] (None: the autopilot's default)."""
        ...

    async def land(self) -> None: ...

    async def hold(self) -> None: ...

    async def return_to_launch(self) -> None: ...

    async def start_offboard(self) -> None:
        """Switch to offboard; a setpoint must have been sent first."""
        ...

    async def stop_offboard(self) -> None:
        """Stop streaming setpoints and ask for Hold."""
        ...

    async def stop_streaming(self) -> None:
        """Stop sending setpoints (the link's own re-send included) and command nothing: the
        autopilot's offboard-loss failsafe (COM_OF_LOSS_T, then COM_OBL_RC_ACT) takes over.
        Local only, so it works while the link is down."""
        ...

    async def send_setpoint(self, sp: Setpoint) -> None:
        """Send one setpoint now (the link may repeat the latest one on its own)."""
        ...

    def emergency_hold(self) -> None:
        """Stop streaming and command Hold, from any thread, without the event loop."""
        ...
