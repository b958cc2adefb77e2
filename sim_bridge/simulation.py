"""Lockstep closed-loop simulation: SimCore + a guidance callback, recorded as numpy arrays.

The guidance callback gets (t_s, estimate) at guidance_hz and returns a Setpoint (None keeps
the last one). Between guidance ticks SimCore steps its physics and inner loops. No wall
clock: it runs as fast as the CPU allows. The record holds one row per guidance tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from contract.setpoints import PositionSetpoint, Setpoint, VelocitySetpoint
from contract.state import VehicleState
from sim_bridge.core import SimCore, SimEvent

Guidance = Callable[[float, VehicleState], Setpoint | None]


@dataclass
class Record:
    """Time series of a run (row i at t[i]); NED metres, m/s, quaternions (w, x, y, z).

    setpoint_vel_ned_m_s: the commanded velocity when the setpoint was a velocity (or a
    position setpoint's feed-forward), NaN otherwise.
    """

    t: np.ndarray
    truth_pos_ned_m: np.ndarray
    truth_vel_ned_m_s: np.ndarray
    truth_q_wxyz: np.ndarray
    estimate_pos_ned_m: np.ndarray
    estimate_vel_ned_m_s: np.ndarray
    setpoint_vel_ned_m_s: np.ndarray
    rotor_thrusts_n: np.ndarray
    wind_ned_m_s: np.ndarray
    events: list[SimEvent] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.t)


class _Rows:
    def __init__(self) -> None:
        self.t: list[float] = []
        self.tp: list[tuple] = []
        self.tv: list[tuple] = []
        self.tq: list[tuple] = []
        self.ep: list[tuple] = []
        self.ev: list[tuple] = []
        self.sv: list[tuple] = []
        self.th: list[list[float]] = []
        self.w: list[tuple] = []


_NAN3 = (math.nan, math.nan, math.nan)
_VEL_SETPOINTS = (VelocitySetpoint, PositionSetpoint)


class Simulation:
    """Run `core` with `guidance` in lockstep; `run` returns a Record."""

    def __init__(
        self,
        core: SimCore,
        guidance: Guidance | None,
        guidance_hz: float = 50.0,
        record: bool = True,
    ):
        if not (guidance_hz > 0 and math.isfinite(guidance_hz)):
            raise ValueError(f"guidance_hz must be a positive number, got {guidance_hz}")
        self.core = core
        self.guidance = guidance
        self.guidance_hz = guidance_hz
        self.steps_per_tick = max(1, round(core.physics_hz / guidance_hz))
        self.record = record
        self._rows = _Rows()
        self._events: list[SimEvent] = []

    def run(
        self,
        duration_s: float | None = None,
        until: Callable[[SimCore], bool] | None = None,
        progress: Callable[[float], None] | None = None,
    ) -> Record:
        """Advance for duration_s (or until `until(core)` is true, or the world's 'stop'
        collision policy fires); at least one of duration_s / until is required.

        Repeated calls continue the run; the returned Record holds every row so far.
        progress(t_s) is called about once per simulated second.
        """
        if duration_s is None and until is None:
            raise ValueError("give duration_s, until, or both")
        core = self.core
        t_end = math.inf if duration_s is None else core.t_s + duration_s
        n = self.steps_per_tick
        rows = self._rows
        next_progress = core.t_s + 1.0
        while core.t_s < t_end - 1e-9:
            if progress is not None and core.t_s >= next_progress:
                progress(core.t_s)
                next_progress = core.t_s + 1.0
            if until is not None and until(core):
                break
            if core.stop_requested:
                break
            est = core.estimate
            if self.guidance is not None:
                sp = self.guidance(core.t_s, est)
                if sp is not None:
                    core.set_setpoint(sp)
            if self.record:
                self._record_row(rows, est)
            core.step(n)
            self._events.extend(core.drain_events())
        return self._to_record()

    def _record_row(self, rows: _Rows, est: VehicleState) -> None:
        core = self.core
        t, tp, tv, tq, ep, ev, th, w = core.snapshot()
        rows.t.append(t)
        rows.tp.append(tp)
        rows.tv.append(tv)
        rows.tq.append(tq)
        rows.ep.append(ep)
        rows.ev.append(ev)
        sp = core.setpoint if core.task is None else None
        vel_sp = None
        if isinstance(sp, _VEL_SETPOINTS):
            vel_sp = sp.vel_ned_m_s
        rows.sv.append(tuple(vel_sp) if vel_sp is not None else _NAN3)
        rows.th.append(th)
        rows.w.append(w)

    def _to_record(self) -> Record:
        r = self._rows
        n_rot = len(self.core.spec.rotors)

        def arr(rows: list, width: int) -> np.ndarray:
            return np.array(rows, dtype=float).reshape(len(rows), width)

        return Record(
            t=np.array(r.t, dtype=float),
            truth_pos_ned_m=arr(r.tp, 3),
            truth_vel_ned_m_s=arr(r.tv, 3),
            truth_q_wxyz=arr(r.tq, 4),
            estimate_pos_ned_m=arr(r.ep, 3),
            estimate_vel_ned_m_s=arr(r.ev, 3),
            setpoint_vel_ned_m_s=arr(r.sv, 3),
            rotor_thrusts_n=arr(r.th, n_rot),
            wind_ned_m_s=arr(r.w, 3),
            events=list(self._events),
        )
