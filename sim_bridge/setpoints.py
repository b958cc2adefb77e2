"""Transitional: the setpoint kinds now live in ``contract.setpoints``; import them from there."""

from contract.setpoints import (  # noqa: F401
    AttitudeSetpoint,
    PositionSetpoint,
    RateSetpoint,
    Setpoint,
    ThrustMomentSetpoint,
    Vec3,
    VelocitySetpoint,
)
