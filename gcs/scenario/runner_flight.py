"""A scenario flown by the mission runner (gcs.offboard.runner) on any Vehicle.

The same MissionRunner that flies a real vehicle flies the scenario; only the Vehicle differs
(the in-process SimVehicle on a lockstep clock, or MAVSDK to the MAVLink simulator in real
time). The scenario's timeline becomes live controls: the runner is paused before it starts
(so the vehicle waits at the path start), resumed at ``start_s``, given the scheduled commands
and told to Hold at ``end_s``. Timeline times are the vehicle's (simulation) clock, read
through :class:`TransportHooks`; every trace row is stamped with it.

Used for the 'velocity' and 'trajectory' controllers; 'geometric' sends thrust and moments
the runner's Vehicle interface does not carry (see gcs.scenario.sim_adapter).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import Callable
from typing import Any, Protocol

from contract.setpoints import PositionSetpoint, VelocitySetpoint
from gcs.offboard.guidance.guidance_loop import Phase
from gcs.offboard.outcome import FlightOutcome
from gcs.offboard.runner import MissionRunner, RunnerConfig, RunnerStatus
from gcs.offboard.vehicle import Vehicle
from gcs.scenario.model import Scenario
from gcs.scenario.schedule import TimedAction, apply, timeline
from gcs.scenario.trace import Trace, TraceBuilder

log = logging.getLogger(__name__)

ProgressFn = Callable[[float, str], None]
RATE_HZ = 50.0
# Path following must have begun within this long after start_s [s], or the run is invalid.
LATE_START_TOLERANCE_S = 0.5


class ScenarioRunError(RuntimeError):
    """The run could not be carried out as the scenario says (not the scenario's outcome)."""


class TransportHooks(Protocol):
    """What differs between transports, besides the Vehicle.

    vehicle_time_s: the simulator's clock now [s] (None until known); wind_ned_m_s: the wind
    at that time [m/s]; poll_events: add the simulator's new events (collisions, estimator
    resets) to the trace; stop_requested: the simulator asks to end the run.
    """

    def vehicle_time_s(self) -> float | None: ...

    def wind_ned_m_s(self, t_s: float) -> Any: ...

    def poll_events(self, builder: TraceBuilder, t_s: float) -> None: ...

    def stop_requested(self) -> bool: ...


class _RunnerControls:
    """gcs.scenario.schedule.Controls over a MissionRunner."""

    def __init__(self, runner: MissionRunner):
        self.runner = runner

    def pause(self, ramp_s: float) -> None:
        self.runner.pause(ramp_s)

    def resume(self, ramp_s: float) -> None:
        self.runner.resume(ramp_s)

    def set_speed(self, speed_m_s: float | None, ramp_s: float) -> None:
        self.runner.set_speed(speed_m_s, ramp_s)  # type: ignore[arg-type]

    def reverse(self, ramp_s: float) -> None:
        self.runner.reverse(ramp_s)

    def reacquire(self, reason: str) -> None:
        if self.runner.loop is not None:
            self.runner.loop.sequencer.request_reacquire(reason)

    def hold(self) -> None:
        self.runner.hold()

    def land(self) -> None:
        self.runner.land()


def reference_point(decision: Any) -> tuple[Any, Any]:
    """(reference point, commanded velocity) of a runner Decision: a position setpoint's
    target (trajectory tracking, transit) or the path-following reference point x*."""
    sp = decision.setpoint
    g = decision.guidance
    if isinstance(sp, PositionSetpoint):
        return sp.pos_ned_m, sp.vel_ned_m_s
    ref = g.x_star if g is not None else None
    vel = sp.vel_ned_m_s if isinstance(sp, VelocitySetpoint) else None
    return ref, vel


async def fly_with_runner(
    scenario: Scenario,
    controller: str,
    vehicle: Vehicle,
    hooks: TransportHooks,
    config: RunnerConfig | None = None,
    progress: ProgressFn | None = None,
) -> Trace:
    """Fly ``scenario`` with ``controller`` ('velocity' | 'trajectory') on ``vehicle``."""
    if controller not in ("velocity", "trajectory"):
        raise ScenarioRunError(f"the mission runner flies 'velocity' or 'trajectory', "
                               f"not {controller!r}")
    cfg = config or RunnerConfig(rate_hz=RATE_HZ, controller=controller, wait_disarm=False,
                                 connect_timeout_s=10.0)
    builder = TraceBuilder()
    state: dict[str, Any] = {"ended_by": "", "follow_t": None, "released": None,
                             "seq_events": 0, "completed": False}
    runner: MissionRunner

    def vtime() -> float:
        t = hooks.vehicle_time_s()
        return math.nan if t is None else float(t)

    def on_tick(st: RunnerStatus) -> None:
        d = st.decision
        t = vtime()
        if d is None or math.isnan(t):
            return
        snap = vehicle.snapshot()
        g = d.guidance
        ref, vel = reference_point(d)
        builder.add(
            t, d.phase.value, snap.truth_pos_ned_m, snap.pos_ned_m, ref, vel,
            hooks.wind_ned_m_s(t),
            int(g.segment_index) if g is not None and d.phase != Phase.TRANSIT else -1,
            float(g.mission_progress) if g is not None and d.phase != Phase.TRANSIT else 0.0,
            float(g.eta_trav) if g is not None and d.phase != Phase.TRANSIT else 0.0,
        )
        if d.phase == Phase.FOLLOW and state["follow_t"] is None:
            state["follow_t"] = t
        for e in d.events:
            if e.kind == "complete":
                state["completed"] = True
            if e.kind in ("estimate-reset", "complete", "control", "start"):
                builder.event(t, e.kind, e.detail, snap.truth_pos_ned_m)
        seq = runner.loop.sequencer if runner.loop is not None else None
        if seq is not None and len(seq.events) > state["seq_events"]:
            for ev in seq.events[state["seq_events"]:]:
                if ev.kind in ("reacquire", "segment", "back", "hold_start"):
                    builder.event(t, ev.kind, ev.detail, snap.truth_pos_ned_m)
            state["seq_events"] = len(seq.events)
        hooks.poll_events(builder, t)
        if hooks.stop_requested() and not state["ended_by"]:
            state["ended_by"] = "simulator stop (collision)"
            runner.hold()
        if progress is not None:
            progress(t, d.phase.value)

    runner = MissionRunner(vehicle, scenario.mission, cfg, on_tick=on_tick)
    controls = _RunnerControls(runner)
    runner.pause(0.0)
    clock = vehicle.clock

    async def wait_until(t_s: float) -> None:
        while True:
            now = hooks.vehicle_time_s()
            if now is not None and now >= t_s - 1e-9:
                return
            await clock.sleep(0.05 if now is None else max(min(t_s - now, 0.25), 0.001))

    async def script() -> None:
        for act in timeline(scenario):
            await wait_until(act.t_s)
            if act.kind == "end":
                if not state["ended_by"]:
                    state["ended_by"] = "end_s"
                runner.hold()
                return
            if act.kind == "release":
                state["released"] = vtime()
            builder.event(vtime(), "schedule", act.describe(), builder.last_truth())
            _apply(act, controls, controller, scenario.release_ramp_s)

    task = asyncio.create_task(script(), name="scenario-script")
    try:
        summary = await runner.run()
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
    hooks.poll_events(builder, vtime())
    if summary.outcome == FlightOutcome.REFUSED:
        raise ScenarioRunError(f"the runner refused the flight: {summary.reason}")
    ended_by = state["ended_by"]
    if not ended_by:
        if state["completed"]:
            ended_by = "mission complete"
        elif "disarmed" in summary.reason:
            ended_by = "vehicle down"
        else:
            ended_by = f"{summary.outcome}: {summary.reason}"
    follow_t = state["follow_t"]
    late = follow_t is None or follow_t > scenario.start_s + LATE_START_TOLERANCE_S
    if late:
        when = "never" if follow_t is None else f"at t = {follow_t:.1f} s"
        hits = [f"{e.detail} at t = {e.t_s:.1f} s" for e in builder.events
                if e.kind == "collision"]
        raise ScenarioRunError(
            f"path following began {when}, not by start_s = {scenario.start_s:g} s "
            f"(runner: {summary.outcome}: {summary.reason}"
            + (f"; collisions: {', '.join(hits)}" if hits else "")
            + "); the vehicle was not at the path start in time: raise start_s"
        )
    released = state["released"]
    return builder.build(released_s=scenario.start_s if released is None else released,
                         ended_by=ended_by, completed=bool(state["completed"]),
                         outcome=f"{summary.outcome}: {summary.reason}")


def _apply(act: TimedAction, controls: _RunnerControls, controller: str,
           release_ramp: float) -> None:
    try:
        apply(act, controls, controller, release_ramp)
    except ValueError as exc:  # e.g. a set_speed above the safety limit
        raise ScenarioRunError(f"schedule at t = {act.t_s:g} s: {exc}") from exc
