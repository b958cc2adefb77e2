"""How the mission runner flies: ``RunnerConfig`` (times [s], speeds [m/s], rates [Hz]).

Validated at construction (ValueError naming the field); the runner only reads it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contract.telemetry import LINK_LOST_AFTER_S as DEFAULT_LINK_LOST_AFTER_S
from gcs.mission.geometry import CompiledPath
from gcs.mission.model import Mission
from gcs.offboard.guidance.guards import SafetyLimits
from gcs.offboard.guidance.guidance_loop import Controller, GuidanceConfig, YawPolicy

AFTER_LINK_RESTORED = ("wait", "resume", "hold", "land", "rtl")
"""What ``RunnerConfig.after_link_restored`` may say."""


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


def timing_at_sim_speed(speed: float, stall_s: float | None = 0.5) -> dict[str, Any]:
    """RunnerConfig keyword arguments for a simulator run at ``speed`` x real time
    (``python -m sim_bridge --speed K``, a vehicle clock ``RealClock(speed=K)``).

    The vehicle clock then runs K times faster than the wall clock, but the simulator's
    heartbeat, offboard-loss and link timers run on the wall clock (docs/testing.md, "Simulated
    time over MAVLink"), and so do the process stalls a loaded machine causes. So every time
    that stands for one of those is K x its wall-clock value: the offboard pre-stream (1.5 s)
    and its timeout (6 s), ``link_lost_after_s`` (3.5 heartbeat periods: unscaled, at 3x it is
    little more than one period, and one late heartbeat declared the link lost mid-flight),
    and, unless ``stall_s`` is None, the watchdog margin and the stale/hold telemetry limits
    (``stall_s`` / ``stall_s`` / 2 x ``stall_s`` of wall clock; the defaults are 0.5 / 0.5 /
    1 s). Pass the result as ``RunnerConfig(**timing_at_sim_speed(k), ...)``."""
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed must be > 0, got {speed}")
    timing: dict[str, Any] = {
        "offboard_stream_s": 1.5 * speed,
        "offboard_timeout_s": 6.0 * speed,
        "link_lost_after_s": DEFAULT_LINK_LOST_AFTER_S * speed,
    }
    if stall_s is not None:
        timing["watchdog_margin_s"] = stall_s * speed
        timing["guidance"] = GuidanceConfig(stale_after_s=stall_s * speed,
                                            hold_after_s=2.0 * stall_s * speed)
    return timing
