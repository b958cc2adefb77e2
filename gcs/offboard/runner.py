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
"""

from __future__ import annotations

import asyncio
import contextlib
import enum
import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcs.mission.geometry import CompiledPath, compile_path
from gcs.mission.model import Mission
from gcs.offboard.guards import CircleFence, PolygonFence, SafetyLimits, check_point
from gcs.offboard.guidance_loop import (
    Action,
    ControlKind,
    Controller,
    Decision,
    GuidanceConfig,
    GuidanceLoop,
    Phase,
    TrajectoryController,
    Transit,
    VelocityController,
    YawPolicy,
)
from gcs.offboard.record import FlightRecorder, FlightSummary, TickRecord
from gcs.offboard.vehicle import LINK_LOST_AFTER_S as DEFAULT_LINK_LOST_AFTER_S
from gcs.offboard.vehicle import (
    FlightMode,
    LandedState,
    PositionSetpoint,
    RateSetpoint,
    Vehicle,
    VehicleError,
    VehicleSnapshot,
    VelocitySetpoint,
)

log = logging.getLogger(__name__)

AFTER_LINK_RESTORED = ("wait", "resume", "hold", "land", "rtl")


class RunnerPhase(enum.StrEnum):
    """Where the runner is in a flight."""

    IDLE = "idle"
    PREFLIGHT = "preflight"
    ARMING = "arming"
    TAKEOFF = "takeoff"
    OFFBOARD = "offboard"
    TRANSIT = "transit"
    FOLLOW = "follow"
    FINISH = "finish"
    LANDING = "landing"
    HOLDING = "holding"
    LINK_LOST = "link-lost"
    LINK_RESTORED = "link-restored"
    DONE = "done"


class PreflightError(Exception):
    """The mission or the vehicle is not fit to fly; the message says what and where."""


class LinkLostError(ValueError):
    """A live control refused because the link is lost (or guidance is suspended after a link
    loss); the message says why and what is possible instead. Nothing was queued."""


@dataclass(frozen=True)
class RunnerConfig:
    """How to fly (times [s], speeds [m/s], rates [Hz]).

    rate_hz: guidance loop rate (50 on a wire/UDP, 10 on a radio). controller: "velocity",
    "trajectory", or a factory ``f(path, mission) -> Controller`` (e.g. attitude-rate).
    yaw_policy: hold the heading or face along the path. limits: safety limits (None: the
    mission's geofence with ``default_limits``' speeds and margins). watchdog_margin_s: the
    watchdog trips when no tick completes within 1/rate_hz + this. transit_speed_m_s: speed
    of the flight to the path start. wait_disarm: after Land/RTL wait until disarmed.
    record_path: flight-record CSV (None: no file). phase_lock_lead_s: the loop shifts its
    ticks to ``lead`` after the expected arrival of the next position sample (gain
    ``phase_lock_gain`` per tick), which keeps telemetry-to-setpoint latency low when the
    telemetry and loop rates match; None keeps a free-running timer.
    link_lost_after_s: no autopilot HEARTBEAT for this long declares the link lost (3.5 s).
    after_link_restored: what to do once the link is back with the vehicle in the air:
    "wait" for the operator (``resume_after_link_loss``, land, rtl, hold), or do "resume",
    "hold", "land" or "rtl" at once. link_wait_s: longest wait for the link to return plus the
    operator's decision (None: no limit); then the flight ends "link-lost", the vehicle left
    to its failsafe. telemetry_wait_s: heartbeats back for this long without a position
    sample means the estimate, not the link, is lost (outcome "failsafe").
    """

    rate_hz: float = 50.0
    controller: str | Callable[[CompiledPath, Mission], Controller] = "velocity"
    yaw_policy: YawPolicy = YawPolicy.HOLD
    limits: SafetyLimits | None = None
    default_limits: SafetyLimits = field(default_factory=SafetyLimits)
    guidance: GuidanceConfig | None = None
    sequencer_config: Any = None
    connect_timeout_s: float = 5.0
    health_timeout_s: float = 30.0
    takeoff_timeout_s: float = 60.0
    takeoff_tolerance_m: float = 0.3
    min_takeoff_alt_m: float = 1.0
    offboard_stream_s: float = 1.5
    offboard_timeout_s: float = 6.0
    transit_speed_m_s: float = 1.0
    watchdog_margin_s: float = 0.5
    wait_disarm: bool = True
    land_timeout_s: float = 120.0
    record_path: str | Path | None = None
    fence_step_m: float = 0.25
    phase_lock_lead_s: float | None = 0.002
    phase_lock_gain: float = 0.2
    link_lost_after_s: float = DEFAULT_LINK_LOST_AFTER_S
    after_link_restored: str = "wait"
    link_wait_s: float | None = 300.0
    telemetry_wait_s: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 500.0):
            raise ValueError(f"rate_hz must be within 1..500 Hz, got {self.rate_hz}")
        if isinstance(self.controller, str) and self.controller not in ("velocity", "trajectory"):
            raise ValueError(
                f"controller must be 'velocity', 'trajectory' or a factory, got {self.controller!r}"
            )
        for name in (
            "watchdog_margin_s",
            "transit_speed_m_s",
            "offboard_stream_s",
            "link_lost_after_s",
            "telemetry_wait_s",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"RunnerConfig.{name} must be > 0")
        if self.after_link_restored not in AFTER_LINK_RESTORED:
            raise ValueError(
                f"RunnerConfig.after_link_restored must be one of {', '.join(AFTER_LINK_RESTORED)}"
                f", got {self.after_link_restored!r}"
            )
        if self.link_wait_s is not None and not self.link_wait_s > 0.0:
            raise ValueError(
                f"RunnerConfig.link_wait_s must be > 0 or None, got {self.link_wait_s}"
            )


@dataclass(frozen=True)
class RunnerStatus:
    """What the runner is doing now (for progress lines, the web app and scenario scripts).

    t_s: vehicle clock [s]; segment_index / segment_count / segment_kind; progress 0..1;
    cross_track_m: |D| against the estimate [m]; mode: flight mode reported; eta_trav_m_s;
    pos_ned_m: estimate [m]; decision: the last tick's Decision (None outside the loop).
    link: "ok" | "degraded" (guidance suspended for missing telemetry, heartbeat not yet
    3.5 s old) | "lost" (no autopilot HEARTBEAT for link_lost_after_s) | "restored";
    resumable: the operator may ``resume_after_link_loss()`` now; heartbeat_age_s [s].
    """

    phase: RunnerPhase
    t_s: float = 0.0
    message: str = ""
    segment_index: int | None = None
    segment_count: int = 0
    segment_kind: str = ""
    segment_progress: float | None = None
    mission_progress: float | None = None
    cross_track_m: float | None = None
    eta_trav_m_s: float | None = None
    mode: str = FlightMode.UNKNOWN.value
    paused: bool = False
    pos_ned_m: tuple[float, float, float] | None = None
    decision: Decision | None = None
    link: str = "ok"
    resumable: bool = False
    heartbeat_age_s: float | None = None


def limits_from_mission(mission: Mission, base: SafetyLimits) -> SafetyLimits:
    """``base`` with the mission's geofence (horizontal circle around home, optional polygon,
    altitude band) as fences and altitude floor/ceiling."""
    fence = mission.geofence
    if fence is None:
        return base
    fences: list[Any] = [CircleFence((0.0, 0.0), float(fence.max_horizontal_m), "geofence radius")]
    if fence.polygon is not None:
        fences.append(
            PolygonFence(tuple((float(n), float(e)) for n, e in fence.polygon), "geofence polygon")
        )
    return replace(
        base,
        fences=tuple(fences),
        alt_floor_m=float(fence.min_altitude_m),
        alt_ceiling_m=float(fence.max_altitude_m),
    )


def check_path(
    path: CompiledPath,
    limits: SafetyLimits,
    step_m: float = 0.25,
    transit_from_ned_m: np.ndarray | None = None,
) -> list[str]:
    """Problems that make ``path`` unflyable within ``limits`` (empty: fine).

    Every segment is sampled every ``step_m`` metres and each point checked against the
    fences and altitude band (outside = problem; the guard margin is not required); speeds
    (eta_trav + eta_conv) are checked against ``max_speed_m_s``. With ``transit_from_ned_m``
    the straight transit from there to the path start is checked too.
    """
    problems: list[str] = []
    no_margin = replace(limits, margin_m=0.0)

    def first_violation(points: list[np.ndarray]) -> str | None:
        for p in points:
            v = check_point(p, no_margin)
            if v is not None:
                n, e, d = v.point_ned_m
                return f"{v.limit} by {v.excess_m:.2f} m at ({n:.2f}, {e:.2f}, {d:.2f})"
        return None

    if transit_from_ned_m is not None:
        a = np.asarray(transit_from_ned_m, dtype=float)
        b = np.asarray(path.start_point, dtype=float)
        n = max(2, int(math.ceil(float(np.linalg.norm(b - a)) / step_m)) + 1)
        bad = first_violation([a + (b - a) * k / (n - 1) for k in range(n)])
        if bad:
            problems.append(f"the transit to the path start leaves the limits: {bad}")
    for seg in path.segments:
        n = max(2, int(math.ceil(seg.length_m / step_m)) + 1)
        pts = [np.asarray(seg.sample(seg.length_m * k / (n - 1))[0], dtype=float) for k in range(n)]
        bad = first_violation(pts)
        if bad:
            problems.append(f"segment {seg.index} ({seg.kind}) leaves the limits: {bad}")
        speed = float(seg.eta_trav) + float(seg.eta_conv)
        if speed > limits.max_speed_m_s:
            problems.append(
                f"segment {seg.index} ({seg.kind}) needs up to {speed:.2f} m/s "
                f"(eta_trav + eta_conv), over the speed limit {limits.max_speed_m_s:.2f} m/s"
            )
    return problems


class _Watchdog:
    """Trips once when ``feed`` has not been called for longer than ``deadline_s``."""

    def __init__(self, deadline_s: float, on_trip: Callable[[float, float], None]):
        self.deadline_s = deadline_s
        self._on_trip = on_trip
        self._last: float | None = None
        self._lock = threading.Lock()
        self.tripped = False
        self.trip_t_s: float | None = None
        self.gap_s: float | None = None
        self.enabled = False

    def feed(self, now_s: float) -> None:
        self._last = now_s

    def arm(self, now_s: float) -> None:
        self._last = now_s
        self.enabled = True

    def disarm(self) -> None:
        self.enabled = False

    def check(self, now_s: float) -> None:
        with self._lock:
            if not self.enabled or self.tripped or self._last is None:
                return
            gap = now_s - self._last
            if gap <= self.deadline_s:
                return
            self.tripped = True
            self.trip_t_s = now_s
            self.gap_s = gap
        self._on_trip(now_s, gap)


def _vec3(x: Any) -> tuple[float, float, float] | None:
    if x is None:
        return None
    return (float(x[0]), float(x[1]), float(x[2]))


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
        self.on_tick = on_tick
        self._mission_src = mission
        self.mission: Mission | None = mission if isinstance(mission, Mission) else None
        self.path: CompiledPath | None = None
        self.limits: SafetyLimits | None = None
        self.loop: GuidanceLoop | None = None
        self.status = RunnerStatus(RunnerPhase.IDLE)
        self.guidance_task: asyncio.Task | None = None
        self.watchdog: _Watchdog | None = None
        self.recorder: FlightRecorder | None = None
        self._pending: list[tuple[ControlKind, float | None, float]] = []
        self._abort: ControlKind | None = None
        self._events: list[tuple[float, str, str]] = []
        self._stop_monitor: Callable[[], None] | None = None
        self._last_sent_t: float | None = None
        self._link_choice: str | None = None

    # -- live controls ----------------------------------------------------------------------
    def _link_refusal(self, command: str) -> None:
        """Raise LinkLostError when ``command`` cannot be taken now because of a link loss."""
        st = self.status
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
            snap = self.vehicle.snapshot()
            if snap.heartbeat_t_s is not None and not snap.link_ok(self.config.link_lost_after_s):
                raise LinkLostError(
                    f"{command} refused: link lost (no HEARTBEAT from the autopilot for "
                    f"{snap.heartbeat_age_s():.1f} s); commands are not queued for its return"
                )

    def _control(self, kind: ControlKind, speed: float | None = None, ramp_s: float = 1.0) -> None:
        self._link_refusal(kind.value)
        if self.status.phase == RunnerPhase.LINK_RESTORED:
            self._link_choice = kind.value  # hold / land / rtl, carried out at once
            self._event(self.vehicle.clock.now(), "operator", f"{kind.value} after the link loss")
            return
        if kind in (ControlKind.HOLD, ControlKind.LAND, ControlKind.RTL):
            self._abort = kind
        if self.loop is not None:
            self.loop.request(_request(kind, speed, ramp_s))
        else:
            self._pending.append((kind, speed, ramp_s))
        self._event(
            self.vehicle.clock.now(),
            "operator",
            kind.value + (f" {speed:.3f} m/s" if speed is not None else ""),
        )

    def pause(self, ramp_s: float = 1.0) -> None:
        """eta_trav to 0 over ramp_s [s]: the vehicle stops on the path and holds there."""
        self._control(ControlKind.PAUSE, ramp_s=ramp_s)

    def resume(self, ramp_s: float = 1.0) -> None:
        """Continue after pause (after a link loss: ``resume_after_link_loss``)."""
        if self.status.phase == RunnerPhase.LINK_RESTORED:
            self.resume_after_link_loss()
            return
        self._control(ControlKind.RESUME, ramp_s=ramp_s)

    def resume_after_link_loss(self) -> None:
        """Once the status says "link-restored: resumable": re-enter offboard and continue the
        mission from where the vehicle is. LinkLostError (with the reason) at any other time."""
        st = self.status
        if st.phase != RunnerPhase.LINK_RESTORED or not st.resumable:
            if st.phase == RunnerPhase.LINK_LOST:
                self._link_refusal("resume-after-link-loss")
            raise LinkLostError(
                "resume-after-link-loss refused: nothing to resume (runner "
                f"{st.phase.value}: {st.message or 'no link loss'})"
            )
        self._link_choice = "resume"
        self._event(self.vehicle.clock.now(), "operator", "resume after the link loss")

    def reverse(self, ramp_s: float = 1.0) -> None:
        """Fly the path backwards (again: forwards)."""
        self._control(ControlKind.REVERSE, ramp_s=ramp_s)

    def set_speed(self, speed_m_s: float, ramp_s: float = 1.0) -> None:
        """Traversal speed eta_trav [m/s] reached over ramp_s [s] (negative: backwards)."""
        self._link_refusal(ControlKind.SET_SPEED.value)
        if self.loop is not None:
            self.loop.request(_request(ControlKind.SET_SPEED, speed_m_s, ramp_s))
            self._event(self.vehicle.clock.now(), "operator", f"set-speed {speed_m_s:.3f} m/s")
        else:
            self._control(ControlKind.SET_SPEED, speed_m_s, ramp_s)

    def hold(self) -> None:
        """Abort to Hold (the autopilot holds position)."""
        self._control(ControlKind.HOLD)

    def land(self) -> None:
        """Abort and land where the vehicle is."""
        self._control(ControlKind.LAND)

    def rtl(self) -> None:
        """Abort and return to launch."""
        self._control(ControlKind.RTL)

    # -- helpers ----------------------------------------------------------------------------
    def _event(self, t_s: float, kind: str, detail: str) -> None:
        self._events.append((t_s, kind, detail))
        log.info("%.2f %s: %s", t_s, kind, detail)

    def _set_phase(self, phase: RunnerPhase, message: str = "") -> None:
        snap = self.vehicle.snapshot()
        self.status = replace(
            self.status,
            phase=phase,
            t_s=snap.t_s,
            message=message,
            mode=snap.flight_mode.label,
            pos_ned_m=snap.pos_ned_m,
            segment_count=len(self.path) if self.path else 0,
        )
        if message:
            self._event(snap.t_s, phase.value, message)
        if self.on_tick is not None:
            self.on_tick(self.status)

    async def _wait_for(
        self, cond: Callable[[VehicleSnapshot], bool], timeout_s: float, poll_s: float = 0.05
    ) -> VehicleSnapshot | None:
        clock = self.vehicle.clock
        t_end = clock.now() + timeout_s
        while True:
            snap = self.vehicle.snapshot()
            if cond(snap):
                return snap
            if clock.now() >= t_end:
                return None
            if self._abort is not None:
                return None
            await clock.sleep(poll_s)

    # -- preflight --------------------------------------------------------------------------
    def prepare(self) -> None:
        """Load and validate the mission, compile the path and check it against the limits
        (PreflightError naming the segment). No vehicle I/O."""
        if self.mission is None:
            from gcs.mission.io import load_mission

            try:
                self.mission = load_mission(self._mission_src)
            except Exception as e:  # MissionError / OSError / ValueError, each says where
                raise PreflightError(f"mission refused: {e}") from e
        assert self.mission is not None
        self.path = compile_path(self.mission)
        base = self.config.limits
        self.limits = (
            base
            if base is not None
            else limits_from_mission(self.mission, self.config.default_limits)
        )
        problems = check_path(self.path, self.limits, self.config.fence_step_m)
        if problems:
            raise PreflightError("mission refused: " + "; ".join(problems))
        self.loop = self._build_loop()
        for kind, speed, ramp in self._pending:
            self.loop.request(_request(kind, speed, ramp))
        self._pending.clear()

    def _build_loop(self) -> GuidanceLoop:
        from gcs.mission.sequencer import Sequencer, SequencerConfig

        assert self.mission is not None and self.path is not None and self.limits is not None
        seq_cfg = self.config.sequencer_config or SequencerConfig()
        sequencer = Sequencer(self.mission, seq_cfg)
        ctl = self.config.controller
        if ctl == "velocity":
            controller: Controller = VelocityController()
        elif ctl == "trajectory":
            from gcs.offboard.trajectory import TimedReference

            nominal = float(self.mission.defaults.speed)
            controller = TrajectoryController(TimedReference(self.path), nominal)
        else:
            assert callable(ctl)
            controller = ctl(self.path, self.mission)
        gcfg = self.config.guidance or GuidanceConfig()
        gcfg = replace(gcfg, yaw_policy=self.config.yaw_policy, finish_action=self.mission.finish)
        schedule = [(c.t_s, c.speed, c.ramp_s) for c in self.mission.speed_schedule]
        return GuidanceLoop(sequencer, controller, self.limits, gcfg, schedule)

    async def _preflight_vehicle(self) -> VehicleSnapshot:
        snap = await self._wait_for(
            lambda s: (
                s.connected
                and s.pos_ned_m is not None
                and s.health.local_position_ok
                and (s.armed or s.health.armable)
            ),
            self.config.health_timeout_s,
        )
        if snap is None:
            s = self.vehicle.snapshot()
            missing = []
            if s.pos_ned_m is None or not s.health.local_position_ok:
                missing.append("no local position estimate")
            if not s.health.armable and not s.armed:
                missing.append("not armable")
            said = [m.text for m in s.status_texts][-3:]
            raise PreflightError(
                f"vehicle not ready after {self.config.health_timeout_s:g} s: "
                + ", ".join(missing or ["aborted"])
                + (f" (vehicle says: {'; '.join(said)})" if said else "")
            )
        assert self.path is not None and self.limits is not None
        # The transit from above the current position to the path start must stay inside too.
        start_alt = -float(self.path.start_point[2])
        here = np.array([snap.pos_ned_m[0], snap.pos_ned_m[1], -max(start_alt, 0.0)])
        problems = check_path(
            self.path, self.limits, self.config.fence_step_m, transit_from_ned_m=here
        )
        if problems:
            raise PreflightError("mission refused: " + "; ".join(problems))
        return snap

    # -- the flight -------------------------------------------------------------------------
    async def run(self) -> FlightSummary:
        """Fly the mission; returns the FlightSummary (outcome and reason say how it went)."""
        outcome, reason = "failed", ""
        clock = self.vehicle.clock
        try:
            self._set_phase(RunnerPhase.PREFLIGHT, "checking mission and vehicle")
            try:
                self.prepare()
                await self.vehicle.connect(self.config.connect_timeout_s)
                snap = await self._preflight_vehicle()
            except (PreflightError, VehicleError) as e:
                outcome, reason = "refused", str(e)
                self._event(clock.now(), "refused", reason)
                return self.summarize(outcome, reason)
            self.recorder = FlightRecorder(self.config.record_path)
            outcome, reason = await self._fly(snap)
        except asyncio.CancelledError:
            outcome, reason = "aborted", "runner cancelled"
            self._safe_hold_sync()
            raise
        except VehicleError as e:
            outcome, reason = "failed", str(e)
            await self._safe_hold()
        finally:
            self._stop_watchdog()
            if self.guidance_task is not None and not self.guidance_task.done():
                self.guidance_task.cancel()
            if self.recorder is not None:
                self.recorder.close()
            self._set_phase(RunnerPhase.DONE, f"{outcome}: {reason}")
        return self.summarize(outcome, reason)

    async def _fly(self, snap: VehicleSnapshot) -> tuple[str, str]:
        cfg = self.config
        assert self.path is not None and self.loop is not None
        flying = snap.armed and snap.landed_state == LandedState.IN_AIR
        target_alt = max(-float(self.path.start_point[2]), cfg.min_takeoff_alt_m)
        if not flying:
            self._set_phase(RunnerPhase.ARMING, "arming")
            await self.vehicle.arm()
            self._set_phase(RunnerPhase.TAKEOFF, f"taking off to {target_alt:.2f} m")
            await self.vehicle.takeoff(target_alt)
            up = await self._wait_for(
                lambda s: (
                    s.pos_ned_m is not None
                    and abs(-s.pos_ned_m[2] - target_alt) <= cfg.takeoff_tolerance_m
                    and s.vel_ned_m_s is not None
                    and abs(s.vel_ned_m_s[2]) < 0.3
                    and s.landed_state != LandedState.ON_GROUND
                ),
                cfg.takeoff_timeout_s,
            )
            if up is None:
                if self._abort is not None:
                    return await self._abort_outside_loop()
                s = self.vehicle.snapshot()
                alt = -s.pos_ned_m[2] if s.pos_ned_m is not None else float("nan")
                await self._safe_land()
                return "failed", (
                    f"takeoff did not reach {target_alt:.2f} m within "
                    f"{cfg.takeoff_timeout_s:g} s (at {alt:.2f} m); landing"
                )
        if self._abort is not None:
            return await self._abort_outside_loop()
        entered = await self._enter_offboard()
        if entered is not None:
            return entered
        return await self._supervise()

    async def _enter_offboard(self, message: str = "entering offboard") -> tuple[str, str] | None:
        """Stream a hold-here setpoint, switch to offboard, wait for the mode; None when in."""
        cfg = self.config
        clock = self.vehicle.clock
        self.status = replace(self.status, link="ok", resumable=False)
        self._set_phase(RunnerPhase.OFFBOARD, message)
        snap = self.vehicle.snapshot()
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
            await self.vehicle.send_setpoint(hold_sp)
            now = clock.now()
            s = self.vehicle.snapshot()
            if (
                requested
                and s.flight_mode == FlightMode.OFFBOARD
                and s.mode_t_s is not None
                and s.mode_t_s >= t_request
            ):
                return None
            if self._abort is not None:
                return await self._abort_outside_loop()
            if not requested and now - t_start >= cfg.offboard_stream_s:
                attempts += 1
                try:
                    await self.vehicle.start_offboard()
                    requested = True
                    t_request = clock.now()
                except VehicleError as e:
                    if attempts >= 3:
                        await self._safe_hold()
                        return "failed", f"offboard refused {attempts} times: {e}"
                    log.warning("offboard refused (%s); streaming longer and retrying", e)
                    t_start = clock.now()
            if requested and now - t_request > cfg.offboard_timeout_s:
                await self._safe_hold()
                return "failed", (
                    f"offboard accepted but the mode never showed OFFBOARD within "
                    f"{cfg.offboard_timeout_s:g} s (mode {s.flight_mode.label})"
                )
            await clock.sleep(period)

    def _on_watchdog(self, now_s: float, gap_s: float) -> None:
        self._event(
            now_s,
            "watchdog",
            f"no guidance tick for {gap_s:.3f} s (deadline {self.watchdog.deadline_s:.3f} "
            "s): commanding Hold",
        )
        try:
            self.vehicle.emergency_hold()
        except Exception:
            log.exception("watchdog: emergency hold failed")
        self._event(self.vehicle.clock.now(), "watchdog", "Hold commanded")

    def _stop_watchdog(self) -> None:
        if self.watchdog is not None:
            self.watchdog.disarm()
        stop, self._stop_monitor = self._stop_monitor, None
        if stop is not None:
            stop()

    async def _supervise(self) -> tuple[str, str]:
        """Run guidance (again after each link loss the operator resumes from), then carry out
        its final action."""
        clock = self.vehicle.clock
        assert self.loop is not None and self.path is not None
        self.loop.start(clock.now(), self.vehicle.snapshot(), self._transit_from_here())
        while True:
            result = await self._guide()
            if isinstance(result, tuple):
                return result
            if not (result.action == Action.HOLD and self.loop.resumable):
                return await self._finish(result)
            ended = await self._link_loss(result)
            if ended is not None:
                return ended
            entered = await self._enter_offboard("re-entering offboard after the link loss")
            if entered is not None:
                return entered
            self.loop.resume_after_suspend(
                clock.now(), self.vehicle.snapshot(), self._transit_from_here()
            )
            self._event(clock.now(), "link", "resumed: following again from where the vehicle is")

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

    async def _guide(self) -> Decision | tuple[str, str]:
        """Start watchdog + guidance task and wait for it: its final Decision, or the outcome
        when it died (the watchdog commanded Hold)."""
        cfg = self.config
        clock = self.vehicle.clock
        period = 1.0 / cfg.rate_hz
        self.watchdog = _Watchdog(period + cfg.watchdog_margin_s, self._on_watchdog)
        self.watchdog.arm(clock.now())
        self._stop_monitor = clock.start_monitor(min(period, 0.02), self.watchdog.check)
        self.guidance_task = asyncio.create_task(self._guidance(), name="gcs-guidance")
        await asyncio.wait({self.guidance_task})
        task = self.guidance_task
        if task.cancelled() or task.exception() is not None:
            why = "cancelled" if task.cancelled() else f"crashed: {task.exception()!r}"
            self._event(clock.now(), "guidance", f"guidance task {why}")
            # The watchdog (not this coroutine) must catch it: wait for it to trip.
            await self._wait_for(
                lambda s: self.watchdog.tripped, self.watchdog.deadline_s + 2.0, poll_s=0.02
            )
            self._stop_watchdog()
            if self.watchdog.tripped:
                await self._wait_for(lambda s: s.flight_mode == FlightMode.HOLD, 3.0)
                return "failsafe", (
                    f"guidance task {why}; watchdog commanded Hold after "
                    f"{self.watchdog.gap_s:.2f} s without a tick"
                )
            await self._safe_hold()
            return "failsafe", f"guidance task {why}; runner commanded Hold"
        decision: Decision = task.result()
        self._stop_watchdog()
        if self.watchdog.tripped:
            await self._wait_for(lambda s: s.flight_mode == FlightMode.HOLD, 3.0)
            return "failsafe", (
                f"guidance loop missed its deadline by "
                f"{self.watchdog.gap_s - period:.2f} s; watchdog commanded Hold"
            )
        return decision

    # -- link loss --------------------------------------------------------------------------
    def _link_status(self, phase: RunnerPhase, link: str, message: str, resumable: bool) -> None:
        snap = self.vehicle.snapshot()
        age = snap.heartbeat_age_s() if snap.heartbeat_t_s is not None else None
        changed = (phase, link, resumable) != (
            self.status.phase,
            self.status.link,
            self.status.resumable,
        )
        self.status = replace(
            self.status,
            phase=phase,
            t_s=snap.t_s,
            message=message,
            mode=snap.flight_mode.label,
            pos_ned_m=snap.pos_ned_m,
            link=link,
            resumable=resumable,
            heartbeat_age_s=age,
        )
        if changed:
            self._event(snap.t_s, "link", message)
        if self.on_tick is not None:
            self.on_tick(self.status)

    def _progress_text(self) -> str:
        assert self.loop is not None
        st = self.loop.state
        phase = st.ended_from or st.phase
        g = st.last_guidance
        if phase == Phase.TRANSIT or g is None:
            return f"the {phase.value} phase"
        return (
            f"segment {int(g.segment_index)} ({g.segment_kind}) "
            f"{100.0 * float(g.segment_progress):.0f} %"
        )

    async def _link_loss(self, d: Decision) -> tuple[str, str] | None:
        """Guidance stopped for missing telemetry or heartbeats: stop streaming, wait for the
        link, re-synchronise, offer resume. None: resume (offboard to be re-entered); else the
        flight outcome."""
        cfg = self.config
        clock = self.vehicle.clock
        t_stop = clock.now()
        where = self._progress_text()
        await self.vehicle.stop_streaming()
        failsafe = "the vehicle's failsafe has control (COM_OF_LOSS_T/COM_OBL_RC_ACT, NAV_DLL_ACT)"
        self._link_status(
            RunnerPhase.LINK_LOST,
            "degraded",
            f"link-lost: {d.reason}; stopped streaming at {where}, {failsafe}",
            False,
        )
        deadline = None if cfg.link_wait_s is None else t_stop + cfg.link_wait_s
        declared = False
        t_hb_back: float | None = None
        while True:
            snap = self.vehicle.snapshot()
            now = clock.now()
            last_hb = snap.heartbeat_t_s if snap.heartbeat_t_s is not None else snap.mode_t_s
            hb_age = math.inf if last_hb is None else now - last_hb
            if hb_age > cfg.link_lost_after_s:
                t_hb_back = None
                if not declared:
                    declared = True
                    self._link_status(
                        RunnerPhase.LINK_LOST,
                        "lost",
                        f"link-lost: no HEARTBEAT from the autopilot for {hb_age:.1f} s "
                        f"(guidance stopped at {where}); {failsafe}",
                        False,
                    )
            elif last_hb is not None and last_hb > t_stop:
                t_hb_back = last_hb if t_hb_back is None else t_hb_back
                fresh_pos = (
                    snap.pos_t_s is not None
                    and snap.pos_t_s > max(t_stop, t_hb_back - 1.0)
                    and snap.position_age_s(now) < self.loop.config.stale_after_s
                )
                mode_fresh = snap.mode_t_s is not None and snap.mode_t_s > t_stop
                if fresh_pos and mode_fresh:
                    return await self._link_restored(t_stop, where)
                if not fresh_pos and now - t_hb_back > cfg.telemetry_wait_s:
                    # heartbeats come, positions do not: the estimate is lost, not the link
                    if snap.flight_mode == FlightMode.OFFBOARD:
                        with contextlib.suppress(VehicleError):
                            await self.vehicle.stop_offboard()
                    self._set_phase(RunnerPhase.HOLDING, d.reason)
                    return "failsafe", (
                        f"{d.reason}; heartbeats arrive but positions do not: stopped "
                        f"streaming, vehicle in {self.vehicle.snapshot().flight_mode.label}"
                    )
            if deadline is not None and now > deadline:
                return "link-lost", (
                    f"no link for {now - t_stop:.0f} s (limit {cfg.link_wait_s:g} s); "
                    f"the vehicle's failsafe keeps control (last mode {snap.flight_mode.label})"
                )
            await clock.sleep(0.1)

    async def _link_restored(self, t_stop: float, where: str) -> tuple[str, str] | None:
        """The link is back: report the vehicle's state, then do what the operator (or
        ``after_link_restored``) says. None: resume."""
        cfg = self.config
        clock = self.vehicle.clock
        self._link_choice = None if cfg.after_link_restored == "wait" else cfg.after_link_restored
        deadline = None if cfg.link_wait_s is None else t_stop + cfg.link_wait_s
        reported = False
        while True:
            snap = self.vehicle.snapshot()
            now = clock.now()
            gap = now - t_stop
            state = (
                f"vehicle {snap.flight_mode.label}, {'armed' if snap.armed else 'disarmed'}, "
                f"{snap.landed_state.label.lower().replace('_', ' ')}"
            )
            if not snap.armed or snap.landed_state == LandedState.ON_GROUND:
                self._set_phase(RunnerPhase.DONE, f"link-restored: not resumable ({state})")
                return "failsafe", (
                    f"link lost for {gap:.1f} s; on reconnection the {state} (its failsafe "
                    "ended the flight)"
                )
            if snap.heartbeat_t_s is not None and not snap.link_ok(cfg.link_lost_after_s):
                return await self._link_loss(
                    Decision(now, None, Action.HOLD, "the link was lost again")
                )
            if not reported:
                reported = True
                self._link_status(
                    RunnerPhase.LINK_RESTORED,
                    "restored",
                    f"link-restored: resumable ({state}; guidance stopped {gap:.1f} s ago at "
                    f"{where}, mission progress kept): resume_after_link_loss() re-enters "
                    "offboard and continues from where the vehicle is, or land / rtl / hold",
                    True,
                )
            choice, self._link_choice = self._link_choice, None
            if choice == "resume":
                return None
            if choice in ("land", "rtl"):
                self._set_phase(RunnerPhase.LANDING, f"{choice} after the link loss")
                if choice == "land":
                    await self.vehicle.land()
                else:
                    await self.vehicle.return_to_launch()
                if cfg.wait_disarm:
                    if not await self._wait_for_disarm():
                        return "failed", (
                            f"{choice} after the link loss; not disarmed within "
                            f"{cfg.land_timeout_s:g} s"
                        )
                    await self._wait_for(lambda s: s.landed_state == LandedState.ON_GROUND, 3.0)
                return "aborted", f"operator requested {choice} after the link loss"
            if choice == "hold":
                self._set_phase(RunnerPhase.HOLDING, "hold after the link loss")
                if snap.flight_mode != FlightMode.HOLD:
                    await self.vehicle.hold()
                return "aborted", "operator requested hold after the link loss"
            if deadline is not None and now > deadline:
                return "link-lost", (
                    f"link restored but no decision within {cfg.link_wait_s:g} s of the loss; "
                    f"vehicle left in {snap.flight_mode.label}"
                )
            await clock.sleep(0.1)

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
        assert self.recorder is not None and self.path is not None and self.loop is not None
        g = d.guidance
        sp = d.setpoint if d.setpoint is not None else None
        sp_pos = sp_vel = None
        if isinstance(sp, VelocitySetpoint):
            sp_vel = sp.vel_ned_m_s
        elif isinstance(sp, PositionSetpoint):
            sp_pos, sp_vel = sp.pos_ned_m, sp.vel_ned_m_s
        truth_ct = None
        if snap.truth_pos_ned_m is not None and g is not None and d.phase != Phase.TRANSIT:
            truth_ct = self._distance_to_path(
                np.asarray(snap.truth_pos_ned_m), int(g.segment_index)
            )
        interval = None if self._last_sent_t is None else t_sent - self._last_sent_t
        if sp is not None:
            self._last_sent_t = t_sent
        pos, vel = snap.pos_ned_m, snap.vel_ned_m_s
        xs = _vec3(g.x_star) if g is not None else None
        dv = _vec3(g.d_vec) if g is not None else None
        in_path = g is not None and d.phase != Phase.TRANSIT
        row = TickRecord(
            t_s=now,
            phase=d.phase.value,
            mode=snap.flight_mode.label,
            armed=snap.armed,
            est_n_m=pos[0] if pos else None,
            est_e_m=pos[1] if pos else None,
            est_d_m=pos[2] if pos else None,
            est_vn_m_s=vel[0] if vel else None,
            est_ve_m_s=vel[1] if vel else None,
            est_vd_m_s=vel[2] if vel else None,
            pos_age_s=snap.position_age_s(now) if snap.pos_t_s is not None else None,
            sp_kind=(
                "none"
                if sp is None
                else "velocity"
                if isinstance(sp, VelocitySetpoint)
                else "position"
                if isinstance(sp, PositionSetpoint)
                else "rate"
                if isinstance(sp, RateSetpoint)
                else "other"
            ),
            sp_n_m=sp_pos[0] if sp_pos else None,
            sp_e_m=sp_pos[1] if sp_pos else None,
            sp_d_m=sp_pos[2] if sp_pos else None,
            sp_vn_m_s=sp_vel[0] if sp_vel else None,
            sp_ve_m_s=sp_vel[1] if sp_vel else None,
            sp_vd_m_s=sp_vel[2] if sp_vel else None,
            sp_yaw_rad=getattr(sp, "yaw_rad", None),
            guards=";".join(d.guards),
            xstar_n_m=xs[0] if xs and in_path else None,
            xstar_e_m=xs[1] if xs and in_path else None,
            xstar_d_m=xs[2] if xs and in_path else None,
            d_n_m=dv[0] if dv and in_path else None,
            d_e_m=dv[1] if dv and in_path else None,
            d_d_m=dv[2] if dv and in_path else None,
            cross_track_m=float(g.distance_m) if in_path else None,
            segment_index=int(g.segment_index) if in_path else None,
            segment_kind=str(g.segment_kind) if in_path else "",
            segment_progress=float(g.segment_progress) if in_path else None,
            mission_progress=float(g.mission_progress) if in_path else None,
            eta_trav_m_s=float(g.eta_trav) if in_path else None,
            stale=d.stale,
            action=d.action.value,
            events=";".join(f"{e.kind}: {e.detail}" for e in d.events),
            loop_latency_s=t_sent - deadline,
            tick_interval_s=interval,
            telemetry_latency_s=(t_sent - snap.pos_t_s) if snap.pos_t_s is not None else None,
            truth_n_m=snap.truth_pos_ned_m[0] if snap.truth_pos_ned_m else None,
            truth_e_m=snap.truth_pos_ned_m[1] if snap.truth_pos_ned_m else None,
            truth_d_m=snap.truth_pos_ned_m[2] if snap.truth_pos_ned_m else None,
            truth_cross_track_m=truth_ct,
        )
        self.recorder.write(row)
        for e in d.events:
            self._events.append((e.t_s, e.kind, e.detail))
        phase = {
            Phase.TRANSIT: RunnerPhase.TRANSIT,
            Phase.FOLLOW: RunnerPhase.FOLLOW,
            Phase.FINISH: RunnerPhase.FINISH,
            Phase.DONE: RunnerPhase.FINISH,
        }[d.phase]
        self.status = RunnerStatus(
            phase=phase,
            t_s=now,
            message=d.reason,
            segment_index=row.segment_index,
            segment_count=len(self.path),
            segment_kind=row.segment_kind,
            segment_progress=row.segment_progress,
            mission_progress=row.mission_progress,
            cross_track_m=row.cross_track_m,
            eta_trav_m_s=row.eta_trav_m_s,
            mode=snap.flight_mode.label,
            paused=self.loop.state.paused,
            pos_ned_m=pos,
            decision=d,
            heartbeat_age_s=snap.heartbeat_age_s(now) if snap.heartbeat_t_s is not None else None,
        )
        if self.on_tick is not None:
            self.on_tick(self.status)

    def _distance_to_path(self, p: np.ndarray, index: int) -> float:
        assert self.path is not None
        segs = self.path.segments
        near = [segs[i] for i in (index - 1, index, index + 1) if 0 <= i < len(segs)]
        return min(float(s.distance(p)) for s in near)

    async def _finish(self, d: Decision) -> tuple[str, str]:
        """Carry out the loop's final action."""
        reason = d.reason
        if d.action == Action.STOP_STREAMING:
            # Never fight the pilot: command nothing, just report.
            self._set_phase(RunnerPhase.DONE, reason)
            return "pilot-takeover", reason
        if d.action == Action.HOLD:
            self._set_phase(RunnerPhase.HOLDING, reason)
            await self.vehicle.stop_offboard()
            outcome = (
                "completed"
                if reason == "mission complete"
                else ("aborted" if reason.startswith("operator") else "failsafe")
            )
            return outcome, reason
        if d.action == Action.LAND:
            self._set_phase(RunnerPhase.LANDING, reason)
            await self.vehicle.land()
        elif d.action == Action.RTL:
            self._set_phase(RunnerPhase.LANDING, reason + " (returning to launch)")
            await self.vehicle.return_to_launch()
        outcome = "completed" if reason == "mission complete" else "aborted"
        if self.config.wait_disarm:
            down = await self._wait_for_disarm()
            if not down:
                return "failed", f"{reason}; not disarmed within {self.config.land_timeout_s:g} s"
            # Disarm (heartbeat) and landed state (EXTENDED_SYS_STATE) arrive separately.
            await self._wait_for(lambda s: s.landed_state == LandedState.ON_GROUND, 3.0)
        return outcome, reason

    async def _wait_for_disarm(self) -> bool:
        clock = self.vehicle.clock
        t_end = clock.now() + self.config.land_timeout_s
        while clock.now() < t_end:
            if not self.vehicle.snapshot().armed:
                return True
            await clock.sleep(0.1)
        return False

    async def _abort_outside_loop(self) -> tuple[str, str]:
        kind = self._abort
        assert kind is not None
        if kind == ControlKind.LAND:
            await self.vehicle.land()
            if self.config.wait_disarm:
                await self._wait_for_disarm()
        elif kind == ControlKind.RTL:
            await self.vehicle.return_to_launch()
            if self.config.wait_disarm:
                await self._wait_for_disarm()
        else:
            await self.vehicle.hold()
        return "aborted", f"operator requested {kind.value}"

    async def _safe_hold(self) -> None:
        with contextlib.suppress(Exception):
            if self.vehicle.snapshot().armed:
                await self.vehicle.hold()

    def _safe_hold_sync(self) -> None:
        with contextlib.suppress(Exception):
            if self.vehicle.snapshot().armed:
                self.vehicle.emergency_hold()

    async def _safe_land(self) -> None:
        with contextlib.suppress(Exception):
            await self.vehicle.land()

    def summarize(self, outcome: str, reason: str) -> FlightSummary:
        """The FlightSummary so far with this outcome and reason (also after a cancel)."""
        resets = self.loop.state.resets if self.loop is not None else 0
        events = sorted(self._events, key=lambda e: e[0])
        if self.recorder is not None:
            s = self.recorder.summary(outcome, reason, events, resets)
        else:
            s = FlightSummary(outcome=outcome, reason=reason, events=events, estimate_resets=resets)
        snap = self.vehicle.snapshot()
        s.landed = snap.landed_state == LandedState.ON_GROUND
        s.disarmed = not snap.armed
        return s


def _request(kind: ControlKind, speed: float | None, ramp_s: float):
    from gcs.offboard.guidance_loop import ControlRequest

    return ControlRequest(kind, speed_m_s=speed, ramp_s=ramp_s)
