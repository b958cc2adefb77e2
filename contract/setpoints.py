"""Setpoint kinds, one per PX4 offboard control mode (what a controller hands a Vehicle).

Frames: local NED metres / m/s / m/s^2; body FRD for rates and moments; quaternions are
(w, x, y, z) rotating body FRD vectors into NED; yaw [rad], 0 = north, clockwise positive.
``None`` means "not set" (PX4's NaN). The same objects go to the simulator in-process and to
MAVSDK over MAVLink: no copy or conversion on the way.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class VelocitySetpoint:
    """Velocity in local NED [m/s]; yaw [rad, 0 = north, clockwise positive] or yaw rate."""

    vel_ned_m_s: Vec3
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None


@dataclass(frozen=True, slots=True)
class PositionSetpoint:
    """Position [m NED] with optional velocity [m/s] and acceleration [m/s^2] feed-forward."""

    pos_ned_m: Vec3
    vel_ned_m_s: Vec3 | None = None
    acc_ned_m_s2: Vec3 | None = None
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None


@dataclass(frozen=True, slots=True)
class AttitudeSetpoint:
    """Attitude quaternion (w, x, y, z) body FRD -> NED and collective thrust [0..1]."""

    q_wxyz: tuple[float, float, float, float]
    thrust_norm: float


@dataclass(frozen=True, slots=True)
class RateSetpoint:
    """Body rates FRD [rad/s] and collective thrust [0..1], as SET_ATTITUDE_TARGET type_mask 128."""

    rates_frd_rad_s: Vec3
    thrust_norm: float


@dataclass(frozen=True, slots=True)
class ThrustMomentSetpoint:
    """Collective thrust [N, along body -z] and body moment FRD [N m], straight into the mixer.

    Only the in-process simulator takes it (the thesis's f, M); PX4 over MAVLink has no
    equivalent offboard input.
    """

    thrust_n: float
    moment_frd_nm: Vec3


Setpoint = (
    VelocitySetpoint | PositionSetpoint | AttitudeSetpoint | RateSetpoint | ThrustMomentSetpoint
)

_KINDS: dict[type, str] = {
    VelocitySetpoint: "velocity",
    PositionSetpoint: "position",
    AttitudeSetpoint: "attitude",
    RateSetpoint: "rate",
    ThrustMomentSetpoint: "thrust_moment",
}
SETPOINT_KINDS: tuple[str, ...] = (*_KINDS.values(), "none")
"""Every name ``setpoint_kind`` returns."""


def setpoint_kind(sp: Setpoint | None) -> str:
    """Short name of a setpoint's kind for records and logs: velocity | position | attitude |
    rate | thrust_moment | none."""
    if sp is None:
        return "none"
    try:
        return _KINDS[type(sp)]
    except KeyError:
        raise TypeError(f"not a setpoint: {type(sp).__name__}") from None
