"""One guidance tick as a flight-record row (``TickRecord``) and as the runner's status.

``TickRowBuilder.build`` turns what one tick saw and did (the snapshot, the loop's Decision,
its deadline and the time the setpoint went out) into the row the FlightRecorder writes;
``tick_status`` turns the row into the ``RunnerStatus`` reported to ``on_tick``. Columns are
documented in docs/flight-record.md. Frames: local NED [m, m/s]; yaw [rad]; times [s] on the
vehicle clock. Cross-track against ground truth is the distance to the nearest of the current
segment and its neighbours.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from contract.setpoints import PositionSetpoint, RateSetpoint, VelocitySetpoint
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath
from gcs.offboard.guidance.guidance_loop import Decision, Phase
from gcs.offboard.record import TickRecord
from gcs.offboard.runner_status import RunnerPhase, RunnerStatus

_RUNNER_PHASE = {
    Phase.TRANSIT: RunnerPhase.TRANSIT,
    Phase.FOLLOW: RunnerPhase.FOLLOW,
    Phase.FINISH: RunnerPhase.FINISH,
    Phase.DONE: RunnerPhase.FINISH,
}


def _vec3(x: Any) -> tuple[float, float, float] | None:
    if x is None:
        return None
    return (float(x[0]), float(x[1]), float(x[2]))


def _sp_kind(sp: Any) -> str:
    if sp is None:
        return "none"
    if isinstance(sp, VelocitySetpoint):
        return "velocity"
    if isinstance(sp, PositionSetpoint):
        return "position"
    if isinstance(sp, RateSetpoint):
        return "rate"
    return "other"


def distance_to_path(path: CompiledPath, p: np.ndarray, index: int) -> float:
    """Distance [m] from p (NED) to the nearest of segment ``index`` and its neighbours."""
    segs = path.segments
    near = [segs[i] for i in (index - 1, index, index + 1) if 0 <= i < len(segs)]
    return min(float(s.distance(p)) for s in near)


class TickRowBuilder:
    """Builds the flight-record row of each tick of one flight on ``path``; remembers when
    the last setpoint went out (for ``tick_interval_s``)."""

    def __init__(self, path: CompiledPath):
        self.path = path
        self.last_sent_t: float | None = None

    def build(
        self, now: float, deadline: float, t_sent: float, snap: VehicleSnapshot, d: Decision
    ) -> TickRecord:
        """The row of a tick started at ``now`` (scheduled for ``deadline``) whose setpoint, if
        any, went out at ``t_sent`` [s]."""
        g = d.guidance
        sp = d.setpoint if d.setpoint is not None else None
        sp_pos = sp_vel = None
        if isinstance(sp, VelocitySetpoint):
            sp_vel = sp.vel_ned_m_s
        elif isinstance(sp, PositionSetpoint):
            sp_pos, sp_vel = sp.pos_ned_m, sp.vel_ned_m_s
        truth_ct = None
        if snap.truth_pos_ned_m is not None and g is not None and d.phase != Phase.TRANSIT:
            truth_ct = distance_to_path(
                self.path, np.asarray(snap.truth_pos_ned_m), int(g.segment_index)
            )
        interval = None if self.last_sent_t is None else t_sent - self.last_sent_t
        if sp is not None:
            self.last_sent_t = t_sent
        pos, vel = snap.pos_ned_m, snap.vel_ned_m_s
        xs = _vec3(g.x_star) if g is not None else None
        dv = _vec3(g.d_vec) if g is not None else None
        in_path = g is not None and d.phase != Phase.TRANSIT
        truth = snap.truth_pos_ned_m
        return TickRecord(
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
            sp_kind=_sp_kind(sp),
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
            truth_n_m=truth[0] if truth else None,
            truth_e_m=truth[1] if truth else None,
            truth_d_m=truth[2] if truth else None,
            truth_cross_track_m=truth_ct,
        )


def tick_status(
    row: TickRecord,
    d: Decision,
    snap: VehicleSnapshot,
    now: float,
    segment_count: int,
    paused: bool,
) -> RunnerStatus:
    """The runner's status after a tick (phase from the loop's, figures from its row)."""
    return RunnerStatus(
        phase=_RUNNER_PHASE[d.phase],
        t_s=now,
        message=d.reason,
        segment_index=row.segment_index,
        segment_count=segment_count,
        segment_kind=row.segment_kind,
        segment_progress=row.segment_progress,
        mission_progress=row.mission_progress,
        cross_track_m=row.cross_track_m,
        eta_trav_m_s=row.eta_trav_m_s,
        mode=snap.flight_mode.label,
        paused=paused,
        pos_ned_m=snap.pos_ned_m,
        decision=d,
        heartbeat_age_s=snap.heartbeat_age_s(now) if snap.heartbeat_t_s is not None else None,
    )
