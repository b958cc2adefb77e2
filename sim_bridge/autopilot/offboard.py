"""Offboard mode: the setpoint stream and PX4's entry rule.

PX4 (commander ``offboardCheck.cpp``) makes Offboard available while the last setpoint is
younger than COM_OF_LOSS_T seconds and, for position/velocity setpoints, the estimate is
valid: one fresh setpoint is enough, there is no minimum streaming time. Stream times are
``now_s`` (the link clock, see ``Autopilot``).
"""

from __future__ import annotations

from contract.modes import FlightMode
from contract.setpoints import PositionSetpoint, Setpoint, VelocitySetpoint
from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome


class Offboard:
    """The offboard setpoint stream, mixed into ``Autopilot`` (its mode machine is the host).

    Uses from the host: ``core``, ``_mode``, ``_armed``, ``_deny``, ``_enter``, ``_start_task``.
    """

    def _init_offboard(self) -> None:
        self._sp_last_s: float | None = None
        self._sp_last: Setpoint | None = None
        self.setpoints_received = 0

    @property
    def last_offboard_setpoint(self) -> Setpoint | None:
        """The last offboard setpoint received (whatever the mode)."""
        return self._sp_last

    def offboard_setpoint(self, now_s: float, sp: Setpoint) -> None:
        """One offboard setpoint arrived; it drives the vehicle while the mode is OFFBOARD."""
        self._sp_last_s = now_s
        self._sp_last = sp
        self.setpoints_received += 1
        if self._mode is FlightMode.OFFBOARD and self._armed:
            self.core.set_setpoint(sp)

    def _offboard_stream_ok(self, now_s: float) -> bool:
        """PX4's ``data_is_recent``: the last setpoint is younger than COM_OF_LOSS_T s."""
        if self._sp_last_s is None:
            return False
        return now_s < self._sp_last_s + self._param("COM_OF_LOSS_T")

    def _enter_offboard(self, now_s: float) -> CommandOutcome:
        if not self._offboard_stream_ok(now_s):
            if self._sp_last_s is None:
                why = "no setpoints received"
            else:
                why = f"last setpoint {now_s - self._sp_last_s:.1f} s ago"
            return self._deny(
                f"Offboard denied: no setpoint within COM_OF_LOSS_T "
                f"{self._param('COM_OF_LOSS_T'):g} s ({why})"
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
