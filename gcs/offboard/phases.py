"""The flight phases around guidance: arm and take off, enter offboard, finish, and an abort
before guidance runs.

Each phase reports itself on the flight's status (``FlightContext.set_phase``) and returns
None when the flight goes on, or how it ended (``FlightEnd``: outcome and reason). Frames:
local NED [m]; altitudes are up-positive metres above home; times [s] on the vehicle clock.
"""

from __future__ import annotations

import logging
from dataclasses import replace

from contract.modes import FlightMode, LandedState
from contract.setpoints import PositionSetpoint
from contract.telemetry import VehicleSnapshot
from gcs.offboard.confirm import CONFIRM_TIMEOUT_S, heard_enough, vehicle_says
from gcs.offboard.flight_context import FlightContext
from gcs.offboard.guidance.guidance_loop import Action, ControlKind, Decision
from gcs.offboard.outcome import FlightEnd, FlightOutcome
from gcs.offboard.runner_status import RunnerPhase
from gcs.offboard.vehicle import VehicleError

log = logging.getLogger("gcs.offboard.runner")


async def arm_and_take_off(ctx: FlightContext, target_alt_m: float) -> FlightEnd | None:
    """Arm, take off to target_alt_m [m above home] and wait until there and settled
    (``takeoff_tolerance_m``, vertical speed < 0.3 m/s, not on the ground). On timeout land
    and fail; an operator abort meanwhile is carried out (``abort_before_guidance``)."""
    cfg = ctx.config
    ctx.set_phase(RunnerPhase.ARMING, "arming")
    clock = ctx.vehicle.clock
    t_arm = clock.now()
    heartbeats0 = ctx.vehicle.snapshot().heartbeats
    await ctx.vehicle.arm()
    ctx.set_phase(RunnerPhase.TAKEOFF, f"taking off to {target_alt_m:.2f} m")
    await ctx.vehicle.takeoff(target_alt_m)

    def there(s: VehicleSnapshot) -> bool:
        return (
            s.pos_ned_m is not None
            and abs(-s.pos_ned_m[2] - target_alt_m) <= cfg.takeoff_tolerance_m
            and s.vel_ned_m_s is not None
            and abs(s.vel_ned_m_s[2]) < 0.3
            and s.landed_state != LandedState.ON_GROUND
        )

    # Believe telemetry, not the ACK: a vehicle that is not armed CONFIRM_TIMEOUT_S after
    # the arm, with heartbeats heard since (gcs.offboard.confirm.heard_enough), was refused
    # late or undone: that ends the wait at once with the vehicle's reason.
    def undone(s: VehicleSnapshot) -> bool:
        return not s.armed and heard_enough(s, heartbeats0, clock.now() - t_arm,
                                            CONFIRM_TIMEOUT_S)

    up = await ctx.wait_for(lambda s: there(s) or undone(s), cfg.takeoff_timeout_s)
    if up is not None and there(up):
        return None
    if up is not None:
        raise VehicleError("arm", "accepted, but telemetry shows the vehicle disarmed "
                                  f"{clock.now() - t_arm:.1f} s later"
                                  + vehicle_says(ctx.vehicle, t_arm))
    if ctx.abort is not None:
        return await abort_before_guidance(ctx)
    s = ctx.vehicle.snapshot()
    alt = -s.pos_ned_m[2] if s.pos_ned_m is not None else float("nan")
    await ctx.safe_land()
    return FlightOutcome.FAILED, (
        f"takeoff did not reach {target_alt_m:.2f} m within "
        f"{cfg.takeoff_timeout_s:g} s (at {alt:.2f} m); landing"
    )


async def enter_offboard(
    ctx: FlightContext, message: str = "entering offboard"
) -> FlightEnd | None:
    """Stream a hold-here setpoint for ``offboard_stream_s``, switch to offboard (up to three
    attempts) and wait for a heartbeat reporting OFFBOARD (``offboard_timeout_s``); None when
    in."""
    cfg = ctx.config
    vehicle = ctx.vehicle
    clock = vehicle.clock
    ctx.status = replace(ctx.status, link="ok", resumable=False)
    ctx.set_phase(RunnerPhase.OFFBOARD, message)
    snap = vehicle.snapshot()
    assert snap.pos_ned_m is not None
    hold_sp = PositionSetpoint(
        snap.pos_ned_m, (0.0, 0.0, 0.0), None, snap.yaw_rad if snap.yaw_rad is not None else 0.0
    )
    period = 1.0 / cfg.rate_hz
    t_start = clock.now()
    attempts = 0
    requested = False
    t_request = t_start
    while True:
        await vehicle.send_setpoint(hold_sp)
        now = clock.now()
        s = vehicle.snapshot()
        if (
            requested
            and s.flight_mode == FlightMode.OFFBOARD
            and s.mode_t_s is not None
            and s.mode_t_s >= t_request
        ):
            return None
        if ctx.abort is not None:
            return await abort_before_guidance(ctx)
        if not requested and now - t_start >= cfg.offboard_stream_s:
            attempts += 1
            try:
                await vehicle.start_offboard()
                requested = True
                t_request = clock.now()
            except VehicleError as e:
                if attempts >= 3:
                    await ctx.safe_hold()
                    return FlightOutcome.FAILED, f"offboard refused {attempts} times: {e}"
                log.warning("offboard refused (%s); streaming longer and retrying", e)
                t_start = clock.now()
        if requested and now - t_request > cfg.offboard_timeout_s:
            await ctx.safe_hold()
            return FlightOutcome.FAILED, (
                f"offboard accepted but the mode never showed OFFBOARD within "
                f"{cfg.offboard_timeout_s:g} s (mode {s.flight_mode.label})"
            )
        await clock.sleep(period)


async def finish(ctx: FlightContext, d: Decision) -> FlightEnd:
    """Carry out the guidance loop's final action: report a pilot takeover (commanding
    nothing), hold, or land / RTL and (``wait_disarm``) wait until disarmed and on the
    ground."""
    reason = d.reason
    vehicle = ctx.vehicle
    if d.action == Action.STOP_STREAMING:
        # Never fight the pilot: command nothing, just report.
        ctx.set_phase(RunnerPhase.DONE, reason)
        return FlightOutcome.PILOT_TAKEOVER, reason
    if d.action == Action.HOLD:
        ctx.set_phase(RunnerPhase.HOLDING, reason)
        await vehicle.stop_offboard()
        if reason == "mission complete":
            outcome = FlightOutcome.COMPLETED
        elif reason.startswith("operator"):
            outcome = FlightOutcome.ABORTED
        else:
            outcome = FlightOutcome.FAILSAFE
        return outcome, reason
    if d.action == Action.LAND:
        ctx.set_phase(RunnerPhase.LANDING, reason)
        await vehicle.land()
    elif d.action == Action.RTL:
        ctx.set_phase(RunnerPhase.LANDING, reason + " (returning to launch)")
        await vehicle.return_to_launch()
    outcome = FlightOutcome.COMPLETED if reason == "mission complete" else FlightOutcome.ABORTED
    if ctx.config.wait_disarm:
        down = await ctx.wait_for_disarm()
        if not down:
            return (
                FlightOutcome.FAILED,
                f"{reason}; not disarmed within {ctx.config.land_timeout_s:g} s",
            )
        # Disarm (heartbeat) and landed state (EXTENDED_SYS_STATE) arrive separately.
        await ctx.wait_for(lambda s: s.landed_state == LandedState.ON_GROUND, 3.0)
    return outcome, reason


async def abort_before_guidance(ctx: FlightContext) -> FlightEnd:
    """Carry out the operator's pending abort (land / rtl, waiting for disarm; else hold)
    before guidance runs."""
    kind = ctx.abort
    assert kind is not None
    vehicle = ctx.vehicle
    if kind == ControlKind.LAND:
        await vehicle.land()
        if ctx.config.wait_disarm:
            await ctx.wait_for_disarm()
    elif kind == ControlKind.RTL:
        await vehicle.return_to_launch()
        if ctx.config.wait_disarm:
            await ctx.wait_for_disarm()
    else:
        await vehicle.hold()
    return FlightOutcome.ABORTED, f"operator requested {kind.value}"
