"""The guidance loop's value types (pure): actions, yaw policy, phases, events, the per-tick
decision and the loop's tuning (gcs.offboard.guidance.guidance_loop re-exports them).

Times [s] on the caller's clock, local NED metres and m/s, yaw radians.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from contract.setpoints import Setpoint
from gcs.offboard.controllers.base import GuidanceLike


class Action(enum.StrEnum):
    """What the driver must do besides (or instead of) sending the setpoint."""

    CONTINUE = "continue"
    HOLD = "hold"
    LAND = "land"
    RTL = "rtl"
    STOP_STREAMING = "stop-streaming"


class YawPolicy(enum.StrEnum):
    """Hold the heading the vehicle had when following began, or face along the path."""

    HOLD = "hold"
    ALONG_PATH = "along-path"


class Phase(enum.StrEnum):
    """Where the loop is: flying to the path start, following the path, hovering at the end,
    or done."""

    TRANSIT = "transit"
    FOLLOW = "follow"
    FINISH = "finish"
    DONE = "done"


@dataclass(frozen=True, slots=True)
class LoopEvent:
    """Something worth a line in the record: time [s], kind and a human-readable detail."""

    t_s: float
    kind: str
    detail: str


@dataclass(frozen=True)
class Decision:
    """The outcome of one tick.

    setpoint: what to send now (None: send nothing); action: what else to do; reason: why,
    for any action but CONTINUE; guidance: the sequencer output (None when it did not run);
    raw_setpoint: the controller's setpoint before the guards; guards: names of the guards
    that changed it; stale: "ok" | "brake" | "hold"; events: new events this tick.
    """

    t_s: float
    setpoint: Setpoint | None
    action: Action
    reason: str = ""
    phase: Phase = Phase.FOLLOW
    guidance: GuidanceLike | None = None
    raw_setpoint: Setpoint | None = None
    guards: tuple[str, ...] = ()
    stale: str = "ok"
    yaw_rad: float | None = None
    events: tuple[LoopEvent, ...] = ()


@dataclass(frozen=True)
class GuidanceConfig:
    """Tuning of the decision core (all times [s], distances [m], speeds [m/s]).

    stale_after_s / hold_after_s: position age that triggers braking / Hold.
    reset_margin_m, reset_max_acc_m_s2: an estimate moving more than
    (|v| + a_max dt) dt + margin between two samples counts as a reset.
    yaw_policy, yaw_rate_max_rad_s: heading policy and its rate limit.
    finish_hover_s, finish_action ("land" | "hold"), finish_speed_m_s, finish_gain_1_s: the
    hover at the end of the mission and how it converges to the end point.
    """

    stale_after_s: float = 0.5
    hold_after_s: float = 1.0
    reset_margin_m: float = 0.3
    reset_max_acc_m_s2: float = 10.0
    yaw_policy: YawPolicy = YawPolicy.HOLD
    yaw_rate_max_rad_s: float = math.radians(60.0)
    finish_hover_s: float = 2.0
    finish_action: str = "land"
    finish_speed_m_s: float = 0.3
    finish_gain_1_s: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 < self.stale_after_s <= self.hold_after_s:
            raise ValueError(
                "GuidanceConfig: need 0 < stale_after_s <= hold_after_s, got "
                f"{self.stale_after_s}, {self.hold_after_s}"
            )
        if self.finish_action not in ("land", "hold"):
            raise ValueError(
                f"GuidanceConfig.finish_action must be 'land' or 'hold', got {self.finish_action!r}"
            )
        for name in ("reset_margin_m", "finish_hover_s"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"GuidanceConfig.{name} must be >= 0")
        for name in ("yaw_rate_max_rad_s", "finish_speed_m_s", "finish_gain_1_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"GuidanceConfig.{name} must be > 0")
