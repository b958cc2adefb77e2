"""The controller plug-in interface (pure): what a control law gets each tick, what it returns.

A controller turns one tick's inputs into one ``contract.setpoints`` setpoint of the kind it
declares (``kind``, a ``contract.setpoints.setpoint_kind`` name):

* t_s [s]: the caller's mission time (GuidanceLoop: clock less suspended time; the
  in-process driver: simulation time);
* snap: the latest ``contract.telemetry.VehicleSnapshot`` (estimate: position [m NED],
  velocity [m/s NED], attitude quaternion (w, x, y, z) body FRD -> NED, body rates
  [rad/s FRD]);
* guidance: the sequencer's output of this tick (x*, D, T, segment, V, ...), or None when
  there is no path (the in-process velocity-command runs);
* vel_cmd_ned_m_s: the commanded velocity [m/s NED] (the field's V while following, the
  loop's finish-hover law after it), before the loop's guards;
* yaw_rad: the heading to hold [rad, 0 = north, clockwise].

``reset`` forgets every internal state (integrators, filters, reference time, live controls
followed): the same inputs after ``reset`` and ``start`` give the same outputs. ``start`` is
called when following begins (after a transit, or again after a resumed link loss); it
resets what the law needs fresh (integrators, reference time) but keeps live controls that
came before it. ``live``
follows pause/resume/reverse/set-speed; ``finished`` and ``hold_point`` tell the loop when
the path is done and where to hover then. ``output_limits()`` declares the bounds every
setpoint satisfies (None: not bounded by the controller itself, e.g. a pass-through whose
command the loop's guards limit).

Implementations, one module each: ``velocity``, ``trajectory``, ``geometric_fm`` (eq. 3.5 ->
thrust + moment, in-process only) and ``attitude_rate`` (eq. 3.5 -> body rates + thrust);
``registry`` builds them by name.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from contract.setpoints import Setpoint
from contract.telemetry import VehicleSnapshot


class ControlKind(enum.StrEnum):
    """Live controls an operator (CLI, web app, scenario) can send while flying."""

    PAUSE = "pause"
    RESUME = "resume"
    REVERSE = "reverse"
    SET_SPEED = "set-speed"
    HOLD = "hold"
    LAND = "land"
    RTL = "rtl"


@dataclass(frozen=True, slots=True)
class ControlRequest:
    """One live control. ``speed_m_s``: SET_SPEED's eta_trav [m/s] (negative flies backwards,
    None returns to the planned speeds); ``ramp_s``: blend time of any speed change [s];
    ``source``: who asked (the operator, or the coefficient planner's blocked policy), named
    in the flight's outcome."""

    kind: ControlKind
    speed_m_s: float | None = None
    ramp_s: float = 1.0
    source: str = "operator"


class GuidanceLike(Protocol):
    """What a controller may read from one sequencer step (gcs.mission.sequencer.GuidanceOutput)."""

    vel_ned_m_s: Any
    x_star: Any
    d_vec: Any
    tangent: Any
    distance_m: float
    segment_index: int
    segment_kind: Any
    segment_progress: float
    mission_progress: float
    eta_trav: float
    eta_conv: float
    complete: bool


@dataclass(frozen=True, slots=True)
class OutputLimits:
    """Bounds a controller's setpoints satisfy (None: not bounded by the controller).

    max_speed_m_s: norm of a velocity / position setpoint's velocity [m/s];
    thrust_n: (min, max) collective thrust [N]; thrust_norm: (min, max) normalised thrust;
    max_rate_rad_s: largest body-rate component [rad/s].
    """

    max_speed_m_s: float | None = None
    thrust_n: tuple[float, float] | None = None
    thrust_norm: tuple[float, float] | None = None
    max_rate_rad_s: float | None = None


UNLIMITED = OutputLimits()


class Controller(Protocol):
    """Turns one tick's guidance into a setpoint of kind ``kind`` (module docstring)."""

    name: str
    kind: str
    in_process_only: bool

    def reset(self) -> None:
        """Forget every internal state (as constructed)."""
        ...

    def start(self, t_s: float, snap: VehicleSnapshot) -> None:
        """Path following begins at t_s [s]."""
        ...

    def control(
        self,
        t_s: float,
        snap: VehicleSnapshot,
        guidance: GuidanceLike | None,
        vel_cmd_ned_m_s: np.ndarray,
        yaw_rad: float,
    ) -> Setpoint:
        """The setpoint for this tick, from the commanded velocity [m/s NED] and yaw [rad]."""
        ...

    def live(self, t_s: float, request: ControlRequest) -> None:
        """A live control (pause/resume/reverse/speed) the controller may need to follow."""
        ...

    def finished(self, t_s: float, guidance: GuidanceLike) -> bool:
        """True once the path is done from this controller's point of view."""
        ...

    def hold_point(self, t_s: float, guidance: GuidanceLike) -> np.ndarray:
        """Where to hover after the path is done [m NED]."""
        ...

    def output_limits(self) -> OutputLimits:
        """The bounds its setpoints satisfy."""
        ...


class FollowsSequencer:
    """Defaults for a controller that follows the sequencer's V: live controls act through
    the sequencer (nothing to follow here), the path is done when the sequencer says so, and
    the vehicle then hovers at the last reference point x*."""

    def live(self, t_s: float, request: ControlRequest) -> None:
        """Live controls act through the sequencer's V: nothing to do."""
        return None

    def finished(self, t_s: float, guidance: GuidanceLike) -> bool:
        """Done when the sequencer has completed the mission."""
        return bool(guidance.complete)

    def hold_point(self, t_s: float, guidance: GuidanceLike) -> np.ndarray:
        """Hover at the last reference point x* [m NED]."""
        return vec3(guidance.x_star)


def vec3(x: Any) -> np.ndarray:
    """A float array of shape (3,)."""
    return np.asarray(x, dtype=float).reshape(3)


def tuple3(v: Any) -> tuple[float, float, float]:
    """Three plain floats (the setpoints' vector type)."""
    return (float(v[0]), float(v[1]), float(v[2]))
