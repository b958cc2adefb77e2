"""The mission runner: fly one mission on any Vehicle, with live controls and a flight record.

    runner = MissionRunner(vehicle, "examples/line-hover-circle-hover-line.json")
    summary = await runner.run()          # FlightSummary; never raises for flight outcomes

Phases: preflight (mission validation, geofence and speed check of the whole path, vehicle
health) -> arm -> takeoff to the path start's altitude -> offboard entry with an initial
setpoint stream -> guidance task (transit to the path start, path following, finish hover)
-> finish (land and wait for disarm, or hold, per the mission) -> summary.

The guidance task ticks ``GuidanceLoop`` at ``rate_hz`` on the vehicle's clock and sends each
setpoint. A watchdog independent of the event loop (``Clock.start_monitor``: a thread in real
time, a step hook in lockstep simulation) commands Hold through ``vehicle.emergency_hold()``
when no tick completes within one period + ``watchdog_margin_s``: MAVSDK would otherwise keep
re-sending the last setpoint forever.

Live controls (``pause``, ``resume``, ``reverse``, ``set_speed``, ``hold``, ``land``, ``rtl``)
may be called at any time from the event loop's thread (CLI, web app, scenario scripts) and
take effect at the next tick. ``on_tick`` (optional) is called after every tick with a
``RunnerStatus``; ``status`` holds the latest one.

Link loss. When the position stops (``hold_after_s`` without a sample) or no HEARTBEAT came
from the autopilot for ``link_lost_after_s`` (3.5 s; a radio's RADIO_STATUS does not count),
the guidance loop is suspended, not failed: the runner stops streaming and commands nothing
(``vehicle.stop_streaming``), so the vehicle's own failsafe takes over as PX4's would
(COM_OF_LOSS_T then COM_OBL_RC_ACT, later COM_DL_LOSS_T then NAV_DLL_ACT). Status: phase
``link-lost`` (``link`` "degraded" until the heartbeat rule declares "lost"). Live controls
are refused at once with the reason meanwhile (``LinkLostError``), never queued. When a
HEARTBEAT and a position sample arrive again the runner re-reads mode, armed and landed state
(the sequencer kept the mission progress) and, with the vehicle armed in the air, reports
phase ``link-restored`` with the message "link-restored: resumable (...)". The operator then
calls ``resume_after_link_loss()`` (or ``resume()``): offboard is re-entered and the mission
continues from where the vehicle is (the field converges from there); or ``land``, ``rtl``,
``hold``. ``RunnerConfig.after_link_restored`` can take that decision in advance, and
``link_wait_s`` bounds the wait (outcome "link-lost", the vehicle left to its failsafe). If
heartbeats arrive but positions do not, the estimate (not the link) is lost: the flight ends
with "failsafe" as before.

The runner composes small collaborators that share one ``FlightContext`` (status, events,
pending abort): ``preflight`` (mission, geofence and vehicle checks, the guidance loop),
``phases`` (arm and take off, offboard entry, finish), ``live_controls`` (the operator's
commands), ``watchdog``, ``link_loss`` (suspend, re-synchronise, resume) and ``tick_row`` (the
record row and status of each tick). Outcomes are ``FlightOutcome`` values.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from contract.modes import FlightMode, LandedState
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath
from gcs.mission.model import Mission
from gcs.offboard.flight_context import FlightContext
from gcs.offboard.guidance.guards import SafetyLimits
from gcs.offboard.guidance.guidance_loop import Action, Decision, GuidanceLoop, Transit
from gcs.offboard.link_loss import handle_link_loss
from gcs.offboard.live_controls import LinkLostError, LiveControls
from gcs.offboard.outcome import FlightEnd, FlightOutcome
from gcs.offboard.phases import abort_before_guidance, arm_and_take_off, enter_offboard, finish
from gcs.offboard.preflight import (
    PreflightError,
    build_guidance_loop,
    check_path,
    check_vehicle,
    limits_from_mission,
    prepare_mission,
)
from gcs.offboard.record import FlightRecorder, FlightSummary
from gcs.offboard.runner_config import AFTER_LINK_RESTORED, RunnerConfig
from gcs.offboard.runner_status import RunnerPhase, RunnerStatus
from gcs.offboard.tick_row import TickRowBuilder, tick_status
from gcs.offboard.vehicle import Vehicle, VehicleError
from gcs.offboard.watchdog import Watchdog

__all__ = [
    "AFTER_LINK_RESTORED",
    "FlightOutcome",
    "LinkLostError",
    "MissionRunner",
    "PreflightError",
    "RunnerConfig",
    "RunnerPhase",
    "RunnerStatus",
    "check_path",
    "limits_from_mission",
]

log = logging.getLogger(__name__)


class MissionRunner:
    """Flies one mission on one Vehicle (see the module docstring).

    mission: a validated Mission, or a path to a mission file (loaded and validated in
    preflight). on_tick: called with a RunnerStatus after every guidance tick and phase change.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        mission: Mission | str | Path,
        config: RunnerConfig | None = None,
        on_tick: Callable[[RunnerStatus], None] | None = None,
    ):
        self.vehicle = vehicle
        self.config = config or RunnerConfig()
        self._ctx = FlightContext(vehicle, self.config, on_tick)
        self._controls = LiveControls(self._ctx)
        self._mission_src = mission
        self.mission: Mission | None = mission if isinstance(mission, Mission) else None
        self.limits: SafetyLimits | None = None
        self.guidance_task: asyncio.Task | None = None
        self.watchdog: Watchdog | None = None
        self.recorder: FlightRecorder | None = None
        self._rows: TickRowBuilder | None = None
        self._stop_monitor: Callable[[], None] | None = None

    # -- state the collaborators share --------------------------------------------------------
    @property
    def on_tick(self) -> Callable[[RunnerStatus], None] | None:
        """Called with the RunnerStatus after every tick and phase change (None: nobody)."""
        return self._ctx.on_tick

    @on_tick.setter
    def on_tick(self, fn: Callable[[RunnerStatus], None] | None) -> None:
        self._ctx.on_tick = fn

    @property
    def status(self) -> RunnerStatus:
        """What the runner is doing now."""
        return self._ctx.status

    @property
    def path(self) -> CompiledPath | None:
        """The compiled mission path (None before ``prepare``)."""
        return self._ctx.path

    @property
    def loop(self) -> GuidanceLoop | None:
        """The guidance loop (None before ``prepare``)."""
        return self._ctx.loop

    # -- live controls (see gcs.offboard.live_controls) ---------------------------------------
    @property
    def controls(self) -> LiveControls:
        """The live controls (the coefficient planner: enable_travel_planner, planner_override)."""
        return self._controls

    def pause(self, ramp_s: float = 1.0) -> None:
        """eta_trav to 0 over ramp_s [s]: the vehicle stops on the path and holds there."""
        self._controls.pause(ramp_s)

    def resume(self, ramp_s: float = 1.0) -> None:
        """Continue after pause (after a link loss: ``resume_after_link_loss``)."""
        self._controls.resume(ramp_s)

    def resume_after_link_loss(self) -> None:
        """Once the status says "link-restored: resumable": re-enter offboard and continue the
        mission from where the vehicle is. LinkLostError (with the reason) at any other time."""
        self._controls.resume_after_link_loss()

    def reverse(self, ramp_s: float = 1.0) -> None:
        """Fly the path backwards (again: forwards)."""
        self._controls.reverse(ramp_s)

    def set_speed(self, speed_m_s: float, ramp_s: float = 1.0) -> None:
        """Traversal speed eta_trav [m/s] reached over ramp_s [s] (negative: backwards)."""
        self._controls.set_speed(speed_m_s, ramp_s)

    def hold(self) -> None:
        """Abort to Hold (the autopilot holds position)."""
        self._controls.hold()

    def land(self) -> None:
        """Abort and land where the vehicle is."""
        self._controls.land()

    def rtl(self) -> None:
        """Abort and return to launch."""
        self._controls.rtl()

    # -- preflight ----------------------------------------------------------------------------
    def prepare(self) -> None:
        """Load and validate the mission, compile the path and check it against the limits
        (PreflightError naming the segment). No vehicle I/O."""
        source = self.mission if self.mission is not None else self._mission_src
        self.mission, path, self.limits = prepare_mission(source, self.config)
        self._ctx.path = path
        loop = build_guidance_loop(self.mission, path, self.limits, self.config)
        self._ctx.loop = loop
        self._controls.attach(loop)

    # -- the flight ---------------------------------------------------------------------------
    async def run(self) -> FlightSummary:
        """Fly the mission; returns the FlightSummary (outcome and reason say how it went)."""
        ctx = self._ctx
        outcome, reason = FlightOutcome.FAILED, ""
        clock = self.vehicle.clock
        try:
            ctx.set_phase(RunnerPhase.PREFLIGHT, "checking mission and vehicle")
            try:
                if self._ctx.loop is None:  # FlightService prepares it off the event loop
                    self.prepare()
                await self.vehicle.connect(self.config.connect_timeout_s)
                assert self.path is not None and self.limits is not None
                snap = await check_vehicle(ctx, self.path, self.limits)
            except (PreflightError, VehicleError) as e:
                outcome, reason = FlightOutcome.REFUSED, str(e)
                ctx.event(clock.now(), "refused", reason)
                return self.summarize(outcome, reason)
            self.recorder = FlightRecorder(self.config.record_path)
            outcome, reason = await self._fly(snap)
        except asyncio.CancelledError:
            outcome, reason = FlightOutcome.ABORTED, "runner cancelled"
            ctx.safe_hold_sync()
            raise
        except VehicleError as e:
            outcome, reason = FlightOutcome.FAILED, str(e)
            await ctx.safe_hold()
        finally:
            self._stop_watchdog()
            if self.guidance_task is not None and not self.guidance_task.done():
                self.guidance_task.cancel()
            if self.recorder is not None:
                self.recorder.close()
            ctx.set_phase(RunnerPhase.DONE, f"{outcome}: {reason}")
        return self.summarize(outcome, reason)

    async def _fly(self, snap: VehicleSnapshot) -> FlightEnd:
        ctx = self._ctx
        assert self.path is not None and self.loop is not None
        flying = snap.armed and snap.landed_state == LandedState.IN_AIR
        target_alt = max(-float(self.path.start_point[2]), self.config.min_takeoff_alt_m)
        if not flying:
            ended = await arm_and_take_off(ctx, target_alt)
            if ended is not None:
                return ended
        if ctx.abort is not None:
            return await abort_before_guidance(ctx)
        entered = await enter_offboard(ctx)
        if entered is not None:
            return entered
        return await self._supervise()

    async def _supervise(self) -> FlightEnd:
        """Run guidance (again after each link loss the operator resumes from), then carry out
        its final action."""
        ctx = self._ctx
        clock = self.vehicle.clock
        assert self.loop is not None and self.path is not None
        self.loop.start(clock.now(), self.vehicle.snapshot(), self._transit_from_here())
        while True:
            result = await self._guide()
            if isinstance(result, tuple):
                return result
            if not (result.action == Action.HOLD and self.loop.resumable):
                return await finish(ctx, result)
            ended = await handle_link_loss(ctx, result)
            if ended is not None:
                return ended
            entered = await enter_offboard(ctx, "re-entering offboard after the link loss")
            if entered is not None:
                return entered
            self.loop.resume_after_suspend(
                clock.now(), self.vehicle.snapshot(), self._transit_from_here()
            )
            ctx.event(clock.now(), "link", "resumed: following again from where the vehicle is")

    def _transit_from_here(self) -> Transit:
        assert self.path is not None
        snap = self.vehicle.snapshot()
        assert snap.pos_ned_m is not None
        return Transit(
            np.asarray(snap.pos_ned_m),
            np.asarray(self.path.start_point),
            self.config.transit_speed_m_s,
            self.vehicle.clock.now(),
            snap.yaw_rad if snap.yaw_rad is not None else 0.0,
        )

    # -- guidance task and watchdog -----------------------------------------------------------
    def _on_watchdog(self, now_s: float, gap_s: float) -> None:
        assert self.watchdog is not None
        self._ctx.event(
            now_s,
            "watchdog",
            f"no guidance tick for {gap_s:.3f} s (deadline {self.watchdog.deadline_s:.3f} "
            "s): commanding Hold",
        )
        try:
            self.vehicle.emergency_hold()
        except Exception:
            log.exception("watchdog: emergency hold failed")
        self._ctx.event(self.vehicle.clock.now(), "watchdog", "Hold commanded")

    def _stop_watchdog(self) -> None:
        if self.watchdog is not None:
            self.watchdog.disarm()
        stop, self._stop_monitor = self._stop_monitor, None
        if stop is not None:
            stop()

    async def _guide(self) -> Decision | FlightEnd:
        """Start watchdog + guidance task and wait for it: its final Decision, or the outcome
        when it died (the watchdog commanded Hold)."""
        ctx = self._ctx
        cfg = self.config
        clock = self.vehicle.clock
        period = 1.0 / cfg.rate_hz
        watchdog = self.watchdog = Watchdog(period + cfg.watchdog_margin_s, self._on_watchdog)
        watchdog.arm(clock.now())
        self._stop_monitor = clock.start_monitor(min(period, 0.02), watchdog.check)
        self.guidance_task = asyncio.create_task(self._guidance(), name="gcs-guidance")
        await asyncio.wait({self.guidance_task})
        task = self.guidance_task
        if task.cancelled() or task.exception() is not None:
            why = "cancelled" if task.cancelled() else f"crashed: {task.exception()!r}"
            ctx.event(clock.now(), "guidance", f"guidance task {why}")
            # The watchdog (not this coroutine) must catch it: wait for it to trip.
            await ctx.wait_for(lambda s: watchdog.tripped, watchdog.deadline_s + 2.0, poll_s=0.02)
            self._stop_watchdog()
            if watchdog.tripped:
                await ctx.wait_for(lambda s: s.flight_mode == FlightMode.HOLD, 3.0)
                return FlightOutcome.FAILSAFE, (
                    f"guidance task {why}; watchdog commanded Hold after "
                    f"{watchdog.gap_s:.2f} s without a tick"
                )
            await ctx.safe_hold()
            return FlightOutcome.FAILSAFE, f"guidance task {why}; runner commanded Hold"
        decision: Decision = task.result()
        self._stop_watchdog()
        if watchdog.tripped:
            assert watchdog.gap_s is not None
            await ctx.wait_for(lambda s: s.flight_mode == FlightMode.HOLD, 3.0)
            return FlightOutcome.FAILSAFE, (
                f"guidance loop missed its deadline by "
                f"{watchdog.gap_s - period:.2f} s; watchdog commanded Hold"
            )
        return decision

    async def _guidance(self) -> Decision:
        """The guidance task: tick, send, record, until the loop returns an action."""
        cfg = self.config
        clock = self.vehicle.clock
        loop = self.loop
        watchdog = self.watchdog
        assert loop is not None and watchdog is not None and self.recorder is not None
        period = 1.0 / cfg.rate_hz
        t_next = clock.now()
        seen = -1
        while True:
            await clock.sleep_until(t_next)
            # Telemetry queued meanwhile (e.g. after a stall) reaches the snapshot first.
            await asyncio.sleep(0)
            if watchdog.tripped:
                return replace(
                    loop.tick(clock.now(), self.vehicle.snapshot()),
                    action=Action.HOLD,
                    reason="watchdog tripped",
                )
            now = clock.now()
            snap = self.vehicle.snapshot()
            if snap.heartbeat_t_s is not None and not snap.link_ok(cfg.link_lost_after_s, now):
                decision = loop.suspend(
                    now,
                    f"no HEARTBEAT from the autopilot for {snap.heartbeat_age_s(now):.2f} s "
                    f"(limit {cfg.link_lost_after_s:g} s)",
                )
            else:
                decision = loop.tick(now, snap)
            if decision.setpoint is not None and not watchdog.tripped:
                await self.vehicle.send_setpoint(decision.setpoint)
            t_sent = clock.now()
            watchdog.feed(t_sent)
            self._record(now, t_next, t_sent, snap, decision)
            if decision.action != Action.CONTINUE:
                watchdog.disarm()
                return decision
            t_next += period
            # (A lockstep clock samples telemetry at tick times already: nothing to lock.)
            lead = None if getattr(clock, "lockstep", False) else cfg.phase_lock_lead_s
            if lead is not None and snap.pos_t_s is not None and snap.position_samples != seen:
                # Phase lock: move the next tick towards just after the next expected sample.
                seen = snap.position_samples
                err = (snap.pos_t_s + period + lead) - t_next
                err = (err + 0.5 * period) % period - 0.5 * period
                t_next += cfg.phase_lock_gain * err
            if t_next < clock.now() - period:
                t_next = clock.now()  # fell behind by more than a period: skip, don't burst

    def _record(
        self, now: float, deadline: float, t_sent: float, snap: VehicleSnapshot, d: Decision
    ) -> None:
        """Write the tick's record row, log its events and report the status."""
        ctx = self._ctx
        assert self.recorder is not None and self.path is not None and self.loop is not None
        if self._rows is None:
            self._rows = TickRowBuilder(self.path)
        row = self._rows.build(now, deadline, t_sent, snap, d)
        self.recorder.write(row)
        for e in d.events:
            ctx.events.append((e.t_s, e.kind, e.detail))
        ctx.status = tick_status(row, d, snap, now, len(self.path), self.loop.state.paused)
        if self._controls.planned is not None:
            ctx.status = replace(ctx.status, travel_planner=self._controls.travel_planner_status())
        ctx.report()

    def summarize(self, outcome: FlightOutcome | str, reason: str) -> FlightSummary:
        """The FlightSummary so far with this outcome and reason (also after a cancel)."""
        resets = self.loop.state.resets if self.loop is not None else 0
        events = sorted(self._ctx.events, key=lambda e: e[0])
        outcome = FlightOutcome(outcome)
        if self.recorder is not None:
            s = self.recorder.summary(outcome, reason, events, resets)
        else:
            s = FlightSummary(outcome=outcome, reason=reason, events=events, estimate_resets=resets)
        snap = self.vehicle.snapshot()
        s.landed = snap.landed_state == LandedState.ON_GROUND
        s.disarmed = not snap.armed
        return s
