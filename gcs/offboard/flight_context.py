"""The state one flight's collaborators share: the vehicle, the config, the status and events.

``FlightContext`` is what the runner's parts (live controls, phases, link-loss handling, the
guidance task) read and write instead of each other: the latest ``RunnerStatus`` (reported
through ``on_tick``), the event log (time [s, vehicle clock], kind, detail), the compiled path
and guidance loop once preflight built them, the operator's pending abort and the operator's
decision after a link loss. It also holds the small waits every phase uses.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath
from gcs.offboard.guidance.guidance_loop import ControlKind, GuidanceLoop
from gcs.offboard.runner_config import RunnerConfig
from gcs.offboard.runner_status import RunnerPhase, RunnerStatus
from gcs.offboard.vehicle import Vehicle

log = logging.getLogger("gcs.offboard.runner")


@dataclass
class FlightContext:
    """One flight's shared state (see the module docstring).

    abort: the operator's hold / land / rtl, seen by the phases before guidance runs (None:
    none). link_choice: what to do after a link loss ("resume", "hold", "land", "rtl"; None:
    not decided yet).
    """

    vehicle: Vehicle
    config: RunnerConfig
    on_tick: Callable[[RunnerStatus], None] | None = None
    status: RunnerStatus = field(default_factory=lambda: RunnerStatus(RunnerPhase.IDLE))
    events: list[tuple[float, str, str]] = field(default_factory=list)
    path: CompiledPath | None = None
    loop: GuidanceLoop | None = None
    abort: ControlKind | None = None
    link_choice: str | None = None

    # -- status and events ------------------------------------------------------------------
    def event(self, t_s: float, kind: str, detail: str) -> None:
        """Log an event at t_s [s, vehicle clock]."""
        self.events.append((t_s, kind, detail))
        log.info("%.2f %s: %s", t_s, kind, detail)

    def report(self) -> None:
        """Hand the current status to ``on_tick``."""
        if self.on_tick is not None:
            self.on_tick(self.status)

    def set_phase(self, phase: RunnerPhase, message: str = "") -> None:
        """Enter ``phase`` (an event when there is a message) and report it."""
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
            self.event(snap.t_s, phase.value, message)
        self.report()

    def link_status(self, phase: RunnerPhase, link: str, message: str, resumable: bool) -> None:
        """Report a link state (an event "link" when phase, link or resumable changed)."""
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
            self.event(snap.t_s, "link", message)
        self.report()

    # -- waits ------------------------------------------------------------------------------
    async def wait_for(
        self, cond: Callable[[VehicleSnapshot], bool], timeout_s: float, poll_s: float = 0.05
    ) -> VehicleSnapshot | None:
        """The first snapshot meeting ``cond`` within timeout_s [s]; None on timeout or when
        the operator asked for an abort meanwhile."""
        clock = self.vehicle.clock
        t_end = clock.now() + timeout_s
        while True:
            snap = self.vehicle.snapshot()
            if cond(snap):
                return snap
            if clock.now() >= t_end:
                return None
            if self.abort is not None:
                return None
            await clock.sleep(poll_s)

    async def wait_for_disarm(self) -> bool:
        """True once disarmed within ``land_timeout_s`` (polled every 0.1 s)."""
        clock = self.vehicle.clock
        t_end = clock.now() + self.config.land_timeout_s
        while clock.now() < t_end:
            if not self.vehicle.snapshot().armed:
                return True
            await clock.sleep(0.1)
        return False

    # -- best-effort commands ---------------------------------------------------------------
    async def safe_hold(self) -> None:
        """Hold if armed; errors ignored (the flight is ending anyway)."""
        with contextlib.suppress(Exception):
            if self.vehicle.snapshot().armed:
                await self.vehicle.hold()

    def safe_hold_sync(self) -> None:
        """``emergency_hold`` if armed, without the event loop; errors ignored."""
        with contextlib.suppress(Exception):
            if self.vehicle.snapshot().armed:
                self.vehicle.emergency_hold()

    async def safe_land(self) -> None:
        """Land; errors ignored."""
        with contextlib.suppress(Exception):
            await self.vehicle.land()
