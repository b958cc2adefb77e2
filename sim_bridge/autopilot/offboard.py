"""Offboard mode: the setpoint stream and PX4's entry rule.

Offboard is entered only after setpoints arrived at >= OFFBOARD_MIN_RATE_HZ for more than
OFFBOARD_MIN_STREAM_S (PX4 user guide, Offboard mode) and, for position/velocity setpoints,
with a valid estimate. Stream times are ``now_s`` (the link clock, see ``Autopilot``).
"""

from __future__ import annotations

from contract.modes import FlightMode
from contract.setpoints import PositionSetpoint, Setpoint, VelocitySetpoint
from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome

# PX4 offboard entry rule: a stream of >= 2 Hz for more than one second.
OFFBOARD_MIN_RATE_HZ = 2.0
OFFBOARD_MIN_STREAM_S = 1.0


class Offboard:
    """The offboard setpoint stream, mixed into ``Autopilot`` (its mode machine is the host).

    Uses from the host: ``core``, ``_mode``, ``_armed``, ``_deny``, ``_enter``, ``_start_task``.
    """

    def _init_offboard(self) -> None:
        self._sp_last_s: float | None = None
        self._sp_stream_start_s: float | None = None
        self._sp_last: Setpoint | None = None
        self.setpoints_received = 0

    @property
    def last_offboard_setpoint(self) -> Setpoint | None:
        """The last offboard setpoint received (whatever the mode)."""
        return self._sp_last

    def offboard_setpoint(self, now_s: float, sp: Setpoint) -> None:
        """One offboard setpoint arrived; it drives the vehicle while the mode is OFFBOARD."""
        if self._sp_last_s is None or now_s - self._sp_last_s > 1.0 / OFFBOARD_MIN_RATE_HZ:
            self._sp_stream_start_s = now_s
        self._sp_last_s = now_s
        self._sp_last = sp
        self.setpoints_received += 1
        if self._mode is FlightMode.OFFBOARD and self._armed:
            self.core.set_setpoint(sp)

    def _offboard_stream_ok(self, now_s: float) -> bool:
        if self._sp_last_s is None or self._sp_stream_start_s is None:
            return False
        fresh = now_s - self._sp_last_s <= 1.0 / OFFBOARD_MIN_RATE_HZ
        return fresh and (self._sp_last_s - self._sp_stream_start_s) >= OFFBOARD_MIN_STREAM_S

    def _enter_offboard(self, now_s: float) -> CommandOutcome:
        if not self._offboard_stream_ok(now_s):
            if self._sp_last_s is None:
                why = "no setpoints received"
            elif now_s - self._sp_last_s > 1.0 / OFFBOARD_MIN_RATE_HZ:
                why = f"last setpoint {now_s - self._sp_last_s:.1f} s ago"
            else:
                streamed = self._sp_last_s - self._sp_stream_start_s
                why = f"setpoints streaming for only {streamed:.1f} s"
            return self._deny(
                f"Offboard denied: needs setpoints at >= {OFFBOARD_MIN_RATE_HZ:g} Hz for "
                f"{OFFBOARD_MIN_STREAM_S:g} s ({why})"
            )
        sp = self._sp_last
        needs_position = isinstance(sp, VelocitySetpoint | PositionSetpoint)
        if needs_position and not self.core.estimate_valid:
            return self._deny("Offboard denied: no valid position/velocity estimate")
        self._enter(FlightMode.OFFBOARD)
        if self._armed and sp is not None:
            self._start_task(None)
            self.core.set_setpoint(sp)
        return ACCEPTED
