"""One coefficient-planner flight, lockstep in-process (the bench and the flight tests).

``fly(scenario, mode)`` flies a scenario (gcs.scenario: mission + world with range sensors
and moving obstacles + ``travel_planner`` settings) in one of four modes:

* ``pf+planner``: path following (the field as PX4 velocity setpoints) with the
  coefficient planner scaling eta_trav (gcs.offboard.guidance.planned_sequencer);
* ``pf``: path following without it;
* ``traj``: trajectory tracking (the thesis's baseline; position + velocity + acceleration
  setpoints from a reference moving in time);
* ``traj+planner``: trajectory tracking with the same distance rule on its time scaling.

The runner's pure GuidanceLoop is ticked at 50 Hz on SimCore (the controller straight on the
core, gcs.offboard.inprocess's lockstep loop); the sensors and the moving-obstacle contact
check are sampled from the true state after every tick (sim_bridge.sensors.suite) and reach
the planner as the GCS decodes them from MAVLink (gcs.offboard.sim_vehicle.scan_of_frame).
The vehicle takes off, holds over the path start with eta_trav 0 until ``start_s``, travels,
and the run ends at ``end_s``, at mission completion (then it lands), at a collision (the
world's "stop" policy) or when the planner asks to land or hold. Truth is recorded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from contract.setpoints import Setpoint
from contract.so3 import quat_to_rot, yaw_of
from gcs.mission.geometry import compile_path
from gcs.mission.sequencer import Sequencer
from gcs.offboard.controllers.timed_reference import TimedReference
from gcs.offboard.controllers.trajectory import TrajectoryController
from gcs.offboard.controllers.velocity import VelocityController
from gcs.offboard.guidance.guards import SafetyLimits
from gcs.offboard.guidance.guidance_loop import Action, GuidanceConfig, GuidanceLoop
from gcs.offboard.guidance.planned_sequencer import PlannedSequencer, PlannedTrajectoryController
from gcs.offboard.guidance.range_scan import RangeScan
from gcs.offboard.guidance.travel_planner import PlannerConfig, TravelPlanner
from gcs.offboard.inprocess import (
    Settle,
    align_to_outer_tick,
    cross_track_m,
    finish_flight,
    reach_start,
    run_lockstep,
    snapshot_of,
)
from gcs.offboard.runner import limits_from_mission
from gcs.offboard.sim_vehicle import scan_of_frame
from sim_bridge.control.cascade_gains import param_value
from sim_bridge.core import SimCore
from sim_bridge.sensors.suite import SensorSuite

MODES = ("pf+planner", "pf", "traj", "traj+planner")
GUIDANCE_HZ = 50.0
STOPPED_M_S = 0.05


@dataclass
class FlightTrace:
    """One flight: time series (t [s sim] from the release) and the figures of the table."""

    mode: str
    vehicle: str
    t: list[float] = field(default_factory=list)
    pos: list[tuple[float, float, float]] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    eta_trav: list[float] = field(default_factory=list)  # trajectory: rate x nominal speed
    cap: list[float] = field(default_factory=list)
    clearance: list[float] = field(default_factory=list)  # the planner's, along the path
    gap: list[float] = field(default_factory=list)  # true surface gap to the nearest obstacle
    forward_m: list[float] = field(default_factory=list)  # scanner bin 0 / rangefinder
    state: list[str] = field(default_factory=list)
    travelling: list[bool] = field(default_factory=list)  # following, not on a hover
    events: list[tuple[float, str, str]] = field(default_factory=list)
    collisions: int = 0
    ended_by: str = ""
    completed: bool = False

    def figures(self, path: Any) -> dict[str, Any]:
        """collisions, min_clearance_m (true surface gap), waiting_s (time stopped while
        travelling: following, not on a planned hover, before the end), follow_s, xte_rms_m
        / xte_max_m (truth to the path: the end-point overshoot counts), completed."""
        t = np.array(self.t)
        pos = np.array(self.pos).reshape(-1, 3)
        xte = cross_track_m(path, pos) if len(pos) else np.zeros(0)
        dt = np.diff(t, prepend=t[0]) if len(t) else np.zeros(0)
        sp = np.array(self.speed)
        moving_phase = np.array(self.travelling, dtype=bool)
        waiting = float(np.sum(dt[(sp < STOPPED_M_S) & moving_phase])) if len(t) else 0.0
        return {
            "mode": self.mode, "vehicle": self.vehicle, "collisions": self.collisions,
            "min_clearance_m": round(float(np.min(self.gap)), 3) if self.gap else None,
            "waiting_s": round(waiting, 2), "follow_s": round(float(t[-1]), 2) if len(t) else 0,
            "xte_rms_m": round(float(np.sqrt(np.mean(xte ** 2))), 4) if len(xte) else None,
            "xte_max_m": round(float(np.max(xte)), 4) if len(xte) else None,
            "completed": self.completed, "ended_by": self.ended_by,
        }


def _gap(world: Any, t: float, pos: Any, radius: float) -> float:
    best = math.inf
    for o in world.obstacles_at(t):
        best = min(best, o.distance_m(pos))
    return best - radius


def fly(scenario: Any, mode: str, vehicle: str | None = None, seed: int | None = None,
        planner: PlannerConfig | None = None, speed_m_s: float | None = None) -> FlightTrace:
    """Fly ``scenario`` in ``mode`` (module docstring); ``planner`` overrides the scenario's
    settings, ``speed_m_s`` the mission's planned speed (ramped in at the release)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    vehicle = vehicle or scenario.vehicle
    mission = scenario.mission
    world = scenario.world
    path = compile_path(mission)
    core = SimCore(vehicle, world=world, seed=scenario.seed if seed is None else seed)
    suite = SensorSuite(world, core.spec.radius_m, core.seed)
    yaw0 = yaw_of(quat_to_rot(core.truth.q_wxyz))
    reach_start(core, np.array(path.start_point, dtype=float), yaw0,
                Settle(pos_m=0.05, vel_m_s=0.05, hold_s=0.0, required=True,
                       by_t_s=scenario.start_s))
    cfg = planner or scenario.travel_planner or PlannerConfig()
    if cfg.response_s is None:  # the vehicle's velocity loop: 1 / MPC_XY_VEL_P_ACC
        cfg = replace(cfg, response_s=1.0 / param_value(core.params, "MPC_XY_VEL_P_ACC"))
    limits = limits_from_mission(mission, SafetyLimits())
    seq = Sequencer(mission)
    scans: list[RangeScan] = []
    st: dict[str, Any] = {"action": None, "samples": 1}

    def source() -> list[RangeScan]:
        out = list(scans)
        scans.clear()
        return out

    def on_action(kind: str) -> None:
        st["action"] = kind

    seqlike: Any = seq
    planned: Any = None
    if mode == "pf+planner":
        seqlike = planned = PlannedSequencer(seq, path, TravelPlanner(cfg), source, on_action)
        ctrl: Any = VelocityController()
    elif mode == "pf":
        ctrl = VelocityController()
    elif mode == "traj":
        ctrl = TrajectoryController(TimedReference(path), float(mission.defaults.speed))
    else:
        ctrl = planned = PlannedTrajectoryController(
            TimedReference(path), float(mission.defaults.speed), path, TravelPlanner(cfg),
            source, on_action)
    loop = GuidanceLoop(seqlike, ctrl, limits, GuidanceConfig(finish_action="land"))
    trace = FlightTrace(mode, vehicle)
    align_to_outer_tick(core)
    loop.start(core.t_s, snapshot_of(core, 1))
    loop.pause(0.0)
    released = [False]
    t_rel = scenario.start_s

    def tick(t: float, est: Any) -> Setpoint | None:
        if not released[0] and t >= t_rel - 1e-9:
            released[0] = True
            loop.resume(scenario.release_ramp_s)
            if speed_m_s is not None:
                loop.set_speed(speed_m_s, scenario.release_ramp_s)
        if t >= scenario.end_s - 1e-9:
            trace.ended_by = "end_s"
            return None
        if st["action"] is not None:
            trace.ended_by = f"planner: {st['action']}"
            return None
        st["samples"] += 1
        snap = snapshot_of(core, st["samples"])
        d = loop.tick(t, snap)
        if released[0]:
            _record(trace, t - t_rel, core, world, d.guidance, planned, suite, ctrl)
            g = d.guidance
            trace.travelling.append(d.phase.value == "follow" and g is not None
                                    and g.segment_kind != "hover" and not trace.completed)
        for e in d.events:
            if e.kind == "complete":
                trace.completed = True
        if d.action != Action.CONTINUE:
            trace.ended_by = d.reason
            return None
        return d.setpoint

    def after_step() -> None:
        frames = suite.update(core)
        if not frames:
            return
        est = core.estimate
        yaw = yaw_of(quat_to_rot(est.q_wxyz))
        v = est.vel_ned_m_s
        for f in frames:
            sc = scan_of_frame(f, core.t_s, yaw, est.pos_ned_m, math.hypot(v[0], v[1]))
            if sc is not None:
                scans.append(sc)

    run_lockstep(core, tick, GUIDANCE_HZ, after_step=after_step)
    if core.stop_requested and not trace.ended_by:
        trace.ended_by = "collision (simulator stop)"
    trace.collisions = int(core.collisions) + suite.collisions
    if planned is not None:
        p = planned.planner if hasattr(planned, "planner") else planned.core.planner
        trace.events = list(p.events)
    if not core.stop_requested and core.armed:
        finish_flight(core, "land" if st["action"] != "hold" else "hold", yaw0)
    return trace


def _record(trace: FlightTrace, t: float, core: SimCore, world: Any, g: Any, planned: Any,
            suite: SensorSuite, ctrl: Any) -> None:
    snap = core.snapshot()
    pos, vel = snap[1], snap[2]
    trace.t.append(t)
    trace.pos.append(tuple(pos))
    trace.speed.append(math.hypot(vel[0], vel[1]))
    if isinstance(ctrl, TrajectoryController):  # the reference's speed along the path
        scale = getattr(ctrl, "_scale", 1.0)
        trace.eta_trav.append(ctrl.rate * scale * ctrl.nominal_speed_m_s)
    else:
        trace.eta_trav.append(float(g.eta_trav) if g is not None else 0.0)
    out = None
    if planned is not None:
        core_ = planned if hasattr(planned, "planner") else planned.core
        out = core_.output
    trace.cap.append(out.cap_m_s if out is not None else math.inf)
    c = out.clearance_m if out is not None else None
    trace.clearance.append(math.inf if c is None else c)
    trace.state.append(out.state if out is not None else "")
    trace.gap.append(_gap(world, core.t_s, pos, core.spec.radius_m))
    fr = suite.latest.get("scanner") or suite.latest.get("rangefinder")
    trace.forward_m.append(fr.distances_m[0] if fr is not None else math.inf)
