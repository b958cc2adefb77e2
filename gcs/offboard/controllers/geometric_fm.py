"""Geometric controller, thrust + moment (pure): thesis eq. 3.5 -> (f, M) for the mixer.

The thesis's own architecture (Fig. 3.1): ``ThrustMomentSetpoint(thrust [N along body -z],
moment [N m body FRD])`` straight into the hexa mixer (eq. 3.4). Only the in-process
simulator takes it (PX4 over MAVLink has no such offboard input), so ``in_process_only``.
The step (guards on V, field-rate and drag feed-forward, eq. 3.5) is
gcs.offboard.controllers.geometric_core.GeometricStep, shared with ``attitude_rate``.
"""

from __future__ import annotations

import math

import numpy as np

from contract.setpoints import ThrustMomentSetpoint
from contract.telemetry import VehicleSnapshot
from gcs.offboard.controllers.base import (
    GuidanceLike,
    OutputLimits,
    tuple3,
)
from gcs.offboard.controllers.geometric_core import GeometricPlugin


class GeometricThrustMomentController(GeometricPlugin):
    """Controller protocol: V -> thrust + moment (module docstring; arguments as
    GeometricStep's)."""

    name = "geometric"
    kind = "thrust_moment"
    in_process_only = True

    def control(
        self,
        t_s: float,
        snap: VehicleSnapshot,
        guidance: GuidanceLike | None,
        vel_cmd_ned_m_s: np.ndarray,
        yaw_rad: float,
    ) -> ThrustMomentSetpoint:
        """Thrust [N] + moment [N m FRD] for this tick."""
        out = self.geo.step(t_s, snap, guidance, vel_cmd_ned_m_s, yaw_rad)
        return ThrustMomentSetpoint(float(out.thrust_n), tuple3(out.moment_frd_nm))

    def output_limits(self) -> OutputLimits:
        """Thrust >= 0 (the mixer saturates it); the moment is not bounded here."""
        return OutputLimits(thrust_n=(0.0, math.inf))
