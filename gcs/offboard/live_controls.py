"""The operator's live controls during a flight: pause, resume, reverse, set_speed, hold, land,
rtl and resume-after-link-loss; and the coefficient planner (issue 19), a live control too.

Called from the event loop's thread (CLI, web app, scenario scripts) at any time; they take
effect at the guidance loop's next tick. Before the loop exists (preflight, takeoff) requests
are queued and handed to it by ``attach``; hold / land / rtl also set the flight's pending
abort, which the phases before guidance act on. While the link is lost, or guidance is
suspended after a link loss, controls are refused at once with the reason
(``LinkLostError``), never queued; after the link is back, hold / land / rtl and resume are
the operator's decision, carried out by the link-loss handling. Speeds [m/s], ramps [s].
"""

from __future__ import annotations

import contextlib
from typing import Any

from gcs.offboard.flight_context import FlightContext
from gcs.offboard.guidance.guidance_loop import ControlKind, ControlRequest, GuidanceLoop
from gcs.offboard.guidance.planned_sequencer import PlannedSequencer, RangeSource
from gcs.offboard.guidance.travel_planner import PlannerConfig, TravelPlanner
from gcs.offboard.runner_status import RunnerPhase

PLANNER_OVERRIDES = ("resume", "reverse", "land", "hold")


class LinkLostError(ValueError):
    """A live control refused because the link is lost (or guidance is suspended after a link
    loss); the message says why and what is possible instead. Nothing was queued."""


def _request(kind: ControlKind, speed: float | None, ramp_s: float,
             source: str = "operator") -> ControlRequest:
    return ControlRequest(kind, speed_m_s=speed, ramp_s=ramp_s, source=source)


class LiveControls:
    """The operator's commands for one flight (see the module docstring)."""

    def __init__(self, ctx: FlightContext):
        self._ctx = ctx
        self._pending: list[tuple[ControlKind, float | None, float]] = []
        self._planner_setup: tuple[PlannerConfig, RangeSource] | None = None
        self.planned: PlannedSequencer | None = None

    def enable_travel_planner(self, config: PlannerConfig, source: RangeSource) -> None:
        """Fly with the coefficient planner fed by ``source`` (the range scans received since
        its last call, e.g. SimVehicle.range_scans); before the guidance loop is built."""
        if self._ctx.loop is not None:
            raise RuntimeError("enable_travel_planner before prepare(): the loop exists")
        self._planner_setup = (config, source)

    def attach(self, loop: GuidanceLoop) -> None:
        """Hand the requests queued before the guidance loop existed to ``loop`` (and wrap its
        sequencer in the coefficient planner when enabled)."""
        if self._planner_setup is not None and self._ctx.path is not None:
            cfg, source = self._planner_setup
            self.planned = PlannedSequencer(loop.sequencer, self._ctx.path, TravelPlanner(cfg),
                                            source, self._planner_action)
            loop.sequencer = self.planned
        for kind, speed, ramp in self._pending:
            loop.request(_request(kind, speed, ramp))
        self._pending.clear()

    def refuse_if_link_lost(self, command: str) -> None:
        """Raise LinkLostError when ``command`` cannot be taken now because of a link loss."""
        ctx = self._ctx
        st = ctx.status
        if st.phase == RunnerPhase.LINK_LOST:
            raise LinkLostError(
                f"{command} refused: {st.message}; commands are not queued for the link's return"
            )
        if st.phase == RunnerPhase.LINK_RESTORED and command not in ("hold", "land", "rtl"):
            raise LinkLostError(
                f"{command} refused: guidance is suspended after a link loss; "
                "resume_after_link_loss() first, or hold / land / rtl"
            )
        if st.phase in (RunnerPhase.TRANSIT, RunnerPhase.FOLLOW, RunnerPhase.FINISH):
            snap = ctx.vehicle.snapshot()
            if snap.heartbeat_t_s is not None and not snap.link_ok(ctx.config.link_lost_after_s):
                raise LinkLostError(
                    f"{command} refused: link lost (no HEARTBEAT from the autopilot for "
                    f"{snap.heartbeat_age_s():.1f} s); commands are not queued for its return"
                )

    def _control(self, kind: ControlKind, speed: float | None = None, ramp_s: float = 1.0,
                 source: str = "operator") -> None:
        ctx = self._ctx
        self.refuse_if_link_lost(kind.value)
        if ctx.status.phase == RunnerPhase.LINK_RESTORED:
            ctx.link_choice = kind.value  # hold / land / rtl, carried out at once
            ctx.event(ctx.vehicle.clock.now(), "operator", f"{kind.value} after the link loss")
            return
        if kind in (ControlKind.HOLD, ControlKind.LAND, ControlKind.RTL):
            ctx.abort = kind
        if ctx.loop is not None:
            ctx.loop.request(_request(kind, speed, ramp_s, source))
        else:
            self._pending.append((kind, speed, ramp_s))
        ctx.event(
            ctx.vehicle.clock.now(),
            source.replace(" ", "-"),  # "operator", "travel-planner"
            kind.value + (f" {speed:.3f} m/s" if speed is not None else ""),
        )

    def pause(self, ramp_s: float = 1.0) -> None:
        """eta_trav to 0 over ramp_s [s]: the vehicle stops on the path and holds there."""
        self._control(ControlKind.PAUSE, ramp_s=ramp_s)

    def resume(self, ramp_s: float = 1.0) -> None:
        """Continue after pause (after a link loss: ``resume_after_link_loss``)."""
        if self._ctx.status.phase == RunnerPhase.LINK_RESTORED:
            self.resume_after_link_loss()
            return
        self._control(ControlKind.RESUME, ramp_s=ramp_s)

    def resume_after_link_loss(self) -> None:
        """Once the status says "link-restored: resumable": re-enter offboard and continue the
        mission from where the vehicle is. LinkLostError (with the reason) at any other time."""
        ctx = self._ctx
        st = ctx.status
        if st.phase != RunnerPhase.LINK_RESTORED or not st.resumable:
            if st.phase == RunnerPhase.LINK_LOST:
                self.refuse_if_link_lost("resume-after-link-loss")
            raise LinkLostError(
                "resume-after-link-loss refused: nothing to resume (runner "
                f"{st.phase.value}: {st.message or 'no link loss'})"
            )
        ctx.link_choice = "resume"
        ctx.event(ctx.vehicle.clock.now(), "operator", "resume after the link loss")

    def reverse(self, ramp_s: float = 1.0) -> None:
        """Fly the path backwards (again: forwards)."""
        self._control(ControlKind.REVERSE, ramp_s=ramp_s)

    def set_speed(self, speed_m_s: float, ramp_s: float = 1.0) -> None:
        """Traversal speed eta_trav [m/s] reached over ramp_s [s] (negative: backwards)."""
        ctx = self._ctx
        self.refuse_if_link_lost(ControlKind.SET_SPEED.value)
        if ctx.loop is not None:
            ctx.loop.request(_request(ControlKind.SET_SPEED, speed_m_s, ramp_s))
            ctx.event(ctx.vehicle.clock.now(), "operator", f"set-speed {speed_m_s:.3f} m/s")
        else:
            self._control(ControlKind.SET_SPEED, speed_m_s, ramp_s)

    # -- the coefficient planner --------------------------------------------------------------
    def travel_planner_status(self) -> dict[str, Any] | None:
        """``{"state", "clearance_m", "waiting_s", "message"}`` of the planner (None without
        one or before its first step)."""
        return None if self.planned is None else self.planned.status()

    def planner_override(self, kind: str) -> None:
        """The operator overrides the planner: "resume" (go on at own risk, slowly, until the
        path is clear), "reverse" (back to the previous hover point), "land" or "hold"."""
        if kind not in PLANNER_OVERRIDES:
            raise ValueError(f"planner override must be one of {PLANNER_OVERRIDES}, got {kind!r}")
        if kind == "land":
            self.land()
            return
        if kind == "hold":
            self.hold()
            return
        if self.planned is None:
            raise ValueError("no travel planner in this flight")
        self.refuse_if_link_lost(f"planner {kind}")
        self.planned.planner.override(kind)
        self._ctx.event(self._ctx.vehicle.clock.now(), "operator", f"planner {kind}")

    def _planner_action(self, kind: str) -> None:
        """The planner's blocked policy asks to land or hold: carried out as an operator's
        land / hold would be, and named as the planner's in the events and the outcome."""
        with contextlib.suppress(LinkLostError):  # the link-loss handling decides
            self._control(ControlKind.LAND if kind == "land" else ControlKind.HOLD,
                          source="travel planner")

    def hold(self) -> None:
        """Abort to Hold (the autopilot holds position)."""
        self._control(ControlKind.HOLD)

    def land(self) -> None:
        """Abort and land where the vehicle is."""
        self._control(ControlKind.LAND)

    def rtl(self) -> None:
        """Abort and return to launch."""
        self._control(ControlKind.RTL)
