"""The controller plug-ins: one interface (base), one module per control law, a registry.

See gcs.offboard.controllers.base for the interface and registry for picking one by name.
"""

from gcs.offboard.controllers.attitude_rate import (
    AttitudeRateTelemetryError,
    GeometricRateController,
    attitude_rate_factory,
)
from gcs.offboard.controllers.base import (
    ControlKind,
    Controller,
    ControlRequest,
    GuidanceLike,
    OutputLimits,
)
from gcs.offboard.controllers.geometric_fm import GeometricThrustMomentController
from gcs.offboard.controllers.registry import (
    CONTROLLERS,
    ControllerOptions,
    UnknownControllerError,
    controller_factory,
    make_controller,
)
from gcs.offboard.controllers.trajectory import TrajectoryController
from gcs.offboard.controllers.velocity import VelocityController

__all__ = [
    "CONTROLLERS",
    "AttitudeRateTelemetryError",
    "ControlKind",
    "ControlRequest",
    "Controller",
    "ControllerOptions",
    "GeometricRateController",
    "GeometricThrustMomentController",
    "GuidanceLike",
    "OutputLimits",
    "TrajectoryController",
    "UnknownControllerError",
    "VelocityController",
    "attitude_rate_factory",
    "controller_factory",
    "make_controller",
]
