"""The scenario package's in-process simulation adapter: the one gcs.scenario module that
imports sim_bridge (worlds, the lockstep geometric flight, in-process hooks).

Two in-process ways to fly a scenario:

* 'velocity' and 'trajectory': the mission runner on a SimVehicle (SimCore + the PX4-like
  Autopilot on a lockstep clock), exactly the runner code that flies over MAVLink;
  :class:`SimHooks` gives it the simulator's clock, wind and events.
* 'geometric': the thesis architecture, the velocity field into the geometric controller
  (eq. 3.5) whose thrust and moments go straight into the hexa mixer. The runner's Vehicle
  interface carries velocity, position and rate setpoints but not thrust + moment, so this
  one flies on the direct in-process driver (gcs.offboard.inprocess: its takeoff and hold
  over the path start, its lockstep loop), ticking the same pure GuidanceLoop as the runner
  (estimator-reset re-acquisition, guards, finish hover) at 100 Hz with the registered
  'geometric' controller plug-in in it: it guards the velocity command, adds the field's
  rate (kept while the guards change V) and the airframe drag as feed-forward and returns
  f, M, which go to SimCore as they are (:func:`fly_geometric`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from contract.setpoints import Setpoint
from contract.so3 import quat_to_rot, yaw_of
from gcs.mission.geometry import compile_path
from gcs.mission.sequencer import Sequencer
from gcs.offboard.guidance.guards import SafetyLimits
from gcs.offboard.guidance.guidance_loop import (
    Action,
    ControlKind,
    GuidanceConfig,
    GuidanceLoop,
    Phase,
)
from gcs.offboard.inprocess import (
    GUIDANCE_HZ,
    InProcessFlightError,
    Settle,
    align_to_outer_tick,
    make_inprocess_controller,
    reach_start,
    run_lockstep,
    snapshot_of,
)
from gcs.offboard.runner import limits_from_mission
from gcs.scenario.model import Scenario
from gcs.scenario.runner_flight import ScenarioRunError
from gcs.scenario.schedule import apply, timeline
from gcs.scenario.trace import Trace, TraceBuilder
from sim_bridge.core import OUTER_HZ, SimCore
from sim_bridge.sih_plant import PlantFactory
from sim_bridge.world import World, WorldError, load_world, world_from_dict

__all__ = [
    "GEOMETRIC_HZ",
    "SimHooks",
    "World",
    "WorldError",
    "WorldWind",
    "fly_geometric",
    "load_world",
    "world_from_dict",
]

GEOMETRIC_HZ = GUIDANCE_HZ  # SimCore's outer-loop rate (100 Hz)
SETTLE_POS_M = 0.15  # the runner's transit tolerance (gcs.offboard.guidance.guidance_loop.Transit)
SETTLE_VEL_M_S = 0.1

ProgressFn = Callable[[float, str], None]


def _record_core_events(core: SimCore, builder: TraceBuilder, seen: list[int]) -> None:
    """Copy the simulator's new collision / estimator-reset events into the trace."""
    events = core.events
    for ev in events[seen[0] :]:
        if ev.kind in ("collision", "estimate_reset"):
            builder.event(ev.t_s, ev.kind, ev.detail, ev.position_ned_m)
    seen[0] = len(events)


class SimHooks:
    """TransportHooks over an in-process SimVehicle (its clock is the simulator's)."""

    def __init__(self, vehicle: Any):
        self.vehicle = vehicle
        self._seen = [0]

    def vehicle_time_s(self) -> float | None:
        return self.vehicle.clock.now()

    def wind_ned_m_s(self, t_s: float) -> Any:
        core = self.vehicle.core
        return None if core is None else core.wind_ned_m_s

    def poll_events(self, builder: TraceBuilder, t_s: float) -> None:
        if self.vehicle.core is not None:
            _record_core_events(self.vehicle.core, builder, self._seen)

    def stop_requested(self) -> bool:
        core = self.vehicle.core
        return bool(core is not None and core.stop_requested)


class WorldWind:
    """The wind a simulator with ``world`` and ``seed`` sees, replayed at its outer-loop
    rate (the MAVLink simulator does not report wind; the same seed gives the same gusts
    and turbulence). ``at(t_s)`` must be called with non-decreasing times."""

    def __init__(self, world: World, seed: int):
        self._field = world.make_wind(seed)
        self._dt = 1.0 / OUTER_HZ
        self._k = 0
        self._value = self._field.update(0.0, self._dt)

    def at(self, t_s: float) -> tuple[float, float, float]:
        """Wind air velocity [m/s NED] at simulation time t_s."""
        while (self._k + 1) * self._dt <= t_s + 1e-9:
            self._k += 1
            self._value = self._field.update(self._k * self._dt, self._dt)
        return self._value


class _LoopControls:
    """gcs.scenario.schedule.Controls over a GuidanceLoop (hold/land end the loop)."""

    def __init__(self, loop: GuidanceLoop):
        self.loop = loop

    def pause(self, ramp_s: float) -> None:
        self.loop.pause(ramp_s)

    def resume(self, ramp_s: float) -> None:
        self.loop.resume(ramp_s)

    def set_speed(self, speed_m_s: float | None, ramp_s: float) -> None:
        self.loop.set_speed(speed_m_s, ramp_s)

    def reverse(self, ramp_s: float) -> None:
        self.loop.reverse(ramp_s)

    def reacquire(self, reason: str) -> None:
        self.loop.sequencer.request_reacquire(reason)

    def hold(self) -> None:
        self.loop.abort(ControlKind.HOLD)

    def land(self) -> None:
        self.loop.abort(ControlKind.LAND)


def tracked_velocity(ctrl: Any, sp: Setpoint | None) -> Any:
    """The velocity [m/s NED] a tick commanded: a velocity or position setpoint's own, else
    the velocity the geometric controller tracked (after its velocity guards)."""
    if sp is None:
        return None
    vel = getattr(sp, "vel_ned_m_s", None)
    return vel if vel is not None else ctrl.tracked_vel_ned_m_s


def fly_geometric(scenario: Scenario, seed: int, progress: ProgressFn | None = None,
                  plant: PlantFactory | None = None) -> Trace:
    """Fly ``scenario`` with the geometric controller (f, M to the mixer), lockstep on the
    direct in-process driver (gcs.offboard.inprocess); `plant` as SimCore's."""
    mission = scenario.mission
    path = compile_path(mission)
    core = SimCore(scenario.vehicle, world=scenario.world, seed=seed, plant=plant)
    builder = TraceBuilder()
    seen = [0]
    start = np.array(path.start_point, dtype=float)
    yaw0 = yaw_of(quat_to_rot(core.truth.q_wxyz))
    settle = Settle(pos_m=SETTLE_POS_M, vel_m_s=SETTLE_VEL_M_S, hold_s=0.0,
                    required=True, by_t_s=scenario.start_s)  # fmt: skip
    try:
        reach_start(core, start, yaw0, settle)
    except InProcessFlightError as exc:
        if "takeoff" in str(exc):
            raise ScenarioRunError(str(exc)) from exc
        raise ScenarioRunError(
            f"the vehicle had not settled over the path start by start_s = "
            f"{scenario.start_s:g} s (t = {core.t_s:.1f} s): raise start_s"
        ) from exc

    limits = limits_from_mission(mission, SafetyLimits())
    seq = Sequencer(mission)
    ctrl = make_inprocess_controller("geometric", scenario.vehicle, core.spec, path, mission,
                                     limits=limits, field_ff_when_guarded=True)  # fmt: skip
    loop = GuidanceLoop(seq, ctrl, limits, GuidanceConfig(finish_action=mission.finish))
    controls = _LoopControls(loop)
    loop.pause(0.0)
    samples = [1]
    align_to_outer_tick(core)
    loop.start(core.t_s, snapshot_of(core, samples[0]))
    acts = timeline(scenario)
    st: dict[str, Any] = {
        "released": None,
        "ended_by": "",
        "completed": False,
        "outcome": "",
        "seq_seen": 0,
        "t": core.t_s,
        "phase": "",
    }

    def tick(t: float, est: Any) -> Setpoint | None:
        while acts and t >= acts[0].t_s - 1e-9:
            act = acts.pop(0)
            if act.kind == "end":
                st["ended_by"] = "end_s"
                return None
            if act.kind == "release":
                st["released"] = t
            builder.event(t, "schedule", act.describe(), builder.last_truth())
            try:
                apply(act, controls, "geometric", scenario.release_ramp_s)
            except ValueError as exc:
                raise ScenarioRunError(f"schedule at t = {act.t_s:g} s: {exc}") from exc
        samples[0] += 1
        snap = snapshot_of(core, samples[0])
        d = loop.tick(t, snap)
        g = d.guidance
        in_path = g is not None and d.phase != Phase.TRANSIT
        builder.add(
            t,
            d.phase.value,
            snap.truth_pos_ned_m,
            snap.pos_ned_m,
            g.x_star if g is not None else None,
            tracked_velocity(ctrl, d.setpoint),
            core.wind_ned_m_s,
            int(g.segment_index) if in_path else -1,
            float(g.mission_progress) if in_path else 0.0,
            float(g.eta_trav) if in_path else 0.0,
        )
        for e in d.events:
            if e.kind == "complete":
                st["completed"] = True
            if e.kind in ("estimate-reset", "complete", "control", "start"):
                builder.event(t, e.kind, e.detail, snap.truth_pos_ned_m)
        for ev in seq.events[st["seq_seen"] :]:
            if ev.kind in ("reacquire", "segment", "back", "hold_start"):
                builder.event(t, ev.kind, ev.detail, snap.truth_pos_ned_m)
        st["seq_seen"] = len(seq.events)
        if d.action != Action.CONTINUE:
            st["outcome"] = f"{d.action.value}: {d.reason}"
            if d.reason == "mission complete":
                st["ended_by"] = "mission complete"
            elif "disarmed" in d.reason:
                st["ended_by"] = "vehicle down"
            else:
                st["ended_by"] = d.reason
            return None
        st["t"], st["phase"] = t, d.phase.value
        return d.setpoint

    def after_step() -> None:
        _record_core_events(core, builder, seen)
        if progress is not None and not core.stop_requested and int(core.t_s) != int(st["t"]):
            progress(core.t_s, st["phase"])

    run_lockstep(core, tick, GEOMETRIC_HZ, after_step=after_step)
    if not st["ended_by"] and core.stop_requested:
        st["ended_by"] = "simulator stop (collision)"
    _record_core_events(core, builder, seen)
    outcome = st["outcome"] or st["ended_by"]
    released = st["released"]
    return builder.build(
        released_s=released if released is not None else scenario.start_s,
        ended_by=st["ended_by"],
        completed=st["completed"],
        outcome=outcome,
    )


def _nonzero(v: Any) -> bool:
    return any(abs(float(x)) > 1e-12 for x in v)


def disturbance_sources(scenario: Scenario) -> list[tuple[str, float, float]]:
    """(kind, start_s, end_s) of everything that disturbs the flight: wind ('wind'),
    estimate offsets and invalid windows ('estimate'), sensor faults ('sensor') and
    scheduled commands ('command'); end_s is inf for what never ends."""
    from sim_bridge.world import ConstantWind, DrydenTurbulence, GustWind, StepWind

    world = scenario.world
    out: list[tuple[str, float, float]] = []
    for w in world.wind:
        if isinstance(w, ConstantWind) and _nonzero(w.vel_ned_m_s):
            out.append(("wind", 0.0, math.inf))
        elif isinstance(w, StepWind):
            for k, (t0, vel) in enumerate(w.steps):
                if _nonzero(vel):
                    t1 = w.steps[k + 1][0] if k + 1 < len(w.steps) else math.inf
                    out.append(("wind", t0, t1))
        elif isinstance(w, GustWind) and _nonzero(w.amplitude_ned_m_s):
            out.append(("wind", w.t_start_s, w.t_start_s + w.duration_s))
        elif isinstance(w, DrydenTurbulence) and _nonzero(w.sigma_m_s):
            out.append(("wind", w.t_start_s, math.inf if w.t_end_s is None else w.t_end_s))
    est = world.estimation
    for o in est.offsets:
        if _nonzero(o.offset_ned_m):
            out.append(("estimate", o.t_start_s, math.inf if o.t_end_s is None else o.t_end_s))
    for win in est.invalid:
        out.append(("estimate", win.t_start_s, math.inf if win.t_end_s is None else win.t_end_s))
    for f in world.sensor_faults:
        w = f.window
        out.append(("sensor", w.t_start_s, math.inf if w.t_end_s is None else w.t_end_s))
    for e in scenario.schedule:
        out.append(("command", e.t_s, e.t_s))
    return out


def disturbance_window(scenario: Scenario) -> tuple[float, float] | None:
    """[start, end] of the disturbance [s]: the scenario's own ``disturbance`` if given, else
    from the first source's start to the last finite end (None: no disturbance, or none
    that ends)."""
    if scenario.disturbance is not None:
        return scenario.disturbance
    src = disturbance_sources(scenario)
    ends = [b for _, _, b in src if math.isfinite(b)]
    if not src or not ends:
        return None
    return (min(a for _, a, _ in src), max(ends))


def disturbance_labels(scenario: Scenario) -> tuple[str, str]:
    """Words for the start and end of the disturbance in the figures."""
    kinds = {k for k, _, _ in disturbance_sources(scenario)}
    if kinds == {"wind"}:
        return ("wind on", "wind off")
    if kinds == {"estimate"}:
        return ("estimate wrong", "estimate corrected")
    if kinds == {"command"}:
        return ("first command", "last command")
    return ("disturbance starts", "disturbance ends")
