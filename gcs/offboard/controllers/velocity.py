"""Velocity pass-through (pure): the field's velocity V goes to PX4's velocity controller.

Output: ``VelocitySetpoint(V [m/s NED], yaw [rad])``; no state. The speed is bounded by the
loop's guards, not here.
"""

from __future__ import annotations

import numpy as np

from contract.setpoints import Setpoint, VelocitySetpoint
from contract.telemetry import VehicleSnapshot
from gcs.offboard.controllers.base import (
    UNLIMITED,
    FollowsSequencer,
    GuidanceLike,
    OutputLimits,
    tuple3,
)


class VelocityController(FollowsSequencer):
    """Velocity pass-through: the commanded velocity as a VelocitySetpoint."""

    name = "velocity"
    kind = "velocity"
    in_process_only = False

    def reset(self) -> None:
        """Stateless: nothing to forget."""
        return None

    def start(self, t_s: float, snap: VehicleSnapshot) -> None:
        """Stateless: nothing to start."""
        return None

    def control(
        self,
        t_s: float,
        snap: VehicleSnapshot,
        guidance: GuidanceLike | None,
        vel_cmd_ned_m_s: np.ndarray,
        yaw_rad: float,
    ) -> Setpoint:
        """VelocitySetpoint(vel_cmd [m/s NED], yaw [rad])."""
        return VelocitySetpoint(tuple3(vel_cmd_ned_m_s), yaw_rad)

    def output_limits(self) -> OutputLimits:
        """A pass-through: the loop's guards bound the speed."""
        return UNLIMITED
