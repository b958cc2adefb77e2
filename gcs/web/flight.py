"""The vehicle side of the web app: link, mission runner and simulator child, as one facade.

A thin layer: flight logic lives in `gcs.offboard` (MissionRunner, MavsdkVehicle). This module
only owns their lifetimes, turns their state into the telemetry frame the browser draws, and
maps refusals to errors with reasons. The lifespan calls `start()` / `stop()`.

Link state (QGroundControl's rule): "ok" while heartbeats arrive, "lost" when the last one is
older than LINK_LOST_AFTER_S (3.5 s), "connecting" before the first, "none" without a vehicle.
Only the autopilot's own HEARTBEAT counts (``VehicleSnapshot.heartbeat_t_s``; a radio's
RADIO_STATUS does not). While it is lost, commands are refused at once (the vehicle and the
runner say why), never queued. After a link loss the runner's status (guidance ``link``,
``resumable``) says when the mission can go on: POST /api/vehicle/mission/resume-after-link-loss.
With no mission flying, a link lost for RECONNECT_AFTER_S is reopened by itself until the
autopilot's heartbeats are seen again (``reconnects`` counts it).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable
from dataclasses import asdict, is_dataclass, replace
from typing import Any

from contract.modes import FlightMode
from contract.telemetry import LINK_LOST_AFTER_S, VehicleSnapshot
from gcs.logs.recording import FlightRecording
from gcs.mission.model import Mission
from gcs.offboard.confirm import ARM_HOLD_S, Shows, armed, confirm, in_mode, taking_off
from gcs.offboard.mavsdk_vehicle import MavsdkVehicle
from gcs.offboard.outcome import FlightOutcome
from gcs.offboard.runner import (
    LinkLostError,
    MissionRunner,
    PreflightError,
    RunnerConfig,
    RunnerPhase,
)
from gcs.offboard.vehicle import Vehicle, VehicleError
from gcs.web.controls import controls
from gcs.web.instruments import FlightTimer, vehicle_part
from gcs.web.instruments import num as _num
from gcs.web.instruments import vec as _vec
from gcs.web.sim_child import SimChild

log = logging.getLogger(__name__)

STATUS_TEXTS_SENT = 8
RETRY_CONNECT_S = 2.0
LINK_CHECK_S = 1.0
RECONNECT_AFTER_S = 6.0  # heartbeat missing this long with no mission: reopen the link
START_CONFIRM_S = 30.0  # preflight health wait + arm confirmation
ACTIVE_PHASES = {p for p in RunnerPhase if p not in (RunnerPhase.IDLE, RunnerPhase.DONE)}


class CommandRefused(Exception):
    """A command the vehicle or the runner did not accept; `reason` says why."""

    def __init__(self, command: str, reason: str, status_code: int = 409) -> None:
        super().__init__(f"{command}: {reason}")
        self.command = command
        self.reason = reason
        self.status_code = status_code


def _plain(v: Any) -> Any:
    """A runner status extra (a dict or a dataclass) as plain JSON data; None stays None."""
    if v is None or isinstance(v, dict):
        return v
    if is_dataclass(v) and not isinstance(v, type):
        return asdict(v)
    return None


class FlightService:
    """Owns the vehicle link, the mission runner and (with `sim`) the simulator child.

    connect_url: MAVSDK URL of the vehicle (None with sim: the child's); sim: start the
    simulator; loop_rate_hz: guidance rate of the runner; vehicle_factory: builds the Vehicle
    from a URL (MavsdkVehicle by default); runner_config: the runner's settings (rate_hz is
    loop_rate_hz); flights_dir: where each flight's record, .tlog and summary go
    (gcs.logs.recording; None: not recorded). Nothing happens until `start()`.
    """

    def __init__(
        self,
        connect_url: str | None = None,
        sim: bool = False,
        loop_rate_hz: float = 50.0,
        sim_args: tuple[str, ...] = (),
        vehicle_factory: Callable[[str], Vehicle] | None = None,
        runner_config: RunnerConfig | None = None,
        flights_dir: Any = None,
    ) -> None:
        self.connect_url = connect_url
        self.sim = SimChild(extra_args=sim_args) if sim else None
        self.loop_rate_hz = loop_rate_hz
        self._factory = vehicle_factory or (lambda url: MavsdkVehicle(url))
        self.runner_config = runner_config or RunnerConfig()
        self.vehicle: Vehicle | None = None
        self.connected_once = False
        self.connect_error: str | None = None
        self.runner: MissionRunner | None = None
        self.runner_task: asyncio.Task | None = None
        self.last_summary: dict[str, Any] | None = None
        self.flown_mission_name: str | None = None
        self.flown_mission: dict[str, Any] | None = None
        self._connect_task: asyncio.Task | None = None
        self._seq = 0
        self.flights = 0
        self._preparing = False
        self.reconnects = 0
        self.recording = FlightRecording(flights_dir)
        self._timer = FlightTimer()

    # -- lifetime ----------------------------------------------------------------------------
    @property
    def url(self) -> str | None:
        """The MAVLink URL flown (None without a vehicle)."""
        if self.sim is not None:
            return self.sim.url if self.sim.api_port else None
        return self.connect_url

    @property
    def kind(self) -> str:
        """'none', 'sim' or the connection URL."""
        if self.sim is not None:
            return "sim"
        return self.connect_url or "none"

    async def start(self) -> None:
        """Start the simulator (if any) and begin connecting in the background."""
        if self.sim is not None:
            await self.sim.start()
        url = self.url
        if url is None:
            return
        self.vehicle = self._factory(self.recording.wrap(url))
        self._connect_task = asyncio.create_task(self._connect_loop(), name="vehicle-connect")

    async def _connect_loop(self) -> None:
        assert self.vehicle is not None
        while True:
            if self.sim is not None and not self.sim.running:
                self.connect_error = self.sim.exit_reason()
                log.error("cannot connect: %s", self.connect_error)
                return
            try:
                await self.vehicle.connect(timeout_s=5.0)
            except VehicleError as e:
                self.connect_error = e.reason
                log.warning("vehicle link: %s; retrying", e.reason)
                await asyncio.sleep(RETRY_CONNECT_S)
                continue
            self.connected_once = True
            self.connect_error = None
            log.info("vehicle connected at %s", self.url)
            await self._supervise_link()
            return

    async def _supervise_link(self) -> None:
        """Recover the link by itself: while no mission flies and the autopilot's heartbeat
        has been missing for RECONNECT_AFTER_S, close the vehicle link and open it again
        (fresh MAVSDK instance and subscriptions), every RECONNECT_AFTER_S until heartbeats
        are seen again. (A flood of datagrams once left it "lost" until a restart.) During a
        mission the runner owns link loss (hold, resume-after-link-loss)."""
        assert self.vehicle is not None
        while True:
            await asyncio.sleep(LINK_CHECK_S)
            if self.mission_active or self._preparing:
                continue
            state, age = self.link_state(self.vehicle.snapshot())
            if state != "lost" or age is None or age < RECONNECT_AFTER_S:
                continue
            log.warning("no autopilot heartbeat for %.1f s: reopening the link to %s",
                        age, self.url)
            self.reconnects += 1
            with contextlib.suppress(Exception):
                await self.vehicle.close()
            try:
                await self.vehicle.connect(timeout_s=5.0)
                self.connect_error = None
            except VehicleError as e:
                self.connect_error = e.reason

    async def stop(self) -> None:
        """Stop flying (vehicle left in Hold), close the link, stop the simulator."""
        if self._connect_task is not None:
            self._connect_task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._connect_task
        if self.runner_task is not None and not self.runner_task.done():
            # The runner commands Hold when cancelled: never leave a vehicle streaming.
            self.runner_task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await asyncio.wait_for(self.runner_task, 5.0)
        if self.vehicle is not None:
            with contextlib.suppress(Exception):
                await self.vehicle.close()
        self.recording.stop()
        if self.sim is not None:
            await self.sim.stop()

    # -- state -------------------------------------------------------------------------------
    def _require_vehicle(self, command: str) -> Vehicle:
        if self.vehicle is None:
            raise CommandRefused(
                command, "no vehicle: start the server with --sim or --connect URL", 503
            )
        if not self.connected_once:
            why = f" ({self.connect_error})" if self.connect_error else ""
            raise CommandRefused(command, f"not connected to the vehicle yet{why}", 503)
        return self.vehicle

    @property
    def mission_active(self) -> bool:
        """Whether a mission flight is in progress."""
        return self.runner_task is not None and not self.runner_task.done()

    def link_state(self, snap: VehicleSnapshot | None) -> tuple[str, float | None]:
        """(state, heartbeat age [s]) by QGroundControl's 3.5 s rule."""
        if self.vehicle is None:
            return "none", None
        last = None
        if snap is not None:  # a vehicle without separate heartbeats: its mode reports
            last = snap.heartbeat_t_s if snap.heartbeat_t_s is not None else snap.mode_t_s
        if snap is None or not self.connected_once or last is None:
            return "connecting", None
        age = max(0.0, snap.t_s - last)
        return ("lost" if age > LINK_LOST_AFTER_S else "ok"), age

    def telemetry(self) -> dict[str, Any]:
        """One telemetry frame (JSON-ready): link, vehicle state, guidance, status texts."""
        self._seq += 1
        snap = self.vehicle.snapshot() if self.vehicle is not None and self.connected_once else None
        state, age = self.link_state(snap)
        frame: dict[str, Any] = {
            "type": "telemetry",
            "seq": self._seq,
            "server_time_s": time.time(),
            "t_s": round(snap.t_s, 3) if snap is not None else None,
            "link": {
                "state": state,
                "heartbeat_age_s": None if age is None else round(age, 3),
                "lost_after_s": LINK_LOST_AFTER_S,
                "url": self.url,
                "error": self.connect_error,
            },
            "vehicle": vehicle_part(
                snap, self._timer.update(snap.t_s, snap.armed) if snap is not None else None),
            "guidance": self._guidance_part(),
            "status_texts": [
                {"t_s": round(m.t_s, 3), "severity": m.severity, "text": m.text}
                for m in (snap.status_texts[-STATUS_TEXTS_SENT:] if snap is not None else ())
            ],
        }
        frame["controls"] = controls(frame["link"], frame["vehicle"], frame["guidance"])
        return frame

    def _guidance_part(self) -> dict[str, Any]:
        runner = self.runner
        if runner is None:
            return {"state": "idle", "active": False, "mission": None, "summary": None}
        st = runner.status
        d = st.decision
        g = d.guidance if d is not None else None
        sp = d.setpoint if d is not None else None
        following = st.phase in (RunnerPhase.FOLLOW, RunnerPhase.FINISH)
        return {
            "state": st.phase.value,
            "active": self.mission_active,
            "mission": self.flown_mission_name,
            "flight": self.flights,
            "message": st.message,
            "segment_index": st.segment_index,
            "segment_count": st.segment_count,
            "segment_type": st.segment_kind or None,
            "segment_progress": _num(st.segment_progress),
            "mission_progress": _num(st.mission_progress),
            "cross_track_m": _num(st.cross_track_m),
            "speed_m_s": _num(st.eta_trav_m_s),
            "paused": st.paused,
            "link": st.link,
            "resumable": st.resumable,
            "x_star_ned_m": _vec(g.x_star) if g is not None and following else None,
            "d_ned_m": _vec(g.d_vec) if g is not None and following else None,
            "setpoint_vel_ned_m_s": _vec(getattr(sp, "vel_ned_m_s", None)),
            "setpoint_pos_ned_m": _vec(getattr(sp, "pos_ned_m", None)),
            "summary": self.last_summary,
            "travel_planner": _plain(getattr(st, "travel_planner", None)),
        }

    # -- commands ----------------------------------------------------------------------------
    async def _vehicle_command(self, command: str, call: Callable[[Vehicle], Any],
                               shows: Shows, what: str, hold_s: float = 0.0) -> str:
        """Send the command, then wait until telemetry shows ``what`` (gcs.offboard.confirm);
        a refusal or an undone command is a 409 with the vehicle's reason."""
        vehicle = self._require_vehicle(command)
        since = vehicle.clock.now()
        try:
            await call(vehicle)
            await confirm(vehicle, command, shows, since, what, hold_s=hold_s)
        except VehicleError as e:
            raise CommandRefused(command, e.reason) from None
        return f"done: {what}"

    async def arm(self) -> str:
        """Arm the motors (done when telemetry shows armed for ARM_HOLD_S)."""
        return await self._vehicle_command("arm", lambda v: v.arm(), armed, "armed",
                                           ARM_HOLD_S)

    async def takeoff(self, altitude_m: float) -> str:
        """Take off to altitude_m [m above home] (done when telemetry shows it taking off)."""
        return await self._vehicle_command("takeoff", lambda v: v.takeoff(altitude_m),
                                           taking_off, "taking off")

    async def kill(self) -> str:
        """Flight termination: stop the motors now, in the air too (emergency disarm).
        Sent at once, before anything else; a running mission then ends by itself (the
        guidance loop's mode guard sees the disarm and stops streaming, commanding nothing).
        Done when telemetry shows the vehicle disarmed."""
        vehicle = self._require_vehicle("kill")
        if not callable(getattr(vehicle, "kill", None)):
            raise CommandRefused("kill", "this vehicle link has no emergency disarm")
        return await self._vehicle_command("kill", lambda v: v.kill(),
                                           lambda s: not s.armed, "disarmed")

    async def _abort(self, command: str, runner_call: str, vehicle_call: str) -> str:
        if self.mission_active and self.runner is not None:
            try:
                getattr(self.runner, runner_call)()
            except LinkLostError as e:
                raise CommandRefused(command, str(e)) from None
            return "mission aborted"
        mode = {"hold": FlightMode.HOLD, "land": FlightMode.LAND, "rtl": FlightMode.RTL}[command]
        return await self._vehicle_command(command, lambda v: getattr(v, vehicle_call)(),
                                           in_mode(mode), f"mode {mode.label}")

    async def hold(self) -> str:
        """Hold position (ends a running mission with Hold)."""
        return await self._abort("hold", "hold", "hold")

    async def land(self) -> str:
        """Land where the vehicle is (ends a running mission)."""
        return await self._abort("land", "land", "land")

    async def rtl(self) -> str:
        """Return to launch (ends a running mission)."""
        return await self._abort("rtl", "rtl", "return_to_launch")

    def busy_refusal(self, command: str) -> CommandRefused | None:
        """The refusal for a start while a mission is running or being prepared (else None)."""
        if self.mission_active or self._preparing:
            return CommandRefused(command, "a mission is already running: hold or land first")
        return None

    async def start_mission(self, mission: Mission, name: str,
                            document: dict[str, Any] | None = None,
                            budget_s: float = 5.0) -> str:
        """Fly `mission` (preflight, arm, take off, follow the path, finish) in the background;
        the preflight runs in a worker thread and must finish within budget_s [s]."""
        busy = self.busy_refusal("start")
        if busy is not None:
            raise busy
        vehicle = self._require_vehicle("start")
        config = replace(self.runner_config, rate_hz=self.loop_rate_hz,
                         record_path=self.recording.begin(name))
        runner = MissionRunner(vehicle, mission, config)
        self._preparing = True  # a second start meanwhile is refused, not prepared twice
        try:  # preflight (path compile, fence) off the event loop, within the budget
            await asyncio.wait_for(asyncio.to_thread(runner.prepare), budget_s)
        except PreflightError as e:
            self.recording.discard()
            raise CommandRefused("start", str(e)) from None
        except TimeoutError:
            self.recording.discard()
            raise CommandRefused("start", f"preflight took over {budget_s:g} s", 503) from None
        finally:
            self._preparing = False
        self.runner = runner
        self.flown_mission_name = name
        self.flown_mission = document
        self.last_summary = None
        self.flights += 1
        self.runner_task = asyncio.create_task(self._run(runner), name="mission-runner")
        await self._armed_and_away(runner)
        return f"flying {name!r} ({len(mission.segments)} segments)"

    async def _armed_and_away(self, runner: MissionRunner) -> None:
        """Answer a start only once the runner is past arming (telemetry showed the vehicle
        armed and taking off: gcs.offboard.phases) or has ended; an end before that is the
        vehicle's refusal, a 409 with its reason. Waits at most START_CONFIRM_S."""
        clock = runner.vehicle.clock
        deadline = clock.now() + START_CONFIRM_S
        early = {RunnerPhase.IDLE, RunnerPhase.PREFLIGHT, RunnerPhase.ARMING}
        while (self.runner_task is not None and not self.runner_task.done()
               and runner.status.phase in early and clock.now() < deadline):
            await clock.sleep(0.05)
        if self.runner_task is not None and self.runner_task.done():
            summary = self.last_summary or {}
            if summary.get("outcome") != FlightOutcome.COMPLETED:
                raise CommandRefused("start", str(summary.get("reason") or "flight ended"))

    async def _run(self, runner: MissionRunner) -> None:
        try:
            summary = await runner.run()
            self.last_summary = summary.to_dict()
        except asyncio.CancelledError:
            self.last_summary = {"outcome": FlightOutcome.ABORTED, "reason": "server stopping"}
            raise
        except Exception as e:  # the runner reports flight outcomes; this is a defect
            log.exception("mission runner crashed")
            self.last_summary = {"outcome": FlightOutcome.FAILED, "reason": f"runner error: {e}"}
            return
        finally:
            self.recording.end(self.last_summary)
        log.info("flight ended: %s (%s)", summary.outcome, summary.reason)

    def _live(self, command: str, call: Callable[[MissionRunner], None]) -> str:
        if not self.mission_active or self.runner is None:
            raise CommandRefused(command, "no mission is running")
        try:
            call(self.runner)
        except ValueError as e:
            raise CommandRefused(command, str(e)) from None
        return "accepted"

    def pause(self) -> str:
        """Stop on the path and hold there (eta_trav ramps to 0)."""
        return self._live("pause", lambda r: r.pause())

    def resume(self) -> str:
        """Continue after pause."""
        return self._live("resume", lambda r: r.resume())

    def reverse(self) -> str:
        """Fly back along the path."""
        return self._live("reverse", lambda r: r.reverse())

    def set_speed(self, speed_m_s: float) -> str:
        """New travel speed along the path [m/s] (negative: backwards)."""
        return self._live("speed", lambda r: r.set_speed(speed_m_s))

    def resume_after_link_loss(self) -> str:
        """Re-enter offboard and go on with the mission from where the vehicle is, once the
        guidance status says "link-restored" and resumable."""
        return self._live("resume-after-link-loss", lambda r: r.resume_after_link_loss())
