"""Arming: pre-arm checks, arm/disarm/kill, and the land detector's auto-disarm (PX4 commander).

Arming is denied with every failing reason (no valid estimate, unhealthy sensors unless
COM_ARM_WO_GPS allows a GPS-only fault, not on ground, battery below BAT_CRIT_THR, a mode that
cannot be armed in); force (PX4's 21196) skips the checks. Landed for COM_DISARM_LAND s after
a flight disarms; no takeoff within COM_DISARM_PRFLT s of arming disarms. Outside the geofence
(GF_ACTION not None) arming is denied with PX4's geofence texts (``fence_rally``). Times here are
simulation seconds (``core.t_s``).
"""

from __future__ import annotations

from contract.modes import FlightMode
from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome, Severity
from sim_bridge.control import flight_tasks

_STICK_MODES = frozenset({FlightMode.MANUAL, FlightMode.ALTCTL, FlightMode.POSCTL,
                          FlightMode.ACRO, FlightMode.STABILIZED})


class Arming:
    """Arming state and rules, mixed into ``Autopilot`` (its mode machine is the host).

    Uses from the host: ``core``, ``_mode``, ``_run``, ``_task``, ``_mission``, ``_param``,
    ``_say``, ``_deny``, ``_enter``, ``_set_home``, ``_clear_control``, ``_mission_begin``,
    ``_mission_reached``, ``_offboard_stream_ok``; it owns ``_armed`` and the landing timers.
    """

    def _init_arming(self) -> None:
        self._armed = bool(self.core.armed)
        self._armed_at_s: float | None = None
        self._has_flown = False
        self._landed_since_s: float | None = None
        self._was_landed = True

    @property
    def armed(self) -> bool:
        """Motors armed."""
        return self._armed

    def prearm_failures(self) -> list[str]:
        """Reasons arming would be denied now (empty when armable)."""
        reasons = []
        core = self.core
        if not core.estimate_valid:
            reasons.append("no valid position estimate")
        bad = sorted(name for name, ok in core.sensors_healthy.items() if not ok)
        if bad:
            gps_only = bad == ["gps"]
            if not (gps_only and int(self._param("COM_ARM_WO_GPS")) == 2):
                reasons.append("sensors unhealthy: " + ", ".join(bad))
        if not core.on_ground:
            reasons.append("vehicle not on ground")
        remaining = getattr(core.battery, "remaining", None)
        if remaining is not None and remaining < self._param("BAT_CRIT_THR"):
            reasons.append(f"battery {100 * remaining:.0f} % below critical threshold")
        if self._mode in (FlightMode.LAND, FlightMode.RTL):
            reasons.append(f"mode {self._mode.name} is not armable")
        if self._mode in _STICK_MODES and not self._manual_control_ok():
            reasons.append(f"mode {self._mode.name} needs manual control input")
        if self._mode in _STICK_MODES - {FlightMode.POSCTL}:
            reasons.append(f"mode {self._mode.name} is not simulated")
        if self._mode is FlightMode.ORBIT:
            reasons.append("mode ORBIT is not armable")
        if self._mode is FlightMode.MISSION and not self._mission:
            reasons.append("mission mode without a mission")
        elif self._mode is FlightMode.MISSION and not self.mission_valid:
            reasons.append(f"mission not valid ({self._mission_problem})")
        reasons.extend(self._geofence_prearm_failures())  # PX4 geofenceCheck.cpp
        return reasons

    @property
    def armable(self) -> bool:
        """Pre-arm checks pass (MAV_SYS_STATUS_PREARM_CHECK healthy)."""
        return not self.prearm_failures()

    def arm(self, now_s: float, force: bool = False) -> CommandOutcome:
        """Arm after pre-arm checks (skipped with force, PX4's 21196 magic)."""
        if self._armed:
            return ACCEPTED
        if not force:
            failures = self.prearm_failures()
            if self._mode is FlightMode.OFFBOARD and not self._offboard_stream_ok(now_s):
                failures.append("offboard mode without a setpoint stream")
            if failures:
                return self._deny("Arming denied: " + "; ".join(failures))
        self.core.arm()
        self._armed = True
        self._armed_at_s = self.core.t_s
        self._has_flown = False
        self._landed_since_s = None
        self._set_home(self.core.estimate.pos_ned_m)
        self._say(Severity.INFO, "Armed by external command")
        if self._mode is FlightMode.MISSION:
            self._mission_begin()
        elif self._mode is FlightMode.TAKEOFF:
            # PX4 (UserModeIntention isTakeOffIntended): arming in Takeoff takes off
            self.takeoff(now_s)
        elif self._mode is FlightMode.POSCTL:
            self._enter_stick_mode(now_s, FlightMode.POSCTL)
        return ACCEPTED

    def disarm(self, now_s: float, force: bool = False) -> CommandOutcome:
        """Disarm; in the air only with force (which cuts the motors, like PX4's kill)."""
        if not self._armed:
            return ACCEPTED
        if not force and not self.core.landed:
            return self._deny("Disarming denied: not landed")
        self._do_disarm("Disarmed by external command" if not force else "Kill: motors stopped")
        return ACCEPTED

    def kill(self, now_s: float) -> CommandOutcome:
        """Stop the motors now, in the air or not."""
        return self.disarm(now_s, force=True)

    def _update_landing(self, t: float, landed: bool) -> None:
        if not landed:
            if self._was_landed:
                self._say(Severity.INFO, "Takeoff detected")
            self._has_flown = True
            self._landed_since_s = None
            self._was_landed = False
            return
        if not self._was_landed:
            self._say(Severity.INFO, "Landing detected")
            self._was_landed = True
        if self._landed_since_s is None:
            self._landed_since_s = t
        landing_mode = self._mode is FlightMode.LAND or (
            self._mode is FlightMode.MISSION and self._run.phase == "land"
        ) or self._mode is FlightMode.RTL
        if self._has_flown or landing_mode:
            delay = self._param("COM_DISARM_LAND")
            if delay > 0 and t - self._landed_since_s >= delay:
                self._do_disarm("Disarmed after landing")
        else:
            delay = self._param("COM_DISARM_PRFLT")
            if (
                delay > 0
                and self._armed_at_s is not None
                and t - self._armed_at_s >= delay
                and self._mode is not FlightMode.OFFBOARD
                and not (self._mode is FlightMode.MISSION and self._run.phase == "takeoff")
                and not isinstance(self._task, flight_tasks.Takeoff)
            ):
                self._do_disarm("Disarmed: no takeoff after arming")

    def _do_disarm(self, text: str) -> None:
        self.core.disarm()
        self._armed = False
        self._say(Severity.INFO, text)
        self._after_disarm()

    def _after_disarm(self) -> None:
        self._clear_control()
        self._armed_at_s = None
        self._landed_since_s = None
        self._was_landed = True
        if self._mode is FlightMode.MISSION and self._run.phase == "land":
            self._mission_reached(self._run.current)
            self._run.current = len(self._mission)
            self._run.phase = "done"
        if self._mode in (FlightMode.LAND, FlightMode.RTL, FlightMode.TAKEOFF):
            self._enter(FlightMode.HOLD)
        self._failsafe_reason = None
