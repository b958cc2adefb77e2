"""PX4-like multicopter land detector and the landed-disarm timer (COM_DISARM_LAND).

What `SimCore` asks at every outer-loop tick, kept apart from the physics step. PX4's
`MulticopterLandDetector`, reduced to what the simulator can tell: armed and flying, the
vehicle counts as landed once it has touched the ground, moved slower than LNDMC_Z_VEL_MAX
vertically and LNDMC_XY_VEL_MAX horizontally, with low thrust (below MPC_THR_MIN +
LAND_LOW_THRUST_FRACTION of the way to the hover thrust) or the rotors idle, for
LNDMC_TRIG_TIME; it takes off as soon as no contact touches the ground. Disarmed (or killed),
landed simply means on the ground and (truly) nearly still. Times in seconds of simulated
time; velocities NED [m/s]. Pure: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# PX4 land detector: "low thrust" is below thr_min + this fraction of (hover - thr_min).
LAND_LOW_THRUST_FRACTION = 0.3
# disarmed: "still" is every truth velocity component below this [m/s]
_STILL_M_S = 0.5


@dataclass
class LandDetector:
    """Landed state, since when, and whether this flight has left the ground.

    z_vel_max_m_s / xy_vel_max_m_s / trig_time_s: LNDMC_Z_VEL_MAX, LNDMC_XY_VEL_MAX,
    LNDMC_TRIG_TIME. The state starts landed (on the ground at t = 0, not yet flown)."""

    z_vel_max_m_s: float
    xy_vel_max_m_s: float
    trig_time_s: float
    landed: bool = True
    landed_since_s: float | None = 0.0
    has_flown: bool = False
    timer_s: float = 0.0

    def on_arm(self, t_s: float) -> None:
        """Arming starts a new flight: "has flown" is forgotten and a vehicle on the ground
        counts as landed from now (PX4's commander restarts its landed-disarm timer)."""
        self.has_flown = False
        if self.landed:
            self.landed_since_s = t_s

    def update(self, t_s: float, dt_s: float, armed: bool, killed: bool, on_ground: bool,
               truth_vel: tuple[float, float, float], est_vel: tuple[float, float, float],
               thrust_norm_sp: float, hover_thrust: float, thr_min: float,
               rotors_idle: bool) -> str | None:
        """One outer-loop tick. Returns "landed" or "takeoff" when this flight lands or
        leaves the ground (an event to report), else None."""
        if not armed or killed:
            new_landed = on_ground and max(abs(v) for v in truth_vel) < _STILL_M_S
            return self._set(new_landed, t_s, armed) if new_landed != self.landed else None
        if self.landed:
            return None if on_ground else self._set(False, t_s, armed)
        if not on_ground:
            self.timer_s = 0.0
            return None
        low_thrust = thrust_norm_sp <= thr_min + LAND_LOW_THRUST_FRACTION * (hover_thrust
                                                                             - thr_min)
        v = est_vel
        slow = abs(v[2]) <= self.z_vel_max_m_s and math.hypot(v[0], v[1]) <= self.xy_vel_max_m_s
        if slow and (low_thrust or rotors_idle):
            self.timer_s += dt_s
            if self.timer_s >= self.trig_time_s:
                return self._set(True, t_s, armed)
        else:
            self.timer_s = 0.0
        return None

    def disarm_due(self, t_s: float, delay_s: float) -> bool:
        """COM_DISARM_LAND: landed for `delay_s` (> 0) after this flight left the ground."""
        return (delay_s > 0.0 and self.landed and self.has_flown
                and self.landed_since_s is not None and t_s - self.landed_since_s >= delay_s)

    def _set(self, landed: bool, t_s: float, armed: bool) -> str | None:
        self.landed = landed
        self.timer_s = 0.0
        if landed:
            self.landed_since_s = t_s
            return "landed" if self.has_flown else None
        self.landed_since_s = None
        if armed:
            self.has_flown = True
            return "takeoff"
        return None
