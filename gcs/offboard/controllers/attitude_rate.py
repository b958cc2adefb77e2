"""Geometric controller, body rates + thrust (pure): thesis eq. 3.5 on the companion
computer, PX4's rate loop closing the inner loop.

Each tick the shared step (gcs.offboard.controllers.geometric_core.GeometricStep: V after
the velocity guards, the field's rate of change and the airframe drag at V as feed-forward,
the snapshot's velocity, attitude and body rates) gives ``RateSetpoint(body rates [rad/s
FRD], normalised thrust)`` for SET_ATTITUDE_TARGET (type_mask 128 semantics). The thrust is
normalised with the vehicle's thrust curve (ThrustModel: from the spec, or from
MPC_THR_HOVER on a real PX4), so the same Table 4.1 gains serve this path and the
in-process (f, M) one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from airframe.spec import VehicleSpec
from contract.setpoints import RateSetpoint
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath
from gcs.mission.model import Mission
from gcs.offboard.controllers.base import (
    GuidanceLike,
    OutputLimits,
    tuple3,
)
from gcs.offboard.controllers.gains import GeometricGains
from gcs.offboard.controllers.geometric_core import AttitudeRateTelemetryError, GeometricPlugin
from gcs.offboard.controllers.thrust_model import ThrustModel
from gcs.offboard.guidance.guards import SafetyLimits

__all__ = ["AttitudeRateTelemetryError", "GeometricRateController", "attitude_rate_factory"]


class GeometricRateController(GeometricPlugin):
    """Controller protocol: V -> body rates + thrust (arguments as GeometricStep's)."""

    name = "attitude-rate"
    kind = "rate"
    in_process_only = False

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.thrust_model = self.geo.thrust_model
        self.ctrl = self.geo.ctrl

    def control(
        self,
        t_s: float,
        snap: VehicleSnapshot,
        guidance: GuidanceLike | None,
        vel_cmd_ned_m_s: np.ndarray,
        yaw_rad: float,
    ) -> RateSetpoint:
        """Body-rate + thrust setpoint for this tick."""
        out = self.geo.step(t_s, snap, guidance, vel_cmd_ned_m_s, yaw_rad)
        thrust = out.thrust_norm if out.thrust_norm is not None else 0.0
        return RateSetpoint(tuple3(out.rates_sp_frd_rad_s), float(thrust))

    def output_limits(self) -> OutputLimits:
        """Body rates within eq. 3.5's bound (GeometricStep.rate_bound_rad_s), thrust in
        [0, 1]."""
        return OutputLimits(thrust_norm=(0.0, 1.0), max_rate_rad_s=self.geo.rate_bound_rad_s())


def attitude_rate_factory(
    spec: VehicleSpec,
    gains: GeometricGains | None = None,
    thrust_model: ThrustModel | None = None,
    limits: SafetyLimits | None = None,
    field_feed_forward: bool = True,
    drag_feed_forward: bool = True,
) -> Callable[[CompiledPath, Mission], GeometricRateController]:
    """A RunnerConfig.controller factory f(path, mission) for the attitude-rate path."""

    def make(path: CompiledPath, mission: Mission) -> GeometricRateController:
        return GeometricRateController(
            path, spec, gains, thrust_model, limits, field_feed_forward, drag_feed_forward
        )

    return make
