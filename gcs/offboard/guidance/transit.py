"""Transit to the path start (pure): a straight, constant-speed position reference.

The guidance loop flies it as a phase before path following (so the mode, stale and fence
guards cover it too). Local NED metres, m/s; times [s] on the caller's clock.
"""

from __future__ import annotations

import numpy as np

from contract.setpoints import PositionSetpoint
from gcs.offboard.controllers.base import tuple3, vec3


class Transit:
    """A straight, constant-speed position reference from ``start`` to ``goal`` [m NED].

    ``setpoint(t)`` gives the PositionSetpoint at clock time t [s] (with velocity feed-forward
    while moving); ``arrived(pos, vel)`` is True within ``tolerance_m`` and below
    ``settle_speed_m_s`` once the reference has reached the goal.
    """

    def __init__(
        self,
        start_ned_m: np.ndarray,
        goal_ned_m: np.ndarray,
        speed_m_s: float,
        t0_s: float,
        yaw_rad: float,
        tolerance_m: float = 0.15,
        settle_speed_m_s: float = 0.1,
    ):
        if not speed_m_s > 0.0:
            raise ValueError(f"transit speed must be > 0, got {speed_m_s}")
        self.start = vec3(start_ned_m)
        self.goal = vec3(goal_ned_m)
        self.speed_m_s = float(speed_m_s)
        self.t0_s = float(t0_s)
        self.yaw_rad = float(yaw_rad)
        self.tolerance_m = tolerance_m
        self.settle_speed_m_s = settle_speed_m_s
        d = self.goal - self.start
        self.length_m = float(np.linalg.norm(d))
        self.direction = d / self.length_m if self.length_m > 1e-9 else np.zeros(3)
        self.duration_s = self.length_m / self.speed_m_s

    def setpoint(self, t_s: float) -> PositionSetpoint:
        """The reference at clock time t_s."""
        s = min(max(t_s - self.t0_s, 0.0), self.duration_s)
        pos = self.start + self.direction * self.speed_m_s * s
        moving = s < self.duration_s
        vel = self.direction * self.speed_m_s if moving else np.zeros(3)
        return PositionSetpoint(tuple3(pos), tuple3(vel), None, self.yaw_rad)

    def arrived(self, t_s: float, pos_ned_m: np.ndarray, vel_ned_m_s: np.ndarray) -> bool:
        """True when the reference is at the goal and the vehicle has settled there."""
        if t_s - self.t0_s < self.duration_s:
            return False
        err = float(np.linalg.norm(vec3(pos_ned_m) - self.goal))
        return (
            err <= self.tolerance_m and float(np.linalg.norm(vel_ned_m_s)) <= self.settle_speed_m_s
        )
