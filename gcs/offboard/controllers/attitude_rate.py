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

import numpy as np

from airframe.spec import VehicleSpec
from contract.setpoints import RateSetpoint
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath
from gcs.mission.model import Mission
from gcs.offboard.controllers.base import (
    ControlRequest,
    GuidanceLike,
    OutputLimits,
    tuple3,
    vec3,
)
from gcs.offboard.controllers.gains import GeometricGains
from gcs.offboard.controllers.geometric import GeometricOutput
from gcs.offboard.controllers.geometric_core import AttitudeRateTelemetryError, GeometricStep
from gcs.offboard.controllers.thrust_model import ThrustModel
from gcs.offboard.guidance.guards import SafetyLimits

__all__ = ["AttitudeRateTelemetryError", "GeometricRateController", "attitude_rate_factory"]


class GeometricRateController:
    """Controller protocol: V -> body rates + thrust (arguments as GeometricStep's)."""

    name = "attitude-rate"
    kind = "rate"
    in_process_only = False

    def __init__(
        self,
        path: CompiledPath | None,
        spec: VehicleSpec,
        gains: GeometricGains | None = None,
        thrust_model: ThrustModel | None = None,
        limits: SafetyLimits | None = None,
        field_feed_forward: bool = True,
        drag_feed_forward: bool = True,
    ) -> None:
        self.geo = GeometricStep(path, spec, gains, thrust_model, limits, field_feed_forward,
                                 drag_feed_forward)  # fmt: skip
        self.thrust_model = self.geo.thrust_model
        self.ctrl = self.geo.ctrl

    @property
    def last_output(self) -> GeometricOutput | None:
        """The last eq. 3.5 step (errors, desired attitude, ...)."""
        return self.geo.last_output

    @property
    def tracked_vel_ned_m_s(self) -> tuple[float, float, float] | None:
        """The velocity [m/s NED] the last tick tracked (after the velocity guards)."""
        return self.geo.tracked_vel_ned_m_s

    def reset(self) -> None:
        """Zero the integrators and the Omega_d estimate."""
        self.geo.reset()

    def start(self, t_s: float, snap: VehicleSnapshot) -> None:
        """Path following begins: reset."""
        self.geo.reset()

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

    def live(self, t_s: float, request: ControlRequest) -> None:
        """Live controls act through the sequencer (the feed-forward follows its ramps)."""
        return None

    def finished(self, t_s: float, guidance: GuidanceLike) -> bool:
        """Done when the sequencer has completed the mission."""
        return bool(guidance.complete)

    def hold_point(self, t_s: float, guidance: GuidanceLike) -> np.ndarray:
        """Hover at the last reference point x*."""
        return vec3(guidance.x_star)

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
