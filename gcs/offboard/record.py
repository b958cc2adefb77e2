"""Flight record: one CSV row per guidance tick, plus a summary of the whole flight.

The columns are documented in docs/flight-record.md and listed in ``COLUMNS`` (same order).
Frames: local NED metres, m/s; yaw radians; times seconds on the vehicle clock. An empty cell
means "not available" (no setpoint this tick, no ground truth, ...).

``FlightRecorder`` writes rows as they come (line-buffered, so a crash keeps what was flown)
and keeps the running statistics the summary needs; ``FlightRecorder(None)`` only keeps stats.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from gcs.offboard.outcome import FlightOutcome


@dataclass(frozen=True, slots=True)
class TickRecord:
    """One row of the flight record (see docs/flight-record.md for every column)."""

    t_s: float
    phase: str
    mode: str
    armed: bool
    est_n_m: float | None = None
    est_e_m: float | None = None
    est_d_m: float | None = None
    est_vn_m_s: float | None = None
    est_ve_m_s: float | None = None
    est_vd_m_s: float | None = None
    pos_age_s: float | None = None
    sp_kind: str = "none"
    sp_n_m: float | None = None
    sp_e_m: float | None = None
    sp_d_m: float | None = None
    sp_vn_m_s: float | None = None
    sp_ve_m_s: float | None = None
    sp_vd_m_s: float | None = None
    sp_yaw_rad: float | None = None
    guards: str = ""
    xstar_n_m: float | None = None
    xstar_e_m: float | None = None
    xstar_d_m: float | None = None
    d_n_m: float | None = None
    d_e_m: float | None = None
    d_d_m: float | None = None
    cross_track_m: float | None = None
    segment_index: int | None = None
    segment_kind: str = ""
    segment_progress: float | None = None
    mission_progress: float | None = None
    eta_trav_m_s: float | None = None
    stale: str = "ok"
    action: str = "continue"
    events: str = ""
    loop_latency_s: float | None = None
    tick_interval_s: float | None = None
    telemetry_latency_s: float | None = None
    truth_n_m: float | None = None
    truth_e_m: float | None = None
    truth_d_m: float | None = None
    truth_cross_track_m: float | None = None


COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(TickRecord))


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        if not math.isfinite(value):
            return ""
        return f"{value:.6g}" if abs(value) >= 1e4 or value == 0.0 else f"{value:.6f}"
    return str(value)


def _percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    return float(np.percentile(np.asarray(values, dtype=float), q))


@dataclass
class SegmentSpan:
    """When the record saw a segment active: index, kind, first and last tick time [s]."""

    index: int
    kind: str
    t_start_s: float
    t_end_s: float

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass
class FlightSummary:
    """What a flight came to, for the CLI, the web app and tests.

    outcome: a FlightOutcome ("completed" | "aborted" | "pilot-takeover" | "failsafe" |
    "failed" | "refused" | "link-lost"; a str, so JSON and CSV carry the same strings);
    reason: a sentence saying why. Figures: ticks, duration_s, achieved_rate_hz (follow
    phase), tick interval / loop latency / telemetry-to-setpoint latency percentiles [s],
    cross-track RMS and max [m] against the estimate and (when available) ground truth,
    segments in the order flown, events (time, kind, detail), estimate resets, guard counts.
    """

    outcome: FlightOutcome = FlightOutcome.FAILED
    reason: str = ""
    ticks: int = 0
    duration_s: float = 0.0
    achieved_rate_hz: float | None = None
    tick_interval_p50_s: float | None = None
    tick_interval_p99_s: float | None = None
    loop_latency_p50_s: float | None = None
    loop_latency_p99_s: float | None = None
    loop_latency_max_s: float | None = None
    telemetry_latency_p50_s: float | None = None
    telemetry_latency_p99_s: float | None = None
    cross_track_rms_m: float | None = None
    cross_track_max_m: float | None = None
    truth_cross_track_rms_m: float | None = None
    truth_cross_track_max_m: float | None = None
    segments: list[SegmentSpan] = field(default_factory=list)
    events: list[tuple[float, str, str]] = field(default_factory=list)
    estimate_resets: int = 0
    guard_ticks: int = 0
    landed: bool | None = None
    disarmed: bool | None = None
    record_path: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (segments as dicts with duration_s)."""
        d = asdict(self)
        d["segments"] = [{**asdict(s), "duration_s": s.duration_s} for s in self.segments]
        d["events"] = [{"t_s": t, "kind": k, "detail": x} for t, k, x in self.events]
        return d


class FlightRecorder:
    """Writes TickRecord rows to ``path`` (CSV; None = no file) and accumulates the summary."""

    def __init__(self, path: str | Path | None):
        self.path = Path(path) if path is not None else None
        self._fh: io.TextIOWrapper | None = None
        self._writer: Any = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "w", newline="", buffering=1, encoding="utf-8")  # noqa: SIM115
            self._writer = csv.writer(self._fh)
            self._writer.writerow(COLUMNS)
        self._t_first: float | None = None
        self._t_last: float | None = None
        self._ticks = 0
        self._follow_ticks = 0
        self._follow_t0: float | None = None
        self._follow_t1: float | None = None
        self._intervals: list[float] = []
        self._loop_lat: list[float] = []
        self._telem_lat: list[float] = []
        self._ct_sq = 0.0
        self._ct_n = 0
        self._ct_max = 0.0
        self._tct_sq = 0.0
        self._tct_n = 0
        self._tct_max = 0.0
        self._guard_ticks = 0
        self.segments: list[SegmentSpan] = []

    def write(self, row: TickRecord) -> None:
        """Append one tick."""
        if self._writer is not None:
            self._writer.writerow([_cell(getattr(row, c)) for c in COLUMNS])
        self._ticks += 1
        if self._t_first is None:
            self._t_first = row.t_s
        self._t_last = row.t_s
        if row.tick_interval_s is not None:
            self._intervals.append(row.tick_interval_s)
        if row.loop_latency_s is not None:
            self._loop_lat.append(row.loop_latency_s)
        if row.telemetry_latency_s is not None and math.isfinite(row.telemetry_latency_s):
            self._telem_lat.append(row.telemetry_latency_s)
        if row.guards:
            self._guard_ticks += 1
        if row.phase == "follow":
            self._follow_ticks += 1
            if self._follow_t0 is None:
                self._follow_t0 = row.t_s
            self._follow_t1 = row.t_s
            if row.cross_track_m is not None:
                self._ct_sq += row.cross_track_m**2
                self._ct_n += 1
                self._ct_max = max(self._ct_max, row.cross_track_m)
            if row.truth_cross_track_m is not None:
                self._tct_sq += row.truth_cross_track_m**2
                self._tct_n += 1
                self._tct_max = max(self._tct_max, row.truth_cross_track_m)
            if row.segment_index is not None:
                last = self.segments[-1] if self.segments else None
                if last is not None and last.index == row.segment_index:
                    last.t_end_s = row.t_s
                else:
                    self.segments.append(
                        SegmentSpan(row.segment_index, row.segment_kind, row.t_s, row.t_s)
                    )

    def close(self) -> None:
        """Flush and close the file (idempotent)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
            self._writer = None

    def summary(
        self,
        outcome: FlightOutcome | str,
        reason: str,
        events: list[tuple[float, str, str]],
        estimate_resets: int = 0,
    ) -> FlightSummary:
        """The FlightSummary of everything written so far."""
        duration = 0.0
        if self._t_first is not None and self._t_last is not None:
            duration = self._t_last - self._t_first
        rate = None
        if (
            self._follow_t0 is not None
            and self._follow_t1 is not None
            and self._follow_t1 > self._follow_t0
        ):
            rate = (self._follow_ticks - 1) / (self._follow_t1 - self._follow_t0)
        return FlightSummary(
            outcome=FlightOutcome(outcome),
            reason=reason,
            ticks=self._ticks,
            duration_s=duration,
            achieved_rate_hz=rate,
            tick_interval_p50_s=_percentile(self._intervals, 50),
            tick_interval_p99_s=_percentile(self._intervals, 99),
            loop_latency_p50_s=_percentile(self._loop_lat, 50),
            loop_latency_p99_s=_percentile(self._loop_lat, 99),
            loop_latency_max_s=max(self._loop_lat) if self._loop_lat else None,
            telemetry_latency_p50_s=_percentile(self._telem_lat, 50),
            telemetry_latency_p99_s=_percentile(self._telem_lat, 99),
            cross_track_rms_m=math.sqrt(self._ct_sq / self._ct_n) if self._ct_n else None,
            cross_track_max_m=self._ct_max if self._ct_n else None,
            truth_cross_track_rms_m=math.sqrt(self._tct_sq / self._tct_n) if self._tct_n else None,
            truth_cross_track_max_m=self._tct_max if self._tct_n else None,
            segments=list(self.segments),
            events=list(events),
            estimate_resets=estimate_resets,
            guard_ticks=self._guard_ticks,
            record_path=str(self.path) if self.path is not None else None,
        )


def read_record(path: str | Path) -> list[dict[str, str]]:
    """The rows of a flight record CSV as dicts (strings; empty = not available)."""
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: not a flight record, missing columns {missing}")
        return list(reader)
