"""Link loss during guidance: suspend, wait for the link, re-synchronise, resume or end.

When guidance stopped for missing telemetry or heartbeats, ``handle_link_loss`` stops
streaming and commands nothing (the vehicle's own failsafe takes over, as PX4's would:
COM_OF_LOSS_T then COM_OBL_RC_ACT, later COM_DL_LOSS_T then NAV_DLL_ACT) and reports phase
``link-lost`` (``link`` "degraded", then "lost" once no HEARTBEAT came for
``link_lost_after_s``). When a HEARTBEAT and a fresh position arrive again it re-reads mode,
armed and landed state: disarmed or on the ground ends the flight ("failsafe"); armed in the
air reports ``link-restored`` (resumable) and carries out the operator's decision
(``FlightContext.link_choice``, or ``after_link_restored``). Heartbeats without positions for
``telemetry_wait_s`` mean the estimate, not the link, is lost ("failsafe"); no link or no
decision within ``link_wait_s`` ends the flight "link-lost". Times [s] on the vehicle clock.
"""

from __future__ import annotations

import contextlib
import math

from contract.modes import FlightMode, LandedState
from gcs.offboard.flight_context import FlightContext
from gcs.offboard.guidance.guidance_loop import Action, Decision, Phase
from gcs.offboard.outcome import FlightEnd, FlightOutcome
from gcs.offboard.runner_status import RunnerPhase
from gcs.offboard.vehicle import VehicleError

FAILSAFE_TEXT = "the vehicle's failsafe has control (COM_OF_LOSS_T/COM_OBL_RC_ACT, NAV_DLL_ACT)"


def progress_text(ctx: FlightContext) -> str:
    """Where guidance stopped: "the transit phase" or "segment 2 (arc) 40 %"."""
    assert ctx.loop is not None
    st = ctx.loop.state
    phase = st.ended_from or st.phase
    g = st.last_guidance
    if phase == Phase.TRANSIT or g is None:
        return f"the {phase.value} phase"
    return (
        f"segment {int(g.segment_index)} ({g.segment_kind}) "
        f"{100.0 * float(g.segment_progress):.0f} %"
    )


async def handle_link_loss(ctx: FlightContext, d: Decision) -> FlightEnd | None:
    """Guidance stopped for missing telemetry or heartbeats: stop streaming, wait for the
    link, re-synchronise, offer resume. None: resume (offboard to be re-entered); else the
    flight outcome."""
    cfg = ctx.config
    vehicle = ctx.vehicle
    clock = vehicle.clock
    assert ctx.loop is not None
    t_stop = clock.now()
    where = progress_text(ctx)
    await vehicle.stop_streaming()
    ctx.link_status(
        RunnerPhase.LINK_LOST,
        "degraded",
        f"link-lost: {d.reason}; stopped streaming at {where}, {FAILSAFE_TEXT}",
        False,
    )
    deadline = None if cfg.link_wait_s is None else t_stop + cfg.link_wait_s
    declared = False
    t_hb_back: float | None = None
    while True:
        snap = vehicle.snapshot()
        now = clock.now()
        last_hb = snap.heartbeat_t_s if snap.heartbeat_t_s is not None else snap.mode_t_s
        hb_age = math.inf if last_hb is None else now - last_hb
        if hb_age > cfg.link_lost_after_s:
            t_hb_back = None
            if not declared:
                declared = True
                ctx.link_status(
                    RunnerPhase.LINK_LOST,
                    "lost",
                    f"link-lost: no HEARTBEAT from the autopilot for {hb_age:.1f} s "
                    f"(guidance stopped at {where}); {FAILSAFE_TEXT}",
                    False,
                )
        elif last_hb is not None and last_hb > t_stop:
            t_hb_back = last_hb if t_hb_back is None else t_hb_back
            fresh_pos = (
                snap.pos_t_s is not None
                and snap.pos_t_s > max(t_stop, t_hb_back - 1.0)
                and snap.position_age_s(now) < ctx.loop.config.stale_after_s
            )
            mode_fresh = snap.mode_t_s is not None and snap.mode_t_s > t_stop
            if fresh_pos and mode_fresh:
                return await _link_restored(ctx, t_stop, where)
            if not fresh_pos and now - t_hb_back > cfg.telemetry_wait_s:
                # heartbeats come, positions do not: the estimate is lost, not the link
                if snap.flight_mode == FlightMode.OFFBOARD:
                    with contextlib.suppress(VehicleError):
                        await vehicle.stop_offboard()
                ctx.set_phase(RunnerPhase.HOLDING, d.reason)
                return FlightOutcome.FAILSAFE, (
                    f"{d.reason}; heartbeats arrive but positions do not: stopped "
                    f"streaming, vehicle in {vehicle.snapshot().flight_mode.label}"
                )
        if deadline is not None and now > deadline:
            return FlightOutcome.LINK_LOST, (
                f"no link for {now - t_stop:.0f} s (limit {cfg.link_wait_s:g} s); "
                f"the vehicle's failsafe keeps control (last mode {snap.flight_mode.label})"
            )
        await clock.sleep(0.1)


async def _link_restored(ctx: FlightContext, t_stop: float, where: str) -> FlightEnd | None:
    """The link is back: report the vehicle's state, then do what the operator (or
    ``after_link_restored``) says. None: resume."""
    cfg = ctx.config
    vehicle = ctx.vehicle
    clock = vehicle.clock
    ctx.link_choice = None if cfg.after_link_restored == "wait" else cfg.after_link_restored
    deadline = None if cfg.link_wait_s is None else t_stop + cfg.link_wait_s
    reported = False
    while True:
        snap = vehicle.snapshot()
        now = clock.now()
        gap = now - t_stop
        state = (
            f"vehicle {snap.flight_mode.label}, {'armed' if snap.armed else 'disarmed'}, "
            f"{snap.landed_state.label.lower().replace('_', ' ')}"
        )
        if not snap.armed or snap.landed_state == LandedState.ON_GROUND:
            ctx.set_phase(RunnerPhase.DONE, f"link-restored: not resumable ({state})")
            return FlightOutcome.FAILSAFE, (
                f"link lost for {gap:.1f} s; on reconnection the {state} (its failsafe "
                "ended the flight)"
            )
        if snap.heartbeat_t_s is not None and not snap.link_ok(cfg.link_lost_after_s):
            return await handle_link_loss(
                ctx, Decision(now, None, Action.HOLD, "the link was lost again")
            )
        if not reported:
            reported = True
            ctx.link_status(
                RunnerPhase.LINK_RESTORED,
                "restored",
                f"link-restored: resumable ({state}; guidance stopped {gap:.1f} s ago at "
                f"{where}, mission progress kept): resume_after_link_loss() re-enters "
                "offboard and continues from where the vehicle is, or land / rtl / hold",
                True,
            )
        choice, ctx.link_choice = ctx.link_choice, None
        if choice == "resume":
            return None
        if choice in ("land", "rtl"):
            ctx.set_phase(RunnerPhase.LANDING, f"{choice} after the link loss")
            if choice == "land":
                await vehicle.land()
            else:
                await vehicle.return_to_launch()
            if cfg.wait_disarm:
                if not await ctx.wait_for_disarm():
                    return FlightOutcome.FAILED, (
                        f"{choice} after the link loss; not disarmed within "
                        f"{cfg.land_timeout_s:g} s"
                    )
                await ctx.wait_for(lambda s: s.landed_state == LandedState.ON_GROUND, 3.0)
            return FlightOutcome.ABORTED, f"operator requested {choice} after the link loss"
        if choice == "hold":
            ctx.set_phase(RunnerPhase.HOLDING, "hold after the link loss")
            if snap.flight_mode != FlightMode.HOLD:
                await vehicle.hold()
            return FlightOutcome.ABORTED, "operator requested hold after the link loss"
        if deadline is not None and now > deadline:
            return FlightOutcome.LINK_LOST, (
                f"link restored but no decision within {cfg.link_wait_s:g} s of the loss; "
                f"vehicle left in {snap.flight_mode.label}"
            )
        await clock.sleep(0.1)
