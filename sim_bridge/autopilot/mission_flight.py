"""Mission flight: the uploaded items flown PX4-style, and the mission commands.

Straight legs between items flown with a moving position reference (speed from MPC_XY_CRUISE
or DO_CHANGE_SPEED, limited by MPC_Z_V_AUTO_UP/DN, braking at MPC_ACC_HOR to the turn-limited
pass speed), acceptance within NAV_ACC_RAD / NAV_MC_ALT_RAD, loiter and delay holds, takeoff,
land and RTL items. Positions are local NED [m] about the geodetic origin; AMSL frames use
the origin's altitude, relative ones home's.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from contract.geodetic import geodetic_to_ned
from contract.modes import FlightMode
from contract.setpoints import PositionSetpoint
from sim_bridge.autopilot.mission_items import (
    AMSL_FRAMES,
    DO_CHANGE_SPEED,
    NAV_COMMANDS,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
    MissionState,
    has_latlon,
    validate_mission,
)
from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome, Severity
from sim_bridge.control import flight_tasks


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None



@dataclass
class _Leg:
    """A straight leg between two NED points flown with a moving position reference."""

    start: np.ndarray
    end: np.ndarray
    end_speed_m_s: float
    yaw_rad: float | None
    s_ref_m: float = 0.0

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def direction(self) -> np.ndarray:
        n = self.length_m
        return (self.end - self.start) / n if n > 1e-9 else np.zeros(3)


@dataclass
class _MissionRun:
    """Progress through the uploaded items."""

    current: int = 0
    phase: str = "idle"  # idle | takeoff | leg | hold | land | done
    leg: _Leg | None = None
    hold_until_s: float | None = None
    hold_forever: bool = False
    speed_m_s: float | None = None
    started: bool = False
    reached: list[int] = field(default_factory=list)



class MissionFlight:
    """The mission room of ``Autopilot`` (mixed in; the mode machine is the host).

    Uses from the host: ``core``, ``origin``, ``_mode``, ``_armed``, ``_task``, ``_home_ned``,
    ``_param``, ``_say``, ``_deny``, ``_enter``, ``_start_task``, ``_hold_task``,
    ``_make_hold``, ``rtl``.
    """

    def _init_mission(self) -> None:
        self._mission: list[MissionItem] = []
        self._run = _MissionRun()
        self._reached_queue: deque[int] = deque(maxlen=256)
        self.mission_version = 0

    def start_mission(self, now_s: float, first_seq: int | None = None) -> CommandOutcome:
        """Switch to AUTO_MISSION (from ``first_seq`` if given); takes off first if landed."""
        if not self._mission:
            return self._deny("Mission denied: no mission uploaded")
        if not self.mission_valid:
            # PX4: the feasibility check failed, Mission mode cannot run
            return self._deny(f"Mission denied: {self._mission_problem}")
        if first_seq is not None:
            if not 0 <= first_seq < len(self._mission):
                return self._deny(f"Mission denied: item {first_seq} out of range")
            self._run.current = first_seq
            self._run.phase = "idle"
        if self._run.phase == "done":
            self._run = _MissionRun(speed_m_s=self._run.speed_m_s)
        self._enter(FlightMode.MISSION)
        if self._armed:
            self._mission_begin()
        return ACCEPTED

    def set_mission(self, items: list[MissionItem]) -> None:
        """Replace the mission (MissionUploadError if not flyable); progress restarts at item 0."""
        validate_mission(items)
        self._mission = list(items)
        self._run = _MissionRun()
        self.mission_version += 1
        self._check_mission_feasible()  # against the geofence (fence_rally)
        if self._mode is FlightMode.MISSION and self._armed and not self.core.landed:
            self._hold_task(None, None)
            self._enter(FlightMode.HOLD)
            self._say(Severity.WARNING, "Mission replaced in flight: holding")

    def clear_mission(self) -> None:
        """Remove the mission; a running mission stops and the vehicle holds."""
        self.set_mission([])

    @property
    def mission_items(self) -> list[MissionItem]:
        """The uploaded mission (a copy)."""
        return list(self._mission)

    def set_mission_current(self, seq: int) -> CommandOutcome:
        """Make item ``seq`` the next one to fly (MISSION_SET_CURRENT)."""
        if not 0 <= seq < len(self._mission):
            return self._deny(f"Set current denied: item {seq} out of range")
        self._run.current = seq
        self._run.phase = "idle"
        self._run.leg = None
        if self._mode is FlightMode.MISSION and self._armed:
            self._mission_begin()
        return ACCEPTED

    @property
    def mission_current(self) -> int:
        """Sequence number of the current mission item (MISSION_CURRENT.seq)."""
        if not self._mission:
            return 0
        return min(self._run.current, len(self._mission) - 1)

    @property
    def mission_state(self) -> MissionState:
        """MISSION_CURRENT.mission_state."""
        if not self._mission:
            return MissionState.NO_MISSION
        if self._run.phase == "done":
            return MissionState.COMPLETE
        if not self._run.started:
            return MissionState.NOT_STARTED
        if self._mode is FlightMode.MISSION:
            return MissionState.ACTIVE
        return MissionState.PAUSED

    def drain_reached(self) -> list[int]:
        """Return and forget the sequence numbers reached since the last call."""
        out = list(self._reached_queue)
        self._reached_queue.clear()
        return out

    def set_mission_speed(self, speed_m_s: float) -> CommandOutcome:
        """Horizontal speed for missions and repositioning (DO_CHANGE_SPEED); <= 0 resets."""
        if not math.isfinite(speed_m_s):
            return self._deny("Speed change denied: not finite")
        self._run.speed_m_s = speed_m_s if speed_m_s > 0 else None
        return ACCEPTED

    # -- mission flight

    def _mission_begin(self) -> None:
        """Start or resume flying the current item (vehicle armed, mode MISSION)."""
        run = self._run
        run.started = True
        if run.current >= len(self._mission):
            run.phase = "done"
            return
        run.phase = "idle"
        run.leg = None
        if self.core.landed and self._mission[run.current].command != NAV_TAKEOFF:
            alt = max(self._param("MIS_TAKEOFF_ALT"), self._first_nav_rel_alt())
            run.phase = "takeoff"
            self._start_task(flight_tasks.Takeoff(alt_m=alt))
            return
        self._start_item()

    def _first_nav_rel_alt(self) -> float:
        for item in self._mission[self._run.current:]:
            if item.command in NAV_COMMANDS and item.command not in (NAV_RETURN_TO_LAUNCH,
                                                                     NAV_DELAY):
                return -(self._item_ned(item)[2] - self._home_ned[2])
        return 0.0

    def _start_item(self) -> None:
        run = self._run
        while run.current < len(self._mission):
            item = self._mission[run.current]
            if item.command not in NAV_COMMANDS:
                speed = item.param2
                if item.command == DO_CHANGE_SPEED and math.isfinite(speed) and speed > 0:
                    run.speed_m_s = speed
                self._mission_reached(run.current)
                run.current += 1
                continue
            break
        if run.current >= len(self._mission):
            self._mission_finished()
            return
        item = self._mission[run.current]
        here = np.asarray(self.core.estimate.pos_ned_m, dtype=float)
        if item.command == NAV_RETURN_TO_LAUNCH:
            self._mission_reached(run.current)
            run.current = len(self._mission)
            run.phase = "done"
            self.rtl(0.0)
            return
        if item.command == NAV_DELAY:
            # wait where the last leg ended (PX4: delay until the next item)
            pos = here if run.leg is None else run.leg.end
            yaw = None if run.leg is None else run.leg.yaw_rad
            run.phase = "hold"
            run.hold_forever = False
            run.hold_until_s = self.core.t_s + max(0.0, item.param1)
            self._start_task(self._make_hold(tuple(float(v) for v in pos), yaw))
            return
        if item.command == NAV_TAKEOFF:
            target_alt = -(self._item_ned(item)[2] - self._home_ned[2])
            if self.core.landed:
                run.phase = "takeoff"
                self._start_task(flight_tasks.Takeoff(alt_m=target_alt))
                return
            target = here.copy()
            target[2] = self._item_ned(item)[2]
        elif item.command == NAV_LAND:
            target = here.copy()
            if has_latlon(item):
                target[:2] = self._item_ned(item)[:2]
        else:
            target = np.array(self._item_ned(item), dtype=float)
        start = here if run.leg is None else run.leg.end
        yaw = _finite_or_none(math.radians(item.param4)) if item.command in (
            NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM) else None
        horizontal = target[:2] - start[:2]
        if yaw is None and float(np.linalg.norm(horizontal)) > 1.0:
            yaw = math.atan2(horizontal[1], horizontal[0])
        run.leg = _Leg(start=np.array(start, float), end=target,
                       end_speed_m_s=self._leg_end_speed(run.current, target), yaw_rad=yaw)
        # start the reference at the vehicle's projection onto the leg
        d = run.leg.direction
        run.leg.s_ref_m = float(np.clip(np.dot(here - run.leg.start, d), 0.0, run.leg.length_m))
        run.phase = "leg"
        run.hold_until_s = None
        run.hold_forever = False
        self._start_task(None)

    def _leg_end_speed(self, seq: int, target: np.ndarray) -> float:
        """Speed to pass a waypoint with: 0 to stop, else limited by the turn angle."""
        item = self._mission[seq]
        if item.command != NAV_WAYPOINT or item.param1 > 0 or not item.autocontinue:
            return 0.0
        for nxt in self._mission[seq + 1:]:
            if nxt.command in NAV_COMMANDS:
                if nxt.command not in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM):
                    return 0.0
                run = self._run
                start = np.asarray(self.core.estimate.pos_ned_m) if run.leg is None else run.leg.end
                a = target - start
                b = np.asarray(self._item_ned(nxt)) - target
                na, nb = np.linalg.norm(a), np.linalg.norm(b)
                if na < 1e-6 or nb < 1e-6:
                    return 0.0
                cos_turn = float(np.dot(a, b) / (na * nb))
                return self._cruise_speed() * max(0.0, cos_turn) ** 2
        return 0.0

    def _mission_step(self, t: float, dt: float) -> None:
        run = self._run
        if run.phase == "takeoff":
            if self._task is not None and getattr(self._task, "done", False):
                if self._mission[run.current].command == NAV_TAKEOFF:
                    self._mission_reached(run.current)
                    run.current += 1
                self._start_item()
            return
        if run.phase == "leg":
            self._fly_leg(t, dt)
        elif (
            run.phase == "hold"
            and not run.hold_forever
            and run.hold_until_s is not None
            and t >= run.hold_until_s
        ):
            self._mission_advance()

    def _fly_leg(self, t: float, dt: float) -> None:
        run = self._run
        leg = run.leg
        item = self._mission[run.current]
        est = self.core.estimate
        pos = np.asarray(est.pos_ned_m, dtype=float)
        d = leg.direction
        length = leg.length_m
        cruise = self._cruise_speed()
        # speed limit along the leg from the horizontal and vertical auto limits
        horiz = math.hypot(d[0], d[1])
        limit = cruise / horiz if horiz > 1e-6 else math.inf
        if d[2] < -1e-6:
            limit = min(limit, self._param("MPC_Z_V_AUTO_UP") / -d[2])
        elif d[2] > 1e-6:
            limit = min(limit, self._param("MPC_Z_V_AUTO_DN") / d[2])
        if not math.isfinite(limit):
            limit = cruise
        acc = 0.5 * self._param("MPC_ACC_HOR")
        remaining = max(0.0, length - leg.s_ref_m)
        v = min(limit, math.sqrt(leg.end_speed_m_s ** 2 + 2.0 * acc * remaining))
        s_vehicle = float(np.dot(pos - leg.start, d))
        lead = max(1.0, v)
        leg.s_ref_m = min(length, leg.s_ref_m + v * dt, max(s_vehicle, 0.0) + lead)
        ref = leg.start + d * leg.s_ref_m
        vel_ff = d * v if leg.s_ref_m < length else d * leg.end_speed_m_s
        self.core.set_setpoint(
            PositionSetpoint(
                pos_ned_m=tuple(float(x) for x in ref),
                vel_ned_m_s=tuple(float(x) for x in vel_ff),
                yaw_rad=leg.yaw_rad,
            )
        )
        # acceptance
        err = leg.end - pos
        radius = item.param2 if (item.command == NAV_WAYPOINT and math.isfinite(item.param2)
                                 and item.param2 > 0) else self._param("NAV_ACC_RAD")
        if item.command in (NAV_LAND, NAV_TAKEOFF, NAV_LOITER_TIME, NAV_LOITER_UNLIM):
            radius = min(radius, 1.0)
        alt_ok = abs(err[2]) <= self._param("NAV_MC_ALT_RAD")
        if leg.s_ref_m >= length - 1e-6 and math.hypot(err[0], err[1]) <= radius and alt_ok:
            self._leg_reached(t)

    def _leg_reached(self, t: float) -> None:
        run = self._run
        item = self._mission[run.current]
        if item.command == NAV_LAND:
            run.phase = "land"
            self._start_task(flight_tasks.Land(position_ne_m=(float(run.leg.end[0]),
                                                              float(run.leg.end[1]))))
            return
        hold_s = item.param1 if item.command in (NAV_WAYPOINT, NAV_LOITER_TIME) else 0.0
        if item.command == NAV_LOITER_UNLIM or hold_s > 0 or not item.autocontinue:
            self._mission_reached(run.current)
            run.phase = "hold"
            run.hold_forever = item.command == NAV_LOITER_UNLIM or not item.autocontinue
            run.hold_until_s = t + max(0.0, hold_s)
            leg = run.leg
            self._start_task(self._make_hold(tuple(float(v) for v in leg.end), leg.yaw_rad))
            return
        self._mission_reached(run.current)
        run.current += 1
        self._start_item()

    def _mission_advance(self) -> None:
        run = self._run
        if self._mission[run.current].command == NAV_DELAY:
            self._mission_reached(run.current)
        run.current += 1
        self._start_item()

    def _mission_finished(self) -> None:
        run = self._run
        run.phase = "done"
        run.current = len(self._mission)
        self._say(Severity.INFO, "Mission finished")
        if self._armed and not self.core.landed:
            pos = None if run.leg is None else tuple(float(v) for v in run.leg.end)
            self._hold_task(pos, None if run.leg is None else run.leg.yaw_rad)
        run.leg = None

    def _mission_reached(self, seq: int) -> None:
        if seq not in self._run.reached:
            self._run.reached.append(seq)
        self._reached_queue.append(seq)

    # -- conversions and parameters

    def _item_ned(self, item: MissionItem) -> tuple[float, float, float]:
        """NED of a global mission item: AMSL frames use the origin, relative ones home."""
        if has_latlon(item):
            n, e, _ = geodetic_to_ned(self.origin, item.lat_deg, item.lon_deg, self.origin.alt_m)
        else:
            n, e = float(self._home_ned[0]), float(self._home_ned[1])
        if item.frame in AMSL_FRAMES:
            down = self.origin.alt_m - item.alt_m
        else:
            down = float(self._home_ned[2]) - item.alt_m
        return n, e, down

    def _cruise_speed(self) -> float:
        speed = self._run.speed_m_s
        if speed is None:
            speed = self._param("MPC_XY_CRUISE")
        return min(speed, self._param("MPC_XY_VEL_MAX"))

