"""The controller plug-ins by name (pure): how the CLI, the scenarios, the runner and the
in-process driver all pick one.

``make_controller(name, path, mission, options)`` builds the controller ``name`` for a
compiled mission; ``controller_factory(name, options)`` gives the same as a
``RunnerConfig.controller`` factory ``f(path, mission)``. ``CONTROLLERS`` lists every name,
``IN_PROCESS`` those the in-process driver flies, ``OVER_MAVLINK`` those a Vehicle can
carry (the thrust + moment output exists only in-process).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from airframe.spec import VehicleSpec
from gcs.mission.geometry import CompiledPath
from gcs.mission.model import Mission
from gcs.offboard.controllers.attitude_rate import GeometricRateController
from gcs.offboard.controllers.base import Controller
from gcs.offboard.controllers.gains import GeometricGains
from gcs.offboard.controllers.geometric_fm import GeometricThrustMomentController
from gcs.offboard.controllers.thrust_model import ThrustModel
from gcs.offboard.controllers.timed_reference import TimedReference
from gcs.offboard.controllers.trajectory import TrajectoryController
from gcs.offboard.controllers.velocity import VelocityController
from gcs.offboard.guidance.guards import SafetyLimits


class UnknownControllerError(ValueError):
    """A controller name that is not registered, or options it cannot be built with."""


@dataclass(frozen=True)
class ControllerOptions:
    """What the geometric controllers need besides the path (the others ignore it).

    spec: vehicle mass, inertia, drag (required by the geometric ones); gains: eq. 3.5 gains
    (default the vehicle's Table 4.1 preset); thrust_model: default from the spec; limits:
    velocity guards on V before eq. 3.5 (None: none); field_feed_forward /
    drag_feed_forward: the feed-forward terms; field_ff_when_guarded: keep the field
    feed-forward while the guards change V (the scenarios' geometric runs).
    """

    spec: VehicleSpec | None = None
    gains: GeometricGains | None = None
    thrust_model: ThrustModel | None = None
    limits: SafetyLimits | None = None
    field_feed_forward: bool = True
    drag_feed_forward: bool = True
    field_ff_when_guarded: bool = False


def _spec(name: str, options: ControllerOptions) -> VehicleSpec:
    if options.spec is None:
        raise UnknownControllerError(f"controller {name!r} needs the vehicle spec")
    return options.spec


def _velocity(path: CompiledPath | None, mission: Mission | None, o: ControllerOptions
              ) -> Controller:  # fmt: skip
    return VelocityController()


def _trajectory(path: CompiledPath | None, mission: Mission | None, o: ControllerOptions
                ) -> Controller:  # fmt: skip
    if path is None or mission is None:
        raise UnknownControllerError("controller 'trajectory' needs a path and its mission")
    return TrajectoryController(TimedReference(path), float(mission.defaults.speed))


def _geometric(path: CompiledPath | None, mission: Mission | None, o: ControllerOptions
               ) -> Controller:  # fmt: skip
    return GeometricThrustMomentController(
        path, _spec("geometric", o), o.gains, o.thrust_model, o.limits, o.field_feed_forward,
        o.drag_feed_forward, o.field_ff_when_guarded)  # fmt: skip


def _attitude_rate(path: CompiledPath | None, mission: Mission | None, o: ControllerOptions
                   ) -> Controller:  # fmt: skip
    return GeometricRateController(
        path, _spec("attitude-rate", o), o.gains, o.thrust_model, o.limits,
        o.field_feed_forward, o.drag_feed_forward)  # fmt: skip


Builder = Callable[[CompiledPath | None, Mission | None, ControllerOptions], Controller]

_REGISTRY: dict[str, Builder] = {
    "velocity": _velocity,
    "trajectory": _trajectory,
    "geometric": _geometric,
    "attitude-rate": _attitude_rate,
}
CONTROLLERS: tuple[str, ...] = tuple(_REGISTRY)
"""Every registered controller name."""
GEOMETRIC: tuple[str, ...] = ("geometric", "attitude-rate")
"""The names that take ControllerOptions (spec, gains, feed-forward)."""
IN_PROCESS: tuple[str, ...] = CONTROLLERS
"""What the in-process driver flies (all of them)."""
OVER_MAVLINK: tuple[str, ...] = ("velocity", "trajectory", "attitude-rate")
"""What a Vehicle carries (no thrust + moment over MAVLink)."""


def check_controller(name: str, allowed: tuple[str, ...] = CONTROLLERS) -> None:
    """Raise UnknownControllerError unless ``name`` is in ``allowed``."""
    if name not in allowed:
        raise UnknownControllerError(
            f"unknown controller {name!r}; choose one of {', '.join(allowed)}"
        )


def make_controller(
    name: str,
    path: CompiledPath | None,
    mission: Mission | None,
    options: ControllerOptions | None = None,
) -> Controller:
    """The controller ``name`` for ``path`` (compiled from ``mission``; None for a run of
    velocity commands without a path: no field feed-forward, no trajectory)."""
    check_controller(name)
    return _REGISTRY[name](path, mission, options or ControllerOptions())


def controller_factory(
    name: str, options: ControllerOptions | None = None
) -> Callable[[CompiledPath, Mission], Controller]:
    """``make_controller`` as a RunnerConfig.controller factory f(path, mission)."""
    check_controller(name)
    opts = options or ControllerOptions()

    def make(path: CompiledPath, mission: Mission) -> Controller:
        return _REGISTRY[name](path, mission, opts)

    return make
