"""The direct in-process driver: a controller straight on sim_bridge's SimCore, lockstep.

No MAVLink, no runner, no Vehicle protocol: each guidance tick one of the registered
controller plug-ins (gcs.offboard.controllers, the same ones the runner's GuidanceLoop
drives; see CONTROLLERS) turns the velocity command into one setpoint for SimCore:

* "velocity": V as a VelocitySetpoint into the PX4-like velocity cascade (PX4 offboard
  velocity control);
* "trajectory": the trajectory-tracking baseline's PositionSetpoint (position + velocity +
  acceleration) into the PX4-like position cascade;
* "geometric": thesis eq. 3.5 (with the field's rate of change and the airframe drag as
  feed-forward) -> a ThrustMomentSetpoint (f, M) straight into the hexa mixer (eq. 3.4):
  the thesis's Fig. 3.1;
* "attitude-rate": the same step's PX4 output (body rates + normalised thrust) as a
  RateSetpoint into the PX4-like rate loop.

One lockstep loop (:func:`run_lockstep`) serves every caller: `gcs sim-run`, the controller
tests and bench, and the scenarios' geometric flights (gcs.scenario.sim_adapter, which ticks
the runner's pure GuidanceLoop, with the geometric plug-in in it, through it). Timing: the
state is read one physics step before SimCore's outer-loop tick (100 Hz) and the setpoint
is set at once; thrust + moment
and rate setpoints act from the next physics step, velocity setpoints at that tick, so the
output acts on the state it was computed from with the latest velocity estimate.

A mission flight (:func:`fly_mission`): PX4-like takeoff to the altitude of the mission start,
a position hold over the start point until settled (:class:`Settle`), path following
(gcs.mission Sequencer fed with the vehicle's ESTIMATE, the mission's speed_schedule
applied) until the controller reports the path done (the sequencer's mission complete; the
trajectory baseline: its reference at the end), then land / hold / nothing.
Heading: held at the heading reached after takeoff. Cross-track error is measured against
TRUTH: at each guidance tick of the path-following phase, the distance from the true
position to the nearest segment of the path (min over all segments, whatever the
sequencer's bookkeeping).

The runner + SimVehicle path (gcs.offboard.runner, sim_vehicle) is the other in-process
way: the code that flies over MAVLink, on an emulated link. This module is, with the CLI, the
gcs side's in-process simulation adapter (it imports sim_bridge).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from airframe.spec import VehicleSpec
from contract.modes import FlightMode, LandedState
from contract.setpoints import Setpoint
from contract.so3 import quat_to_rot, yaw_of
from contract.state import VehicleState
from contract.telemetry import Health, VehicleSnapshot
from gcs.mission.geometry import CompiledPath, compile_path
from gcs.mission.model import Mission
from gcs.mission.sequencer import Sequencer, SequencerConfig
from gcs.offboard.controllers.base import ControlKind, Controller, ControlRequest
from gcs.offboard.controllers.gains import GeometricGains, preset_gains
from gcs.offboard.controllers.registry import (
    GEOMETRIC,
    IN_PROCESS,
    ControllerOptions,
    make_controller,
)
from gcs.offboard.guidance.guards import SafetyLimits
from sim_bridge.control.flight_tasks import Hold, Land, Takeoff
from sim_bridge.core import SimCore, SimEvent
from sim_bridge.world import Cylinder, World

CONTROLLERS = IN_PROCESS
COMMAND_CONTROLLERS = ("velocity", "geometric", "attitude-rate")
"""What fly_velocity_commands flies (the trajectory baseline needs a path)."""
GUIDANCE_HZ = 100.0  # SimCore's outer-loop rate, the rate of its velocity estimate
TAKEOFF_TIMEOUT_S = 60.0
LAND_TIMEOUT_S = 120.0
HOLD_AFTER_S = 2.0

ProgressFn = Callable[[float, float], None]
"""progress(done_s, nominal_s): simulated seconds of path following so far, and planned."""


class InProcessFlightError(RuntimeError):
    """The in-process flight could not be set up or flown (bad option, takeoff failed)."""


# -- the controller plug-ins ------------------------------------------------------------------


def check_controller(controller: str, allowed: tuple[str, ...] = CONTROLLERS) -> None:
    """Raise InProcessFlightError unless `controller` is one of `allowed`."""
    if controller not in allowed:
        raise InProcessFlightError(
            f"unknown controller {controller!r}; choose one of {', '.join(allowed)}"
        )


def make_inprocess_controller(
    controller: str,
    vehicle: str,
    spec: VehicleSpec,
    path: CompiledPath | None = None,
    mission: Mission | None = None,
    gains: GeometricGains | None = None,
    feed_forward: bool = True,
    drag_feed_forward: bool = True,
    limits: SafetyLimits | None = None,
    field_ff_when_guarded: bool = False,
) -> Controller:
    """The registered plug-in `controller` for `vehicle` with its `spec` (gains default to
    the vehicle's Table 4.1 preset; without a path, no field feed-forward)."""
    check_controller(controller)
    options = ControllerOptions(
        spec=spec,
        gains=gains or preset_gains(vehicle),
        limits=limits,
        field_feed_forward=feed_forward,
        drag_feed_forward=drag_feed_forward,
        field_ff_when_guarded=field_ff_when_guarded,
    )
    return make_controller(controller, path, mission, options)


def snapshot_of(core: SimCore, samples: int) -> VehicleSnapshot:
    """The core's estimate as the controllers' VehicleSnapshot (stamped now, OFFBOARD,
    ``samples`` position samples so far; truth position beside it)."""
    est = core.estimate
    truth = core.truth
    q = tuple(float(v) for v in est.q_wxyz)
    return VehicleSnapshot(
        t_s=core.t_s,
        connected=True,
        pos_ned_m=tuple(float(v) for v in est.pos_ned_m),  # type: ignore[arg-type]
        vel_ned_m_s=tuple(float(v) for v in est.vel_ned_m_s),  # type: ignore[arg-type]
        pos_t_s=core.t_s,
        position_samples=samples,
        yaw_rad=yaw_of(quat_to_rot(q)),  # type: ignore[arg-type]
        q_wxyz=q,  # type: ignore[arg-type]
        omega_frd_rad_s=tuple(float(v) for v in est.omega_frd_rad_s),  # type: ignore[arg-type]
        attitude_t_s=core.t_s,
        armed=core.armed,
        flight_mode=FlightMode.OFFBOARD,
        mode_t_s=None,
        landed_state=LandedState.ON_GROUND if core.landed else LandedState.IN_AIR,
        health=Health(
            local_position_ok=core.estimate_valid,
            global_position_ok=True,
            home_position_ok=True,
            armable=True,
            sensors_ok=True,
        ),
        reset_counter=int(core.estimate_reset_counter),
        truth_pos_ned_m=tuple(float(v) for v in truth.pos_ned_m),  # type: ignore[arg-type]
        truth_t_s=core.t_s,
    )


# -- the lockstep loop ------------------------------------------------------------------------


def align_to_outer_tick(core: SimCore) -> None:
    """Step `core` until the next physics step is the one that ends an outer-loop period."""
    od = max(1, round(core.outer_dt_s / core.dt_s))
    k = round(core.t_s / core.dt_s)
    core.step((od - 1 - k) % od)


Tick = Callable[[float, VehicleState], Setpoint | None]
"""tick(t_s, estimate) -> the setpoint to apply now, or None to end the loop."""


def run_lockstep(
    core: SimCore,
    tick: Tick,
    guidance_hz: float = GUIDANCE_HZ,
    duration_s: float = math.inf,
    until: Callable[[], bool] | None = None,
    after_step: Callable[[], None] | None = None,
) -> int:
    """Call `tick` every 1/guidance_hz s of simulated time and apply its setpoint.

    Each tick reads the state one physics step before an outer-loop tick of `core` (the
    guidance period must be a whole number of outer periods). Ends after duration_s, when
    until() is true (checked before each tick), when tick returns None or when the world's
    'stop' collision policy fires. after_step() runs after each period. Returns the number of
    ticks whose setpoint was applied.
    """
    od = max(1, round(core.outer_dt_s / core.dt_s))
    n = max(1, round(1.0 / (guidance_hz * core.dt_s)))
    if n % od:
        raise InProcessFlightError(
            f"guidance at {guidance_hz:g} Hz is not a whole number of the simulator's "
            f"outer-loop periods ({1.0 / core.outer_dt_s:g} Hz)"
        )
    align_to_outer_tick(core)
    t_end = core.t_s + duration_s
    ticks = 0
    while core.t_s < t_end - 1e-9 and not core.stop_requested:
        if until is not None and until():
            break
        sp = tick(core.t_s, core.estimate)
        if sp is None:
            break
        core.set_setpoint(sp)
        ticks += 1
        core.step(n)
        if after_step is not None:
            after_step()
    return ticks


def run_until(core: SimCore, done: Callable[[], bool], timeout_s: float) -> bool:
    """Step `core` an outer period at a time until done(); False on timeout or a stop."""
    steps = max(1, round(core.outer_dt_s / core.dt_s))
    t_end = core.t_s + timeout_s
    while not done():
        if core.t_s >= t_end - 1e-9 or core.stop_requested:
            return False
        core.step(steps)
    return True


# -- reaching the start -----------------------------------------------------------------------


@dataclass(frozen=True)
class Settle:
    """When the hold over the start is settled: the estimate within pos_m [m] of the start
    and slower than vel_m_s [m/s] for hold_s [s]; given up after max_s [s] (required: then
    InProcessFlightError, else path following starts anyway)."""

    pos_m: float = 0.02
    vel_m_s: float = 0.03
    hold_s: float = 1.0
    max_s: float = 20.0
    required: bool = False
    by_t_s: float | None = None  # give up at this simulation time [s] instead of max_s


def reach_start(core: SimCore, start_ned_m: np.ndarray, yaw_rad: float,
                settle: Settle = Settle()) -> None:  # fmt: skip
    """Arm, take off (PX4-like Takeoff task) to the start altitude and hold over the start
    point [m NED] with yaw_rad until `settle`; the task is cleared at the end."""
    start = np.asarray(start_ned_m, dtype=float)
    core.arm()
    core.set_task(Takeoff(alt_m=float(-start[2] + core.home_ned_m[2])))
    if not run_until(core, lambda: core.task is not None and core.task.done, TAKEOFF_TIMEOUT_S):
        raise InProcessFlightError(
            f"takeoff to {-start[2]:.2f} m did not finish within {TAKEOFF_TIMEOUT_S:g} s"
        )
    core.set_task(Hold(position_ned_m=(float(start[0]), float(start[1]), float(start[2])),
                       yaw_rad=yaw_rad))  # fmt: skip
    since: list[float | None] = [None]

    def settled() -> bool:
        est = core.estimate
        ok = (float(np.linalg.norm(est.pos_ned_m - start)) < settle.pos_m
              and float(np.linalg.norm(est.vel_ned_m_s)) < settle.vel_m_s)  # fmt: skip
        if not ok:
            since[0] = None
            return False
        if since[0] is None:
            since[0] = core.t_s
        return core.t_s - since[0] >= settle.hold_s

    max_s = settle.max_s if settle.by_t_s is None else max(settle.by_t_s - core.t_s, 0.0)
    if not run_until(core, settled, max_s) and settle.required:
        raise InProcessFlightError(
            f"the vehicle had not settled over the path start within {max_s:g} s "
            f"(t = {core.t_s:.1f} s)"
        )
    core.set_task(None)


def finish_flight(core: SimCore, finish: str | None, yaw_rad: float) -> None:
    """After path following: 'land' (PX4-like Land until disarmed), 'hold' (2 s) or None."""
    if finish is None or not core.armed or core.stop_requested:
        return
    core.set_setpoint(None)
    if finish == "land":
        core.set_task(Land(yaw_rad=yaw_rad))
        if not run_until(core, lambda: not core.armed, LAND_TIMEOUT_S) and core.armed:
            raise InProcessFlightError(f"landing did not finish within {LAND_TIMEOUT_S:g} s")
    else:
        core.set_task(Hold(yaw_rad=yaw_rad))
        core.step(round(HOLD_AFTER_S / core.dt_s))


# -- worlds and measures ----------------------------------------------------------------------


def world_for_mission(mission: Mission, collision_policy: str = "stop") -> World:
    """A calm world holding the mission's cylinder obstacles (collisions are counted)."""
    obstacles = tuple(
        Cylinder((float(o.center[0]), float(o.center[1])), float(o.radius), float(o.height),
                 name=f"obstacle {i}")
        for i, o in enumerate(mission.obstacles)
        if getattr(o, "type", None) == "cylinder"
    )  # fmt: skip
    return World(obstacles=obstacles, collision_policy=collision_policy)


def cross_track_m(path: CompiledPath, points_ned_m: np.ndarray) -> np.ndarray:
    """Distance [m] from each point (N, 3) to the path: min over all segments."""
    pts = np.asarray(points_ned_m, dtype=float).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros(0)
    d = np.full(len(pts), np.inf)
    for seg in path.segments:
        d = np.minimum(d, seg.closest_batch(pts).distance_m)
    return d


def nominal_time_s(path: CompiledPath, speed_m_s: float | None = None) -> float:
    """Planned duration of the path [s], with every moving segment at speed_m_s if given."""
    return sum(
        (s.length_m / speed_m_s if speed_m_s and s.kind != "hover" else s.nominal_time_s)
        for s in path.segments
    )


# -- a mission flight -------------------------------------------------------------------------


@dataclass
class FlightResult:
    """Outcome of one in-process mission flight.

    completed: the sequencer finished the mission; follow_time_s: duration of the
    path-following phase [s]; sim_time_s: the whole run [s]; cross_track_*: distance of the
    true position from the path over that phase [m]; collisions: how many, collision_events:
    which (and events: all the simulator's events); landed: on the ground and disarmed at the
    end; t_s (from the start of path following) / pos_ned_m / vel_ned_m_s (truth) /
    cross_track_m: the path-following phase at the guidance rate.
    """

    controller: str
    vehicle: str
    speed_m_s: float | None
    feed_forward: bool
    drag_feed_forward: bool
    completed: bool
    follow_time_s: float
    sim_time_s: float
    wall_time_s: float
    cross_track_rms_m: float
    cross_track_max_m: float
    collisions: int
    landed: bool
    collision_events: list[SimEvent] = field(repr=False, default_factory=list)
    events: list[SimEvent] = field(repr=False, default_factory=list)
    t_s: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    pos_ned_m: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    vel_ned_m_s: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    cross_track_m: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    def summary(self) -> dict[str, Any]:
        """The figures as a JSON-ready dict (no time series)."""
        return {
            "controller": self.controller,
            "vehicle": self.vehicle,
            "speed_m_s": self.speed_m_s,
            "feed_forward": self.feed_forward,
            "drag_feed_forward": self.drag_feed_forward,
            "completed": self.completed,
            "follow_time_s": round(self.follow_time_s, 3),
            "cross_track_rms_m": round(self.cross_track_rms_m, 5),
            "cross_track_max_m": round(self.cross_track_max_m, 5),
            "collisions": self.collisions,
            "sim_time_s": round(self.sim_time_s, 3),
            "wall_time_s": round(self.wall_time_s, 3),
            "landed": self.landed,
        }


@dataclass
class _Trace:
    t_s: list[float] = field(default_factory=list)
    pos: list[np.ndarray] = field(default_factory=list)
    vel: list[np.ndarray] = field(default_factory=list)

    def add(self, core: SimCore) -> None:
        truth = core.truth
        self.t_s.append(core.t_s)
        self.pos.append(truth.pos_ned_m)
        self.vel.append(truth.vel_ned_m_s)


def fly_mission(
    mission: Mission,
    vehicle: str = "custom_hexa",
    controller: str = "velocity",
    speed_m_s: float | None = None,
    gains: GeometricGains | None = None,
    feed_forward: bool = True,
    drag_feed_forward: bool = True,
    world: World | None = None,
    seed: int = 0,
    guidance_hz: float = GUIDANCE_HZ,
    max_time_s: float | None = None,
    finish: str | None = None,
    settle: Settle = Settle(),
    sequencer_config: SequencerConfig | None = None,
    progress: ProgressFn | None = None,
) -> FlightResult:
    """Fly `mission` on the simulated `vehicle` with `controller` (one of CONTROLLERS).

    speed_m_s overrides the planned eta_trav of every segment (ramped in over 2 s, like the
    mission start ramp); the mission's speed_schedule is applied on top. For the geometric
    controllers: gains default to the vehicle's Table 4.1 preset; feed_forward adds the
    field's rate of change; drag_feed_forward adds the acceleration that cancels the
    airframe drag of the vehicle spec at the commanded velocity. world defaults to the
    mission's obstacles in calm air; guidance_hz: a whole fraction of 100 Hz; max_time_s
    bounds the path-following phase (default: 3x the nominal mission time + 30 s). finish:
    None ends the run when the mission completes; "land" then lands with the PX4-like Land
    task (until disarmed), "hold" holds the position for 2 s. progress(done_s, nominal_s) is
    called once a simulated second.
    """
    if finish not in (None, "land", "hold"):
        raise InProcessFlightError(f"finish must be 'land', 'hold' or None, got {finish!r}")
    check_controller(controller)
    if speed_m_s is not None and not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise InProcessFlightError(f"speed_m_s must be a finite number > 0, got {speed_m_s!r}")
    wall0 = time.perf_counter()
    path = compile_path(mission)
    core = SimCore(vehicle, world=world if world is not None else world_for_mission(mission),
                   seed=seed)  # fmt: skip
    ctrl = make_inprocess_controller(controller, vehicle, core.spec, path, mission, gains,
                                     feed_forward, drag_feed_forward)  # fmt: skip
    geometric = controller in GEOMETRIC
    yaw0 = yaw_of(quat_to_rot(core.truth.q_wxyz))
    reach_start(core, np.array(path.start_point, dtype=float), yaw0, settle)

    seq = Sequencer(path, sequencer_config)
    nominal_s = nominal_time_s(path, speed_m_s)
    limit_s = max_time_s if max_time_s is not None else 3.0 * nominal_s + 30.0
    schedule = list(mission.speed_schedule)
    trace = _Trace()
    t_follow0 = core.t_s
    state: dict[str, Any] = {"done": False, "next_report": 1.0, "first": True, "samples": 0}

    def set_speed(t_s: float, speed: float | None, ramp_s: float) -> None:
        seq.set_speed(speed, ramp_s, t_s=t_s)
        ctrl.live(t_s, ControlRequest(ControlKind.SET_SPEED, speed, ramp_s))

    def tick(t_s: float, est: VehicleState) -> Setpoint:
        state["samples"] += 1
        snap = snapshot_of(core, state["samples"])
        if state["first"]:
            state["first"] = False
            seq.step(est.pos_ned_m, t_s)
            ctrl.start(t_s, snap)
            if speed_m_s is not None:
                set_speed(t_s, speed_m_s, 2.0)
        while schedule and t_s - t_follow0 >= schedule[0].t_s:
            change = schedule.pop(0)
            set_speed(t_s, change.speed, change.ramp_s)
        g = seq.step(est.pos_ned_m, t_s)
        if ctrl.finished(t_s, g):
            state["done"] = True
        if progress is not None and t_s - t_follow0 >= state["next_report"]:
            state["next_report"] += 1.0
            progress(t_s - t_follow0, nominal_s)
        sp = ctrl.control(t_s, snap, g, g.vel_ned_m_s, yaw0)
        trace.add(core)
        return sp

    run_lockstep(core, tick, guidance_hz, limit_s, until=lambda: state["done"])
    follow_time_s = float(core.t_s - t_follow0)
    finish_flight(core, finish, yaw0)
    pos = np.array(trace.pos).reshape(-1, 3)
    cross = cross_track_m(path, pos)
    collision_events = [e for e in core.events if e.kind == "collision"]
    return FlightResult(
        controller=controller,
        vehicle=vehicle,
        speed_m_s=speed_m_s,
        feed_forward=bool(feed_forward and geometric),
        drag_feed_forward=bool(drag_feed_forward and geometric),
        completed=bool(state["done"]),
        follow_time_s=follow_time_s,
        sim_time_s=float(core.t_s),
        wall_time_s=time.perf_counter() - wall0,
        cross_track_rms_m=float(np.sqrt(np.mean(cross**2))) if len(cross) else math.nan,
        cross_track_max_m=float(cross.max()) if len(cross) else math.nan,
        collisions=int(core.collisions),
        landed=bool(core.landed and not core.armed),
        collision_events=collision_events,
        events=list(core.events),
        t_s=np.array(trace.t_s) - t_follow0,
        pos_ned_m=pos,
        vel_ned_m_s=np.array(trace.vel).reshape(-1, 3),
        cross_track_m=cross,
    )


# -- velocity commands ------------------------------------------------------------------------


@dataclass
class VelocityRunResult:
    """A velocity-command run: t_s [s] from the first command, the commanded and the true
    velocity [m/s NED] and the true position [m NED] at GUIDANCE_HZ."""

    controller: str
    vehicle: str
    t_s: np.ndarray = field(repr=False)
    vel_cmd_ned_m_s: np.ndarray = field(repr=False)
    vel_ned_m_s: np.ndarray = field(repr=False)
    pos_ned_m: np.ndarray = field(repr=False)
    collisions: int = 0


def fly_velocity_commands(
    vehicle: str,
    commands: Callable[[float], np.ndarray],
    duration_s: float,
    controller: str = "geometric",
    gains: GeometricGains | None = None,
    drag_feed_forward: bool = True,
    start_ned_m: tuple[float, float, float] = (0.0, 0.0, -1.5),
    world: World | None = None,
    seed: int = 0,
) -> VelocityRunResult:
    """Hover at start_ned_m, then fly commands(t) [m/s NED] (t from the first command) for
    duration_s with one of COMMAND_CONTROLLERS; the geometric controllers get no feed-forward other
    than the airframe drag at the command (drag_feed_forward)."""
    check_controller(controller, COMMAND_CONTROLLERS)
    core = SimCore(vehicle, world=world if world is not None else World(), seed=seed)
    yaw0 = yaw_of(quat_to_rot(core.truth.q_wxyz))
    reach_start(core, np.array(start_ned_m, dtype=float), yaw0)
    ctrl = make_inprocess_controller(controller, vehicle, core.spec, gains=gains,
                                     feed_forward=False,
                                     drag_feed_forward=drag_feed_forward)  # fmt: skip
    t0 = core.t_s
    cmds: list[np.ndarray] = []
    trace = _Trace()
    samples = [0]

    def tick(t_s: float, est: VehicleState) -> Setpoint:
        v_cmd = np.asarray(commands(t_s - t0), dtype=float)
        cmds.append(v_cmd)
        samples[0] += 1
        snap = snapshot_of(core, samples[0])
        if samples[0] == 1:
            ctrl.start(t_s, snap)
        sp = ctrl.control(t_s, snap, None, v_cmd, yaw0)
        trace.add(core)
        return sp

    run_lockstep(core, tick, GUIDANCE_HZ, duration_s)
    return VelocityRunResult(
        controller=controller,
        vehicle=vehicle,
        t_s=np.array(trace.t_s) - t0,
        vel_cmd_ned_m_s=np.array(cmds).reshape(-1, 3),
        vel_ned_m_s=np.array(trace.vel).reshape(-1, 3),
        pos_ned_m=np.array(trace.pos).reshape(-1, 3),
        collisions=int(core.collisions),
    )
