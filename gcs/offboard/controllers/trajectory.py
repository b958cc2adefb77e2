"""Trajectory-tracking baseline (pure): the thesis's comparison controller.

Streams ``PositionSetpoint(pos [m NED], vel [m/s NED], acc [m/s^2 NED], yaw [rad])`` from a
reference moving along the path in time (controllers.timed_reference.TimedReference), whatever
the vehicle does (that is the point of the comparison). The reference time tau advances at
``rate`` x real time: live controls change the rate (pause -> 0, resume -> 1, reverse ->
-rate, set-speed -> v / nominal speed) through a linear ramp, and the velocity /
acceleration feed-forwards are scaled by rate / rate^2.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from contract.setpoints import PositionSetpoint, Setpoint
from contract.telemetry import VehicleSnapshot
from gcs.offboard.controllers.base import (
    ControlKind,
    ControlRequest,
    GuidanceLike,
    OutputLimits,
    tuple3,
    vec3,
)


class ReferenceLike(Protocol):
    """One sample of a time-parameterised reference (timed_reference.Reference)."""

    pos_ned_m: Any
    vel_ned_m_s: Any
    acc_ned_m_s2: Any
    segment_index: int
    complete: bool


class TimedReferenceLike(Protocol):
    """timed_reference.TimedReference: ``at(t_s)`` along the path from t = 0."""

    def at(self, t_s: float) -> ReferenceLike: ...


class TrajectoryController:
    """A reference moving along the path in time (module docstring).

    reference: the timed reference; nominal_speed_m_s: the speed a set-speed is relative to
    [m/s]; send_acceleration: include the acceleration feed-forward.
    """

    name = "trajectory"
    kind = "position"
    in_process_only = False

    def __init__(
        self,
        reference: TimedReferenceLike,
        nominal_speed_m_s: float,
        send_acceleration: bool = True,
    ):
        if not nominal_speed_m_s > 0.0:
            raise ValueError(f"nominal_speed_m_s must be > 0, got {nominal_speed_m_s}")
        self.reference = reference
        self.nominal_speed_m_s = float(nominal_speed_m_s)
        self.send_acceleration = send_acceleration
        self.reset()

    def reset(self) -> None:
        """Forget everything: as constructed (tau 0, rate 1, no live control)."""
        self.tau_s = 0.0
        self.rate = 1.0
        self._paused = False
        self._direction = 1.0
        self._speed_ratio = 1.0
        self._rate_bound = 1.0
        self._rate_target = 1.0
        self._rate_slope = 0.0
        self._t_last: float | None = None
        self._last_ref: ReferenceLike | None = None

    def start(self, t_s: float, snap: VehicleSnapshot) -> None:
        """Restart the reference at tau = 0 from t_s; live controls given before (during the
        transit) keep their rate."""
        self._t_last = t_s
        self.tau_s = 0.0

    def live(self, t_s: float, request: ControlRequest) -> None:
        """Pause / resume / reverse / set-speed change the reference rate (ramped)."""
        k = request.kind
        if k == ControlKind.PAUSE:
            self._paused = True
        elif k == ControlKind.RESUME:
            self._paused = False
        elif k == ControlKind.REVERSE:
            self._direction = -self._direction
        elif k == ControlKind.SET_SPEED and request.speed_m_s is None:
            self._direction, self._speed_ratio = 1.0, 1.0
        elif k == ControlKind.SET_SPEED:
            assert request.speed_m_s is not None
            self._direction = -1.0 if request.speed_m_s < 0.0 else 1.0
            self._speed_ratio = abs(request.speed_m_s) / self.nominal_speed_m_s
        else:
            return
        self._rate_bound = max(self._rate_bound, self._speed_ratio)
        target = 0.0 if self._paused else self._direction * self._speed_ratio
        self._rate_target = target
        delta = abs(target - self.rate)
        self._rate_slope = math.inf if request.ramp_s <= 0.0 else delta / request.ramp_s

    def _advance(self, t_s: float) -> None:
        dt = 0.0 if self._t_last is None else max(t_s - self._t_last, 0.0)
        self._t_last = t_s
        if self.rate != self._rate_target:
            step = self._rate_slope * dt
            if math.isinf(step) or abs(self._rate_target - self.rate) <= step:
                self.rate = self._rate_target
            else:
                self.rate += math.copysign(step, self._rate_target - self.rate)
        self.tau_s = max(0.0, self.tau_s + self.rate * dt)

    def control(
        self,
        t_s: float,
        snap: VehicleSnapshot,
        guidance: GuidanceLike | None,
        vel_cmd_ned_m_s: np.ndarray,
        yaw_rad: float,
    ) -> Setpoint:
        """The reference at this tick's tau (vel x rate, acc x rate^2)."""
        self._advance(t_s)
        ref = self.reference.at(self.tau_s)
        self._last_ref = ref
        vel = vec3(ref.vel_ned_m_s) * self.rate
        acc = None
        if self.send_acceleration and ref.acc_ned_m_s2 is not None:
            acc = tuple3(vec3(ref.acc_ned_m_s2) * self.rate * self.rate)
        return PositionSetpoint(tuple3(vec3(ref.pos_ned_m)), tuple3(vel), acc, yaw_rad)

    def finished(self, t_s: float, guidance: GuidanceLike) -> bool:
        """Done when the reference has reached the end (flying forwards)."""
        return self._last_ref is not None and bool(self._last_ref.complete) and self.rate >= 0.0

    def hold_point(self, t_s: float, guidance: GuidanceLike) -> np.ndarray:
        """Hover where the reference ended (x* before the first tick)."""
        if self._last_ref is None:
            return vec3(guidance.x_star)
        return vec3(self._last_ref.pos_ned_m)

    def output_limits(self) -> OutputLimits:
        """The reference's fastest segment speed times the largest rate asked for so far."""
        top = getattr(self.reference, "max_speed_m_s", None)
        return OutputLimits(max_speed_m_s=None if top is None else top * self._rate_bound)
