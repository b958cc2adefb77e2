"""What the segment sequencer takes and gives: its tuning (`SequencerConfig`), the events it
logs (`SequencerEvent`) and one guidance step's output (`GuidanceOutput`, vectors [m, m/s, NED]).
Pure."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SequencerConfig:
    """Tuning of the sequencer (see the module docstring for the rules).

    ramp_time_s: eta_trav ramp after a hover [s] (0 = none); ramp_at_start: also ramp at the
    mission start; pause_ramp_s: ramp of pause()/resume() [s]; auto_reacquire: re-acquire
    when far from the active segment; reacquire_distance_m: that distance [m];
    reacquire_hysteresis_m: how much closer the vehicle must come before the trigger re-arms
    [m]; tie_tolerance_m: distances this close tie in the nearest-segment search [m].
    """

    ramp_time_s: float = 2.0
    ramp_at_start: bool = True
    pause_ramp_s: float = 1.0
    auto_reacquire: bool = True
    reacquire_distance_m: float = 1.5
    reacquire_hysteresis_m: float = 0.5
    tie_tolerance_m: float = 0.01

    def __post_init__(self) -> None:
        for name in ("ramp_time_s", "pause_ramp_s", "reacquire_hysteresis_m", "tie_tolerance_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"SequencerConfig.{name} must be a finite number >= 0")
        if not (math.isfinite(self.reacquire_distance_m) and self.reacquire_distance_m > 0.0):
            raise ValueError("SequencerConfig.reacquire_distance_m must be a finite number > 0")
        if self.reacquire_hysteresis_m >= self.reacquire_distance_m:
            raise ValueError("SequencerConfig.reacquire_hysteresis_m must be below "
                             "reacquire_distance_m")


@dataclass(frozen=True, slots=True)
class SequencerEvent:
    """Something the sequencer did at ``t_s``: ``kind`` is one of "start", "segment"
    (terminated, next one active), "back" (flying backwards onto the previous segment),
    "reacquire", "hold_start", "complete", "speed", "pause", "resume"; ``segment_index`` is
    the active segment afterwards; ``detail`` a human-readable note."""

    t_s: float
    kind: str
    segment_index: int
    detail: str = ""
    from_index: int | None = None

    def to_dict(self) -> dict:
        """JSON form."""
        return {"t_s": self.t_s, "kind": self.kind, "segment_index": self.segment_index,
                "from_index": self.from_index, "detail": self.detail}


@dataclass(slots=True)
class GuidanceOutput:
    """One guidance step.

    vel_ned_m_s: commanded velocity V [m/s, NED]; x_star: reference (closest) point [m];
    d_vec = x - x* [m]; tangent: unit path tangent in the segment's direction of travel
    (zero on hovers and while holding); distance_m = |d_vec|; segment_index / segment_kind:
    the active segment; segment_progress and mission_progress in 0..1 (mission progress is
    weighted by nominal segment time); eta_trav (signed), eta_conv [m/s] and k_f [1/m] as
    used; eta_trav_rate_m_s2: d(eta_trav)/dt from ramps (the field's time-variation,
    for feed-forward); holding: held at the mission start (flying backwards) or at the end;
    complete: the last segment has ended. Vectors are numpy arrays of shape (3,).
    """

    t_s: float
    vel_ned_m_s: np.ndarray
    x_star: np.ndarray
    d_vec: np.ndarray
    tangent: np.ndarray
    distance_m: float
    segment_index: int
    segment_kind: str
    segment_progress: float
    mission_progress: float
    eta_trav: float
    eta_conv: float
    k_f: float
    eta_trav_rate_m_s2: float
    holding: bool
    complete: bool

    def to_dict(self) -> dict:
        """JSON-ready dict (lists for vectors)."""
        out = {}
        for name in self.__slots__:
            value = getattr(self, name)
            out[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out
