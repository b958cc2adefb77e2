"""The geofence and rally points of the autopilot: enforcement, feasibility, Return's target.

What PX4 (release/1.17) does with them, where a client sees it:

- Breach check (``navigator_main.cpp`` ``Navigator::geofence_breach_check``): every 200 ms
  (GEOFENCE_CHECK_INTERVAL_US) while GF_ACTION is not None, the vehicle's position (GF_SOURCE
  0: the estimate, 1: the GPS fix, here the true position) is tested against GF_MAX_HOR_DIST,
  GF_MAX_VER_DIST and the uploaded areas (``geofence``). GF_PREDICT (PX4 default 0,
  "experimental, known for causing flyaways") moves the test point ahead by the braking
  distance; only 0 is simulated. With GF_ACTION Hold the navigator repositions to the current
  position (the vehicle brakes and holds there, just past the fence).
- Reaction (commander ``failsafe/failsafe.cpp`` ``fromGfActParam``, ``checkStateAndMode``:
  ``geofence_breached`` cannot be deferred): 0 none, 1 warning, 2 Hold (PX4's default; the
  user may switch modes to escape), 3 Return, 4 terminate, 5 Land. STATUSTEXTs: the breach as
  ``geofenceCheck.cpp`` words it ("Geofence: approaching or outside geofence", "... exceeding
  maximum distance to Home", "... maximum altitude above Home"), then "Failsafe activated"
  (``framework.cpp`` notifyUser) unless the action is a warning. SYS_STATUS reports the
  geofence component unhealthy while breached (``geofence_breached``).
- Arming (``geofenceCheck.cpp``: an arming-check failure in every mode) is denied while the
  vehicle is outside the fence with GF_ACTION not None, so a takeoff outside is refused too.
- A reposition (DO_REPOSITION / goto) to a point outside the fence is ignored with "Reposition
  is outside geofence" when GF_ACTION is neither None nor Warning
  (``Navigator::geofence_allows_position``); the vehicle holds where it is.
- Mission feasibility (``mission_feasibility_checker.cpp`` ``checkMissionAgainstGeofence``):
  the upload is acknowledged (MAV_MISSION_ACCEPTED), but a mission with a position item that
  fails ``checkPointAgainstAllGeofences`` is not valid: "Geofence violation for waypoint N"
  (N counts items from 1) and Mission mode is refused. Re-checked when the fence changes.
- Rally points (type 2 uploads): Return's destination (``rtl_destination``), RTL_TYPE from
  the vehicle's parameters (PX4's default 0). "RTL: start return at A m (H m above
  destination)" on entry (``rtl_direct.cpp``), A AMSL.

Mixed into ``Autopilot``; uses from the host ``core``, ``origin``, ``_mode``, ``_armed``,
``_home_ned``, ``_mission``, ``_param``, ``_say``, ``_failsafe``, ``_item_ned``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from contract.geodetic import ned_to_geodetic
from sim_bridge.autopilot import geofence
from sim_bridge.autopilot.mission_items import MissionItem, has_latlon
from sim_bridge.autopilot.outcomes import Severity
from sim_bridge.autopilot.rtl_destination import RtlDestination, choose_destination

GEOFENCE_CHECK_INTERVAL_S = 0.2
"""PX4 navigator's GEOFENCE_CHECK_INTERVAL_US (200 ms), on the simulation clock."""
_GF_ACTIONS = {0: "none", 1: "warn", 2: "hold", 3: "rtl", 4: "terminate", 5: "land"}
_PX4_DEFAULTS = {"GF_SOURCE": 0.0, "GF_PREDICT": 0.0, "RTL_TYPE": 0.0}
"""PX4's defaults for parameters a vehicle's file may lack (geofence_params.c, rtl_params)."""
RALLY_POINT = 5100
_POSITION_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 31, 84, 85})
"""MAV_CMDs with a position (MissionBlock::item_contains_position): waypoint, loiters, land,
takeoff, loiter-to-alt, VTOL takeoff/land."""


class GeofenceRally:
    """Geofence areas, rally points and their checks, mixed into ``Autopilot``."""

    def _init_fence_rally(self) -> None:
        self._fence_areas: list[geofence.FenceArea] = []
        self._rally_items: list[MissionItem] = []
        self._geofence_breached = False
        self._gf_reacted = False
        self._gf_last_check_s: float | None = None
        self._mission_problem: str | None = None
        self._rtl_land_said = True

    # -- state

    @property
    def geofence_breached(self) -> bool:
        """The last geofence check found a breach (SYS_STATUS geofence health)."""
        return self._geofence_breached

    @property
    def geofence_areas(self) -> list[geofence.FenceArea]:
        """The uploaded areas in force (the ones PX4 kept)."""
        return list(self._fence_areas)

    @property
    def rally_points(self) -> list[MissionItem]:
        """The uploaded rally items."""
        return list(self._rally_items)

    @property
    def mission_valid(self) -> bool:
        """The mission passed the geofence feasibility check."""
        return self._mission_problem is None

    def _opt_param(self, name: str) -> float:
        """A parameter the vehicle's file may lack: PX4's default then."""
        if name in self.params:
            return float(self.params.get(name))
        return _PX4_DEFAULTS[name]

    # -- uploads

    def set_geofence(self, items: Sequence[MissionItem]) -> None:
        """A fence upload (type 1; empty clears): keep the areas PX4 keeps, re-check the mission."""
        areas = geofence.parse_fence(items)
        action = int(self._param("GF_ACTION"))
        flying = self._armed and not self.core.landed and action != 0
        kept, texts = geofence.accept_areas(areas, self._home_geo(),
                                            self._vehicle_geo() if flying else None)
        for text in texts:
            self._say(Severity.CRITICAL, text)
        self._fence_areas = kept
        self._check_mission_feasible()

    def set_rally_points(self, items: Sequence[MissionItem]) -> None:
        """A rally upload (type 2; empty clears). Items without a usable position are not
        destinations (rtl.cpp ``extractValidSafePointPosition``: finite, not 0/0)."""
        self._rally_items = [it for it in items
                             if int(it.command) == RALLY_POINT and has_latlon(it)]

    # -- positions

    def _home_geo(self) -> geofence.Geo:
        return ned_to_geodetic(self.origin, *(float(v) for v in self._home_ned))

    def _vehicle_geo(self) -> geofence.Geo:
        state = self.core.truth if int(self._opt_param("GF_SOURCE")) == 1 else self.core.estimate
        return ned_to_geodetic(self.origin, *(float(v) for v in state.pos_ned_m))

    def _fence_breach(self, point: geofence.Geo) -> geofence.Breach:
        return geofence.check_point(self._fence_areas, point, self._home_geo(),
                                    self._param("GF_MAX_HOR_DIST"),
                                    self._param("GF_MAX_VER_DIST"))

    # -- checks

    def _check_geofence(self, armed: bool = True) -> None:
        """The periodic breach check and, armed, GF_ACTION's reaction (once per breach).

        PX4's navigator checks whether armed or not (the flag feeds SYS_STATUS and the arming
        check); the failsafe acts only on an armed vehicle."""
        action = _GF_ACTIONS.get(int(self._param("GF_ACTION")), "warn")
        t = self.core.t_s
        if action == "none":
            self._geofence_breached = self._gf_reacted = False
            return
        if self._gf_last_check_s is not None and 0.0 <= t - self._gf_last_check_s < (
                GEOFENCE_CHECK_INTERVAL_S):
            return
        self._gf_last_check_s = t
        breach = self._fence_breach(self._vehicle_geo())
        self._geofence_breached = breach.any
        if not self._geofence_breached or not armed:
            self._gf_reacted = False
            return
        if self._gf_reacted:
            return  # reported once per breach; the user may escape by a mode change
        self._gf_reacted = True
        for text in breach.texts():
            self._say(Severity.CRITICAL, text)
        if action != "warn":
            self._say(Severity.CRITICAL, "Failsafe activated")
        self._failsafe("geofence", action, "geofence breached", announce=False)

    def _geofence_prearm_failures(self) -> list[str]:
        """Arming-check failures of the geofence (vehicle outside it, GF_ACTION not None)."""
        if int(self._param("GF_ACTION")) == 0:
            return []
        return self._fence_breach(self._vehicle_geo()).texts()

    def _reposition_allowed(self, target_ned: Sequence[float]) -> bool:
        """A goto to ``target_ned`` is inside the fence (or GF_ACTION None/Warning)."""
        if int(self._param("GF_ACTION")) in (0, 1):
            return True
        point = ned_to_geodetic(self.origin, *(float(v) for v in target_ned))
        return not self._fence_breach(point).any

    def _check_mission_feasible(self) -> None:
        """PX4's mission check against the fence; says the first violation."""
        self._mission_problem = None
        for index, item in enumerate(self._mission):
            if int(item.command) not in _POSITION_COMMANDS or not has_latlon(item):
                continue
            point = ned_to_geodetic(self.origin, *self._item_ned(item))
            if self._fence_breach(point).any:
                self._mission_problem = f"Geofence violation for waypoint {index + 1}"
                self._say(Severity.CRITICAL, self._mission_problem)
                return

    # -- Return

    def _rtl_destination(self) -> RtlDestination:
        """Home or the rally point PX4 would return to from here."""
        here = tuple(float(v) for v in self.core.estimate.pos_ned_m)
        rally = [self._item_ned(it) for it in self._rally_items]
        home = tuple(float(v) for v in self._home_ned)
        return choose_destination(here, home, rally, int(self._opt_param("RTL_TYPE")))

    def _announce_return(self, dest: RtlDestination) -> None:
        """PX4's "RTL: start return at A m (H m above destination)" (A AMSL; ``rtl_direct.cpp``
        on_activation)."""
        here_alt = self.origin.alt_m - float(self.core.estimate.pos_ned_m[2])
        dest_alt = self.origin.alt_m - dest.ned[2]
        ret_alt = max(here_alt, dest_alt + self._param("RTL_RETURN_ALT"))
        # PX4 rounds both up (ceilf); the round() drops float noise below a millimetre
        self._say(Severity.INFO, f"RTL: start return at {math.ceil(round(ret_alt, 3)):d} m "
                                 f"({math.ceil(round(ret_alt - dest_alt, 3)):d} m above "
                                 "destination)")
