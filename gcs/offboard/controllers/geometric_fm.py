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

from airframe.spec import VehicleSpec
from contract.setpoints import ThrustMomentSetpoint
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath
from gcs.offboard.controllers.base import (
    ControlRequest,
    GuidanceLike,
    OutputLimits,
    tuple3,
    vec3,
)
from gcs.offboard.controllers.gains import GeometricGains
from gcs.offboard.controllers.geometric_core import GeometricStep
from gcs.offboard.controllers.thrust_model import ThrustModel
from gcs.offboard.guidance.guards import SafetyLimits


class GeometricThrustMomentController:
    """Controller protocol: V -> thrust + moment (module docstring; arguments as
    GeometricStep's)."""

    name = "geometric"
    kind = "thrust_moment"
    in_process_only = True

    def __init__(
        self,
        path: CompiledPath | None,
        spec: VehicleSpec,
        gains: GeometricGains | None = None,
        thrust_model: ThrustModel | None = None,
        limits: SafetyLimits | None = None,
        field_feed_forward: bool = True,
        drag_feed_forward: bool = True,
        field_ff_when_guarded: bool = False,
    ) -> None:
        self.geo = GeometricStep(path, spec, gains, thrust_model, limits, field_feed_forward,
                                 drag_feed_forward, field_ff_when_guarded)  # fmt: skip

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
    ) -> ThrustMomentSetpoint:
        """Thrust [N] + moment [N m FRD] for this tick."""
        out = self.geo.step(t_s, snap, guidance, vel_cmd_ned_m_s, yaw_rad)
        return ThrustMomentSetpoint(float(out.thrust_n), tuple3(out.moment_frd_nm))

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
        """Thrust >= 0 (the mixer saturates it); the moment is not bounded here."""
        return OutputLimits(thrust_n=(0.0, math.inf))
