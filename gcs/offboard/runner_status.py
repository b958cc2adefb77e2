"""What the mission runner is doing now: ``RunnerPhase`` and the ``RunnerStatus`` it reports
after every tick and phase change (progress lines, the web app, scenario scripts)."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

from contract.modes import FlightMode
from gcs.offboard.guidance.guidance_loop import Decision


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


@dataclass(frozen=True)
class RunnerStatus:
    """What the runner is doing now (for progress lines, the web app and scenario scripts).

    t_s: vehicle clock [s]; segment_index / segment_count / segment_kind; progress 0..1;
    cross_track_m: |D| against the estimate [m]; mode: flight mode reported (MAVSDK label);
    eta_trav_m_s; pos_ned_m: estimate [m]; decision: the last tick's Decision (None outside
    the loop). link: "ok" | "degraded" (guidance suspended for missing telemetry, heartbeat not
    yet 3.5 s old) | "lost" (no autopilot HEARTBEAT for link_lost_after_s) | "restored";
    resumable: the operator may ``resume_after_link_loss()`` now; heartbeat_age_s [s].
    travel_planner: the coefficient planner's ``{"state": "clear|slowing|blocked|waiting|
    reversing|dropout|override|stopped", "clearance_m": float | None, "waiting_s": float,
    "message": "blocked: obstacle 1.8 m ahead, waiting 6 s"}`` (None: no planner).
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
    mode: str = FlightMode.UNKNOWN.label
    paused: bool = False
    pos_ned_m: tuple[float, float, float] | None = None
    decision: Decision | None = None
    link: str = "ok"
    resumable: bool = False
    heartbeat_age_s: float | None = None
    travel_planner: dict[str, Any] | None = None
