"""The pure per-tick decision core of a flight: telemetry snapshot in, setpoint or action out.

``GuidanceLoop.tick(now_s, snapshot) -> Decision`` runs, in this order:
  1. live controls queued since the last tick (pause, resume, reverse, speed, hold/land/RTL);
  2. mode guard: once the loop runs, a flight mode other than OFFBOARD reported after the loop
     started (pilot or failsafe) or a disarm ends it with STOP_STREAMING (never fight the pilot);
  3. stale telemetry: position older than ``stale_after_s`` -> zero velocity ("brake"),
     older than ``hold_after_s`` -> HOLD;
  4. estimate resets: an ODOMETRY reset_counter change, or a jump larger than the vehicle
     could have flown since the previous sample, asks the sequencer to re-acquire its segment;
  5. the sequencer step (x*, D, T, segment, progress, commanded velocity V);
  6. the controller plug-in (gcs.offboard.controllers: velocity, trajectory, geometric f/M,
     attitude-rate) turns V (or its own reference) into a setpoint, the yaw policy picks yaw;
  7. the safety guards (speed, altitude band, geofence) clamp the setpoint (rate and
     thrust + moment setpoints pass: those controllers guard V themselves).
After the mission completes it hovers at the end for ``finish_hover_s`` then returns the
finish action (LAND or HOLD).

Link loss: the driver may ``suspend`` a running loop (or take a stale-telemetry HOLD as one)
and later ``resume_after_suspend`` it where it was: the sequencer keeps its segment and
progress, and the sequencer and controller run on a mission time that excludes the suspended
interval (a hover does not count the outage, a timed reference does not jump). After a resume
the mode guard counts from the resume, so the failsafe mode seen before it does not end the
loop.

Frames: local NED metres, m/s; yaw radians (0 north, clockwise). Times: seconds on the caller's
clock. No I/O, no asyncio: drivers (gcs.offboard.runner, gcs.scenario.sim_adapter) call it.
The value types live in guidance.loop_types, the transit in guidance.transit, the
controllers in gcs.offboard.controllers; this module re-exports their names.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from contract.frames import wrap_pi
from contract.modes import FlightMode
from contract.setpoints import Setpoint, VelocitySetpoint
from contract.telemetry import VehicleSnapshot
from gcs.offboard.controllers.base import (
    ControlKind,
    Controller,
    ControlRequest,
    GuidanceLike,
    vec3,
)
from gcs.offboard.controllers.trajectory import TrajectoryController
from gcs.offboard.controllers.velocity import VelocityController
from gcs.offboard.guidance.guards import SafetyLimits, guard_setpoint, telemetry_staleness
from gcs.offboard.guidance.loop_types import (
    Action,
    Decision,
    GuidanceConfig,
    LoopEvent,
    Phase,
    YawPolicy,
)
from gcs.offboard.guidance.transit import Transit

__all__ = [
    "Action",
    "ControlKind",
    "ControlRequest",
    "Controller",
    "Decision",
    "GuidanceConfig",
    "GuidanceLike",
    "GuidanceLoop",
    "LoopEvent",
    "LoopState",
    "Phase",
    "SequencerLike",
    "TrajectoryController",
    "Transit",
    "VelocityController",
    "YawPolicy",
    "estimate_jumped",
    "rate_limited_yaw",
    "wrap_pi",
]


# ---------------------------------------------------------------------------------------------
# Interfaces of the parts the loop drives
# ---------------------------------------------------------------------------------------------
class SequencerLike(Protocol):
    """The mission sequencer (gcs.mission.sequencer.Sequencer)."""

    def step(self, pos_ned_m: np.ndarray, t_s: float) -> GuidanceLike: ...

    def set_speed(self, eta_trav_m_s: float | None, ramp_s: float = 0.0) -> None: ...

    def pause(self, ramp_s: float | None = None) -> None: ...

    def resume(self, ramp_s: float | None = None) -> None: ...

    def reverse(self, ramp_s: float = 0.0) -> None: ...

    def request_reacquire(self, reason: str) -> None: ...


# ---------------------------------------------------------------------------------------------
# Small pure helpers
# ---------------------------------------------------------------------------------------------
def rate_limited_yaw(prev_rad: float, target_rad: float, max_step_rad: float) -> float:
    """Move from prev towards target [rad] by at most max_step_rad, the short way round."""
    err = wrap_pi(target_rad - prev_rad)
    step = max(-max_step_rad, min(max_step_rad, err))
    return wrap_pi(prev_rad + step)


def estimate_jumped(
    prev_pos: np.ndarray,
    prev_vel: np.ndarray,
    pos: np.ndarray,
    dt_s: float,
    margin_m: float,
    max_acc_m_s2: float,
) -> tuple[bool, float, float]:
    """(jumped, moved_m, bound_m): did the estimate move further than the vehicle could fly?

    bound = (|v_prev| + a_max dt) dt + margin. dt_s is the time between the two samples [s].
    """
    dt = max(float(dt_s), 0.0)
    moved = float(np.linalg.norm(np.asarray(pos) - np.asarray(prev_pos)))
    bound = (float(np.linalg.norm(prev_vel)) + max_acc_m_s2 * dt) * dt + margin_m
    return moved > bound, moved, bound


# ---------------------------------------------------------------------------------------------
# The loop
# ---------------------------------------------------------------------------------------------
@dataclass
class _SampleMemory:
    count: int = -1
    pos: np.ndarray | None = None
    vel: np.ndarray | None = None
    t_s: float | None = None
    reset_counter: int | None = None


@dataclass
class LoopState:
    """Mutable state of the loop, readable by drivers for status displays."""

    phase: Phase = Phase.FOLLOW
    t_start_s: float | None = None
    t_follow_s: float | None = None
    t_last_s: float | None = None
    finish_t0_s: float | None = None
    finish_point_ned_m: np.ndarray | None = None
    yaw_rad: float | None = None
    paused: bool = False
    resets: int = 0
    ticks: int = 0
    last_guidance: GuidanceLike | None = None
    events: list[LoopEvent] = field(default_factory=list)
    ended_from: Phase | None = None
    suspended_s: float = 0.0
    resumes: int = 0


class GuidanceLoop:
    """Per-tick decisions for one path-following flight (see the module docstring).

    sequencer: the mission sequencer; controller: a gcs.offboard.controllers plug-in
    (controllers.registry.make_controller builds one by name); limits: safety limits every
    setpoint is held to; config: GuidanceConfig; speed_schedule: planned eta_trav changes as
    (t_s after following began, speed m/s or None = planned, ramp_s), applied like SET_SPEED
    controls (the mission's ``speed_schedule``). ``start`` must be called once, with the
    vehicle in OFFBOARD, before the first ``tick``.
    """

    def __init__(
        self,
        sequencer: SequencerLike,
        controller: Controller,
        limits: SafetyLimits,
        config: GuidanceConfig | None = None,
        speed_schedule: Sequence[tuple[float, float | None, float]] = (),
    ):
        self.sequencer = sequencer
        self.controller = controller
        self.limits = limits
        self.config = config or GuidanceConfig()
        self.state = LoopState()
        self._pending: deque[ControlRequest] = deque()
        self._sample = _SampleMemory()
        self._new_events: list[LoopEvent] = []
        self._last_guard_key = ""
        self._transit: Transit | None = None
        self._hold_yaw = 0.0
        self._schedule = sorted(speed_schedule, key=lambda c: c[0])
        self._schedule_next = 0
        self._t_follow_mt = 0.0

    # -- live controls (any time; applied at the next tick) ------------------------------------
    def request(self, request: ControlRequest) -> None:
        """Queue a live control; it takes effect at the next tick."""
        if request.kind == ControlKind.SET_SPEED and request.speed_m_s is not None:
            if not math.isfinite(request.speed_m_s):
                raise ValueError(f"set-speed needs a finite speed_m_s, got {request.speed_m_s}")
            if abs(request.speed_m_s) > self.limits.max_speed_m_s:
                raise ValueError(
                    f"set-speed {request.speed_m_s} m/s exceeds the speed limit "
                    f"{self.limits.max_speed_m_s} m/s"
                )
        if not (math.isfinite(request.ramp_s) and request.ramp_s >= 0.0):
            raise ValueError(f"ramp_s must be >= 0, got {request.ramp_s}")
        self._pending.append(request)

    def pause(self, ramp_s: float = 1.0) -> None:
        """Bring eta_trav to 0 over ramp_s: the vehicle stops and holds on the path."""
        self.request(ControlRequest(ControlKind.PAUSE, ramp_s=ramp_s))

    def resume(self, ramp_s: float = 1.0) -> None:
        """Undo pause."""
        self.request(ControlRequest(ControlKind.RESUME, ramp_s=ramp_s))

    def reverse(self, ramp_s: float = 1.0) -> None:
        """Traverse the path the other way."""
        self.request(ControlRequest(ControlKind.REVERSE, ramp_s=ramp_s))

    def set_speed(self, speed_m_s: float | None, ramp_s: float = 1.0) -> None:
        """New traversal speed eta_trav [m/s] (negative flies backwards, None: the planned
        speeds), reached over ramp_s."""
        self.request(ControlRequest(ControlKind.SET_SPEED, speed_m_s=speed_m_s, ramp_s=ramp_s))

    def abort(self, kind: ControlKind = ControlKind.HOLD) -> None:
        """End path following with Hold, Land or RTL at the next tick."""
        if kind not in (ControlKind.HOLD, ControlKind.LAND, ControlKind.RTL):
            raise ValueError(f"abort takes hold, land or rtl, not {kind}")
        self.request(ControlRequest(kind))

    # -- the tick -------------------------------------------------------------------------------
    def _event(self, t_s: float, kind: str, detail: str) -> None:
        ev = LoopEvent(t_s, kind, detail)
        self.state.events.append(ev)
        self._new_events.append(ev)

    def start(self, now_s: float, snap: VehicleSnapshot, transit: Transit | None = None) -> None:
        """Begin at now_s with the vehicle in OFFBOARD (its heading becomes the held yaw).

        With ``transit`` the loop first flies that reference to the path start and begins
        following once the vehicle has settled there; without, it follows at once.
        """
        self.state.t_start_s = now_s
        self.state.t_last_s = now_s
        self.state.yaw_rad = snap.yaw_rad if snap.yaw_rad is not None else 0.0
        self._hold_yaw = self.state.yaw_rad
        self._transit = transit
        if transit is not None:
            self.state.phase = Phase.TRANSIT
            self._event(
                now_s,
                "transit",
                f"flying {transit.length_m:.2f} m to the path start at {transit.speed_m_s:.2f} m/s",
            )
        else:
            self._begin_follow(now_s, snap)

    def _begin_follow(self, now_s: float, snap: VehicleSnapshot) -> None:
        self.state.phase = Phase.FOLLOW
        self.state.t_follow_s = now_s
        self._t_follow_mt = self.mission_time_s(now_s)
        self.controller.start(self._t_follow_mt, snap)
        self._event(now_s, "start", f"following with {self.controller.name} controller")

    def mission_time_s(self, now_s: float) -> float:
        """The sequencer's and controller's time at clock time now_s [s]: the clock less the
        time spent suspended."""
        return now_s - self.state.suspended_s

    def suspend(self, now_s: float, reason: str) -> Decision:
        """End the running loop for a link loss (HOLD with stale "link"); ``resume`` continues
        it. The driver stops streaming and commands nothing."""
        self.state.t_last_s = now_s
        return self._end(now_s, Action.HOLD, reason, stale="link")

    @property
    def resumable(self) -> bool:
        """True when the loop ended for stale telemetry or a link loss (resume_after_suspend
        continues it)."""
        return self.state.phase == Phase.DONE and self.state.ended_from is not None

    def resume_after_suspend(
        self, now_s: float, snap: VehicleSnapshot, transit: Transit | None = None
    ) -> None:
        """Continue after a suspension, with the vehicle back in OFFBOARD, where the loop was.

        Following: the sequencer keeps its segment and progress and the field converges from
        where the vehicle is now. Transit: flies ``transit`` (from here to the path start) if
        given. Finish: hovers the whole ``finish_hover_s`` again. Live controls queued meanwhile
        are dropped (commands are not kept for later).
        """
        st = self.state
        if not self.resumable:
            raise RuntimeError("GuidanceLoop.resume_after_suspend: the loop was not suspended")
        phase = st.ended_from
        assert phase is not None
        gap = max(now_s - (st.t_last_s if st.t_last_s is not None else now_s), 0.0)
        st.suspended_s += gap
        st.t_start_s = now_s
        st.t_last_s = now_s
        st.ended_from = None
        st.resumes += 1
        self._pending.clear()
        self._sample.count = -2  # re-arm the jump detector after the gap
        if snap.yaw_rad is not None and self.config.yaw_policy == YawPolicy.ALONG_PATH:
            st.yaw_rad = snap.yaw_rad
        if phase == Phase.TRANSIT and transit is not None:
            self._transit = transit
            st.phase = Phase.TRANSIT
        elif phase == Phase.TRANSIT:
            self._begin_follow(now_s, snap)
        elif phase == Phase.FINISH:
            st.phase = Phase.FINISH
            st.finish_t0_s = now_s
        else:
            st.phase = Phase.FOLLOW
        self._event(now_s, "resume", f"resuming {st.phase.value} after {gap:.2f} s suspended")

    def _decision(self, now_s: float, **kw: Any) -> Decision:
        events = tuple(self._new_events)
        self._new_events.clear()
        return Decision(t_s=now_s, phase=self.state.phase, events=events, **kw)

    def _end(self, now_s: float, action: Action, reason: str, **kw: Any) -> Decision:
        stale = kw.get("stale")
        self.state.ended_from = self.state.phase if stale in ("hold", "link") else None
        self.state.phase = Phase.DONE
        self._event(now_s, action.value, reason)
        return self._decision(now_s, setpoint=None, action=action, reason=reason, **kw)

    def tick(self, now_s: float, snap: VehicleSnapshot) -> Decision:
        """One guidance step at clock time now_s with the latest telemetry."""
        st = self.state
        if st.t_start_s is None:
            raise RuntimeError("GuidanceLoop.tick before start()")
        if st.phase == Phase.DONE:
            return self._decision(
                now_s, setpoint=None, action=Action.CONTINUE, reason="loop already done"
            )
        dt = max(now_s - (st.t_last_s if st.t_last_s is not None else now_s), 0.0)
        st.t_last_s = now_s
        st.ticks += 1

        # 1. live controls
        while self._pending:
            req = self._pending.popleft()
            if req.kind in (ControlKind.HOLD, ControlKind.LAND, ControlKind.RTL):
                action = {
                    ControlKind.HOLD: Action.HOLD,
                    ControlKind.LAND: Action.LAND,
                    ControlKind.RTL: Action.RTL,
                }[req.kind]
                self._pending.clear()
                return self._end(now_s, action, f"{req.source} requested {req.kind.value}")
            self._apply_live(now_s, req)

        # 2. mode guard
        started = st.t_start_s
        if (
            snap.mode_t_s is not None
            and snap.mode_t_s > started
            and snap.flight_mode != FlightMode.OFFBOARD
        ):
            return self._end(
                now_s,
                Action.STOP_STREAMING,
                f"flight mode changed to {snap.flight_mode.label} (pilot or failsafe); "
                "stopped streaming, not fighting it",
            )
        if not snap.armed and snap.t_s > started:
            return self._end(now_s, Action.STOP_STREAMING, "vehicle disarmed in flight")

        # 3. stale telemetry
        stale = telemetry_staleness(
            snap.position_age_s(now_s), self.config.stale_after_s, self.config.hold_after_s
        )
        if stale.status == "hold":
            return self._end(
                now_s,
                Action.HOLD,
                f"no position estimate for {stale.age_s:.2f} s (limit "
                f"{self.config.hold_after_s:.2f} s)",
                stale="hold",
            )
        yaw_prev = st.yaw_rad if st.yaw_rad is not None else 0.0
        if stale.status == "brake" or snap.pos_ned_m is None:
            if self._sample.count != -2:
                self._event(now_s, "stale", f"position {stale.age_s:.2f} s old: braking")
            self._sample.count = -2  # re-arm the jump detector after the gap
            sp = VelocitySetpoint((0.0, 0.0, 0.0), yaw_prev)
            return self._decision(
                now_s,
                setpoint=sp,
                action=Action.CONTINUE,
                raw_setpoint=sp,
                stale="brake",
                yaw_rad=yaw_prev,
                guidance=st.last_guidance,
            )

        pos = vec3(snap.pos_ned_m)
        vel = vec3(snap.vel_ned_m_s) if snap.vel_ned_m_s is not None else np.zeros(3)

        # 4. estimate resets
        self._detect_reset(now_s, snap, pos, vel)

        # transit to the path start (position reference), then path following
        if st.phase == Phase.TRANSIT:
            assert self._transit is not None
            if not self._transit.arrived(now_s, pos, vel):
                raw = self._transit.setpoint(now_s)
                return self._guarded(now_s, raw, pos, None, self._transit.yaw_rad)
            self._event(now_s, "on-path", "settled at the path start")
            self._begin_follow(now_s, snap)
            yaw_prev = self._transit.yaw_rad

        # planned speed changes (mission speed_schedule), relative to the follow start
        mt = self.mission_time_s(now_s)
        while (
            self._schedule_next < len(self._schedule)
            and self._schedule[self._schedule_next][0] <= mt - self._t_follow_mt
        ):
            _, speed, ramp = self._schedule[self._schedule_next]
            self._schedule_next += 1
            self._apply_live(now_s, ControlRequest(ControlKind.SET_SPEED, speed, ramp))

        # 5. sequencer
        g = self.sequencer.step(pos, mt)
        st.last_guidance = g

        # 6. controller, yaw, finish
        if st.phase == Phase.FOLLOW and self.controller.finished(mt, g):
            st.phase = Phase.FINISH
            st.finish_t0_s = now_s
            st.finish_point_ned_m = self.controller.hold_point(mt, g)
            self._event(
                now_s, "complete", f"path complete; hovering {self.config.finish_hover_s:.1f} s"
            )
        yaw = self._yaw(g, dt, yaw_prev)
        st.yaw_rad = yaw
        if st.phase == Phase.FINISH:
            assert st.finish_t0_s is not None and st.finish_point_ned_m is not None
            if now_s - st.finish_t0_s >= self.config.finish_hover_s:
                action = Action.LAND if self.config.finish_action == "land" else Action.HOLD
                return self._end(now_s, action, "mission complete", guidance=g)
            vel_cmd = self._finish_velocity(pos, st.finish_point_ned_m)
        else:
            vel_cmd = vec3(g.vel_ned_m_s)
        raw = self.controller.control(mt, snap, g, vel_cmd, yaw)

        # 7. guards
        return self._guarded(now_s, raw, pos, g, yaw)

    def _guarded(
        self, now_s: float, raw: Setpoint, pos: np.ndarray, g: GuidanceLike | None, yaw: float
    ) -> Decision:
        guarded = guard_setpoint(raw, pos, self.limits)
        key = ",".join(guarded.applied)
        if key and key != self._last_guard_key:
            self._event(now_s, "guard", f"setpoint limited by {key}")
        self._last_guard_key = key
        return self._decision(
            now_s,
            setpoint=guarded.setpoint,
            action=Action.CONTINUE,
            guidance=g,
            raw_setpoint=raw,
            guards=guarded.applied,
            stale="ok",
            yaw_rad=yaw,
        )

    # -- internals ------------------------------------------------------------------------------
    def _apply_live(self, now_s: float, req: ControlRequest) -> None:
        seq = self.sequencer
        if req.kind == ControlKind.PAUSE:
            seq.pause(req.ramp_s)
            self.state.paused = True
        elif req.kind == ControlKind.RESUME:
            seq.resume(req.ramp_s)
            self.state.paused = False
        elif req.kind == ControlKind.REVERSE:
            seq.reverse(req.ramp_s)
        elif req.kind == ControlKind.SET_SPEED:
            seq.set_speed(req.speed_m_s, req.ramp_s)
        self.controller.live(self.mission_time_s(now_s), req)
        detail = req.kind.value
        if req.kind == ControlKind.SET_SPEED:
            target = "planned" if req.speed_m_s is None else f"{req.speed_m_s:.3f} m/s"
            detail += f" {target} over {req.ramp_s:.1f} s"
        self._event(now_s, "control", detail)

    def _detect_reset(
        self, now_s: float, snap: VehicleSnapshot, pos: np.ndarray, vel: np.ndarray
    ) -> None:
        mem = self._sample
        if snap.position_samples == mem.count:
            return
        reason = None
        if (
            snap.reset_counter is not None
            and mem.reset_counter is not None
            and snap.reset_counter != mem.reset_counter
        ):
            reason = f"estimator reset_counter {mem.reset_counter} -> {snap.reset_counter}"
        elif mem.pos is not None and mem.t_s is not None and mem.count >= 0:
            t_sample = snap.pos_t_s if snap.pos_t_s is not None else now_s
            jumped, moved, bound = estimate_jumped(
                mem.pos,
                mem.vel if mem.vel is not None else np.zeros(3),
                pos,
                t_sample - mem.t_s,
                self.config.reset_margin_m,
                self.config.reset_max_acc_m_s2,
            )
            if jumped:
                reason = f"estimate jumped {moved:.2f} m (could fly {bound:.2f} m)"
        if reason is not None:
            self.state.resets += 1
            self.sequencer.request_reacquire(reason)
            self._event(now_s, "estimate-reset", reason)
        mem.count = snap.position_samples
        mem.pos = pos.copy()
        mem.vel = vel.copy()
        mem.t_s = snap.pos_t_s if snap.pos_t_s is not None else now_s
        if snap.reset_counter is not None:
            mem.reset_counter = snap.reset_counter

    def _yaw(self, g: GuidanceLike, dt: float, yaw_prev: float) -> float:
        if self.config.yaw_policy == YawPolicy.HOLD:
            return self._hold_yaw
        t = vec3(g.tangent) * (1.0 if float(g.eta_trav) >= 0.0 else -1.0)
        moving = abs(float(g.eta_trav)) > 1e-3
        if not moving or float(np.hypot(t[0], t[1])) < 0.2:
            return yaw_prev
        target = math.atan2(t[1], t[0])
        return rate_limited_yaw(yaw_prev, target, self.config.yaw_rate_max_rad_s * dt)

    def _finish_velocity(self, pos: np.ndarray, target: np.ndarray) -> np.ndarray:
        v = -self.config.finish_gain_1_s * (pos - target)
        n = float(np.linalg.norm(v))
        if n > self.config.finish_speed_m_s:
            v *= self.config.finish_speed_m_s / n
        return v
