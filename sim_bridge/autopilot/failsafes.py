"""Failsafes of the autopilot: offboard loss, data-link loss, position loss, geofence, battery.

PX4's rules and parameters: offboard setpoints older than COM_OF_LOSS_T run COM_OBL_RC_ACT; no
GCS heartbeat for COM_DL_LOSS_T runs NAV_DLL_ACT unless COM_DLL_EXCEPT excepts the mode; a
lost position estimate lands (modes that need it) or warns; the geofence (``fence_rally``:
GF_MAX_HOR_DIST / GF_MAX_VER_DIST and the uploaded areas) runs GF_ACTION; BAT_LOW/CRIT/EMERGEN_THR
run COM_LOW_BAT_ACT.
Each condition fires once until it clears. Link timers take ``now_s`` (see ``Autopilot``).
"""

from __future__ import annotations

from contract.modes import FlightMode
from contract.setpoints import PositionSetpoint, VelocitySetpoint
from sim_bridge.autopilot.outcomes import CommandResult, Severity

_OBL_ACTIONS = {0: "hold", 1: "hold", 2: "hold", 3: "rtl", 4: "land", 5: "hold",
                6: "terminate", 7: "disarm"}
_DLL_ACTIONS = {0: "none", 1: "hold", 2: "rtl", 3: "land", 5: "terminate", 6: "disarm"}
# COM_DLL_EXCEPT bits: 0 Mission, 1 Hold, 2 Offboard.
_DLL_EXCEPT_BITS = {FlightMode.MISSION: 1, FlightMode.HOLD: 2, FlightMode.OFFBOARD: 4}


class Failsafes:
    """Failsafe checks and actions, mixed into ``Autopilot`` (its mode machine is the host).

    Uses from the host: ``core``, ``_mode``, ``_armed``, ``_sp_last_s``, ``_sp_last``,
    ``_home_ned``, ``_param``, ``_say``, ``hold``/``rtl``/``land``, ``_do_disarm``, ``_enter``.
    """

    def _init_failsafes(self) -> None:
        # GCS link
        self._gcs_last_s: float | None = None
        self._gcs_lost = False
        # failsafes
        self._failsafe_reason: str | None = None
        self._battery_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency
        self._position_lost = False

    @property
    def in_failsafe(self) -> bool:
        """A failsafe action is in force (cleared by the next mode the user commands)."""
        return self._failsafe_reason is not None

    @property
    def failsafe_reason(self) -> str | None:
        """Why the active failsafe fired, or None."""
        return self._failsafe_reason

    @property
    def gcs_connected(self) -> bool:
        """A GCS heartbeat arrived within COM_DL_LOSS_T."""
        return self._gcs_last_s is not None and not self._gcs_lost

    # -- GCS link

    def gcs_heartbeat(self, now_s: float) -> None:
        """A heartbeat from a ground station arrived."""
        if self._gcs_lost:
            self._gcs_lost = False
            self._say(Severity.INFO, "Data link regained")
            if self._failsafe_reason == "datalink":
                self._failsafe_reason = None
        self._gcs_last_s = now_s

    def _check_failsafes(self, now_s: float) -> None:
        """All checks of an armed vehicle, in PX4's order of precedence here."""
        self._check_offboard_loss(now_s)
        self._check_gcs_link(now_s)
        self._check_position_loss()
        self._check_geofence()
        self._check_battery()

    def _failsafe(self, reason_key: str, action: str, text: str, announce: bool = True) -> None:
        """Run a failsafe action; ``reason_key`` names the condition for in_failsafe.

        announce=False: the caller has said it already (the geofence uses PX4's own words)."""
        if action == "none":
            return
        if action == "warn":
            if announce:
                self._say(Severity.WARNING, text)
            return
        if announce:
            self._say(Severity.CRITICAL, f"Failsafe: {text}, action {action}")
        if action == "hold":
            self.hold(0.0)
        elif action == "rtl":
            if self.rtl(0.0).result is not CommandResult.ACCEPTED:
                self.land(0.0)
        elif action == "land":
            self.land(0.0)
        elif action in ("terminate", "disarm"):
            text = "Flight terminated" if action == "terminate" else "Disarmed by failsafe"
            self._do_disarm(text)
            self._enter(FlightMode.HOLD)  # re-arming must not resume the failed mode
        self._failsafe_reason = reason_key

    def _check_offboard_loss(self, now_s: float) -> None:
        if self._mode is not FlightMode.OFFBOARD or self._sp_last_s is None:
            return
        timeout = self._param("COM_OF_LOSS_T")
        if now_s - self._sp_last_s > timeout:
            action = _OBL_ACTIONS.get(int(self._param("COM_OBL_RC_ACT")), "hold")
            self._failsafe("offboard", action, f"offboard setpoints lost for {timeout:g} s")

    def _check_gcs_link(self, now_s: float) -> None:
        if self._gcs_last_s is None or self._gcs_lost:
            return
        timeout = self._param("COM_DL_LOSS_T")
        if now_s - self._gcs_last_s <= timeout:
            return
        self._gcs_lost = True
        self._say(Severity.WARNING, f"Data link lost: no GCS heartbeat for {timeout:g} s")
        if not self._armed or self.core.landed:
            return
        excepted = int(self._param("COM_DLL_EXCEPT")) & _DLL_EXCEPT_BITS.get(self._mode, 0)
        if excepted:
            return
        action = _DLL_ACTIONS.get(int(self._param("NAV_DLL_ACT")), "none")
        self._failsafe("datalink", action, "GCS data link lost")

    def _check_position_loss(self) -> None:
        valid = bool(self.core.estimate_valid)
        if valid:
            self._position_lost = False
            return
        if self._position_lost or self.core.landed:
            return
        self._position_lost = True
        needs_position = self._mode in (
            FlightMode.HOLD, FlightMode.MISSION, FlightMode.RTL, FlightMode.TAKEOFF
        ) or (self._mode is FlightMode.OFFBOARD
              and isinstance(self._sp_last, VelocitySetpoint | PositionSetpoint))
        if needs_position:
            self._failsafe("position", "land", "position estimate lost")
        else:
            self._say(Severity.WARNING, "Position estimate lost")

    def _check_battery(self) -> None:
        remaining = getattr(self.core.battery, "remaining", None)
        if remaining is None:
            return
        level = 0
        if remaining < self._param("BAT_EMERGEN_THR"):
            level = 3
        elif remaining < self._param("BAT_CRIT_THR"):
            level = 2
        elif remaining < self._param("BAT_LOW_THR"):
            level = 1
        if level <= self._battery_level:
            return
        self._battery_level = level
        pct = f"{100 * remaining:.0f} %"
        act = int(self._param("COM_LOW_BAT_ACT"))
        if level == 1:
            self._say(Severity.WARNING, f"Low battery: {pct}")
        elif level == 2:
            action = {2: "land", 3: "rtl"}.get(act, "warn")
            self._failsafe("battery", action, f"critical battery {pct}")
        else:
            action = "land" if act in (2, 3) else "warn"
            if self._mode is not FlightMode.LAND:
                self._failsafe("battery", action, f"emergency battery {pct}")

