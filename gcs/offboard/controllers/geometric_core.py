"""The shared part of the two geometric controllers (pure): one eq. 3.5 step per tick.

Both outputs (thrust + moment for the mixer, ``geometric_fm``; body rates + thrust for
PX4's rate loop, ``attitude_rate``) run the same step here:

1. the snapshot's velocity [m/s NED], attitude (w, x, y, z) and body rates [rad/s FRD]
   (AttitudeRateTelemetryError if any is missing);
2. the commanded velocity V [m/s NED] through the velocity guards first (``limits``; the
   loop's setpoint guards pass rate and thrust + moment setpoints unchanged);
3. the feed-forward acceleration [m/s^2 NED], the one place it is assembled: the field's own
   rate of change (controllers.field_feedforward.field_feedforward_ned_m_s2, only while V
   is the field's velocity: not in the finish hover, and not once the guards changed V
   unless ``field_ff_when_guarded``) plus the airframe drag at V
   (drag_feedforward_ned_m_s2);
4. GeometricVelocityController.update with dt = the time since the previous tick (0.01 s on
   the first one).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from airframe.spec import VehicleSpec
from contract.so3 import quat_to_rot
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath
from gcs.offboard.controllers.base import FollowsSequencer, GuidanceLike, tuple3
from gcs.offboard.controllers.field_feedforward import (
    drag_feedforward_ned_m_s2,
    field_feedforward_ned_m_s2,
)
from gcs.offboard.controllers.gains import GeometricGains, preset_gains
from gcs.offboard.controllers.geometric import GeometricOutput, GeometricVelocityController
from gcs.offboard.controllers.thrust_model import ThrustModel
from gcs.offboard.guidance.guards import SafetyLimits, guard_velocity

DEFAULT_DT_S = 0.01


class AttitudeRateTelemetryError(RuntimeError):
    """The snapshot lacks what the geometric controllers need (velocity, attitude, body
    rates)."""


class GeometricStep:
    """Eq. 3.5 on a snapshot (module docstring); holds the controller and its tick time.

    path: the compiled mission (segments for the field feed-forward; None: none); spec:
    mass, inertia and drag; gains: default the vehicle's Table 4.1 preset; thrust_model:
    default from the spec; limits: velocity guards applied to V first (None: none);
    field_feed_forward / drag_feed_forward: the feed-forward terms.
    """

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
        self.path = path
        self.spec = spec
        self.thrust_model = thrust_model or ThrustModel.from_spec(spec)
        self.ctrl = GeometricVelocityController(
            spec, gains or preset_gains(spec.name), self.thrust_model
        )
        self.limits = limits
        self.field_feed_forward = field_feed_forward and path is not None
        self.drag_feed_forward = drag_feed_forward
        self.field_ff_when_guarded = field_ff_when_guarded
        self.last_output: GeometricOutput | None = None
        self.tracked_vel_ned_m_s: tuple[float, float, float] | None = None
        self._t_prev: float | None = None

    def reset(self) -> None:
        """Zero the integrators, restart the Omega_d estimate and the tick time."""
        self.ctrl.reset()
        self._t_prev = None
        self.last_output = None
        self.tracked_vel_ned_m_s = None

    def feedforward_ned_m_s2(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        r: np.ndarray,
        guidance: GuidanceLike | None,
        v_cmd: np.ndarray,
        on_field: bool,
    ) -> np.ndarray | None:
        """Field rate (on the field only) + drag at v_cmd [m/s^2 NED]; None: neither."""
        acc: np.ndarray | None = None
        if self.field_feed_forward and on_field:
            assert self.path is not None and guidance is not None
            segment = self.path.segments[int(guidance.segment_index)]
            acc = field_feedforward_ned_m_s2(segment, pos, vel, guidance)  # type: ignore[arg-type]
        if self.drag_feed_forward:
            s = self.spec
            drag = drag_feedforward_ned_m_s2(
                v_cmd, r, s.mass_kg, s.drag_coeff_n_per_m_s, s.quad_drag
            )
            acc = drag if acc is None else acc + drag
        return acc

    def step(
        self,
        t_s: float,
        snap: VehicleSnapshot,
        guidance: GuidanceLike | None,
        vel_cmd_ned_m_s: np.ndarray,
        yaw_rad: float | None,
    ) -> GeometricOutput:
        """One eq. 3.5 step at t_s [s] (yaw None: hold the current heading)."""
        if snap.vel_ned_m_s is None or snap.q_wxyz is None or snap.omega_frd_rad_s is None:
            missing = [
                name
                for name in ("vel_ned_m_s", "q_wxyz", "omega_frd_rad_s")
                if getattr(snap, name) is None
            ]
            raise AttitudeRateTelemetryError(
                f"geometric control needs {', '.join(missing)} in the telemetry snapshot"
            )
        dt = DEFAULT_DT_S if self._t_prev is None or t_s <= self._t_prev else t_s - self._t_prev
        self._t_prev = t_s
        pos = np.asarray(snap.pos_ned_m if snap.pos_ned_m is not None else (0, 0, 0), float)
        vel = np.asarray(snap.vel_ned_m_s, dtype=float)
        v_cmd = np.asarray(vel_cmd_ned_m_s, dtype=float)
        on_field = guidance is not None and bool(
            np.array_equal(v_cmd, np.asarray(guidance.vel_ned_m_s, dtype=float))
        )
        if self.limits is not None:
            v_cmd, applied = guard_velocity(v_cmd, pos, self.limits)
            on_field = on_field and (not applied or self.field_ff_when_guarded)
        r = quat_to_rot(np.asarray(snap.q_wxyz, dtype=float))
        acc_ff = self.feedforward_ned_m_s2(pos, vel, r, guidance, v_cmd, on_field)
        out = self.ctrl.update(
            dt, vel, r, np.asarray(snap.omega_frd_rad_s, dtype=float), v_cmd, acc_ff, yaw_rad
        )
        self.last_output = out
        self.tracked_vel_ned_m_s = tuple3(v_cmd)
        return out

    def rate_bound_rad_s(self) -> float:
        """Largest body-rate setpoint component [rad/s]: |Omega_d| <= omega_d_max, |e_R|
        <= 1 per axis, |e_RI| <= its clip (the rate setpoint of eq. 3.5's PX4 form)."""
        g = self.ctrl.gains
        roll_pitch = (g.k_R + g.k_RI * g.i_R_max_rad_s) / g.k_Omega
        yaw = (g.k_Rz + g.k_RIz * g.i_Rz_max_rad_s) / g.k_Omegaz
        return float(g.omega_d_max_rad_s + max(roll_pitch, yaw))


class GeometricPlugin(FollowsSequencer):
    """What both eq. 3.5 plug-ins share: one GeometricStep (built from the constructor's
    arguments, GeometricStep's own), reset and start, and the velocity the last tick tracked.
    Subclasses turn the step's output into their setpoint kind (``control``) and declare
    their limits."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.geo = GeometricStep(*args, **kwargs)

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
