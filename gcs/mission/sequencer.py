"""Segment sequencer (thesis Algorithm 1): which segment is active, and with what eta_trav.

The sequencer is the only stateful part of the guidance core. Per :meth:`Sequencer.step` it
takes the position estimate [m, NED] and a time [s] and returns the commanded velocity plus
x*, D, T, the active segment and progress (:class:`GuidanceOutput`). The field itself stays
stateless (:mod:`gcs.mission.field`); the state is only the active segment, its progress
(swept angle, hover timer), the eta_trav command and its ramps.

Rules
-----
Termination (in the direction of travel; Algorithm 1 lines 5-7, several segments may end
in one step):

* line: the along-track projection of x reaches the end (>= length);
* circle: the swept angle, accumulated by unwrapping the angle of x's projection step by
  step, reaches the total sweep (laps are counted, fractions allowed);
* hover: the time spent in it (paused time excluded) reaches ``duration_s``.

In normal flight the active segment changes *only* by termination, never by a global
nearest-segment search, so a nearby or crossing segment cannot steal the reference point.

Re-acquisition is the exception (thesis 4.2, estimate jumps): on :meth:`request_reacquire`
(the runner calls it when the estimator reports a reset) or automatically when the distance
to the active segment exceeds ``reacquire_distance_m``, the sequencer makes the segment
nearest to x over the *whole* mission active. Candidates within ``tie_tolerance_m`` of the
nearest distance tie, and a tie goes to the first in mission order counting from the active
segment (so at a junction the mission carries on rather than jumping back). The automatic
trigger has hysteresis: it is armed only once the vehicle has been within
``reacquire_distance_m - reacquire_hysteresis_m`` of the active segment, and disarmed by
every re-acquisition; so a vehicle that starts far from the path converges to segment 0
instead of skipping ahead, and a re-acquisition does not chatter. When the new segment is a
circle other than the active one, its swept angle restarts on the first lap (an angle within
a quarter turn behind the start counts as just before the start, so the whole circle is
flown rather than skipped); re-acquiring the active segment keeps its progress.

eta_trav:

* hovers: 0 (Algorithm 1 line 9); eta_conv is the segment's own throughout;
* after a hover (and at the mission start if ``ramp_at_start``) eta_trav ramps from 0 to its
  value over ``ramp_time_s`` with the C1 smoothstep 3 tau^2 - 2 tau^3 (zero slope at both
  ends); the ramp runs on across short segments;
* :meth:`set_speed` overrides the planned per-segment speeds at any time (0 = hold on the
  path, negative = fly back along it, ``None`` = back to the plan), blending over ``ramp_s``
  with the same smoothstep (0 = a step, like the thesis's Fig. 5.2);
* :meth:`pause` / :meth:`resume` scale eta_trav smoothly to 0 and back over
  ``pause_ramp_s``; hover timers stop while paused.

Flying backwards (eta_trav < 0): past the start of a segment the previous one becomes active
at its end (hovers are passed without waiting); at the start of the whole mission the
vehicle stops on the path at the mission start point (``holding`` is True, eta_trav 0) until
eta_trav turns positive again. After the last segment ends the mission is ``complete`` and
the output holds the vehicle at the final point (eta_trav 0).

Every segment change, re-acquisition, speed command, pause/resume, start hold and the
completion is appended to :attr:`Sequencer.events` with its time.

The eta_trav command and its ramps live in :mod:`gcs.mission.eta_trav_command`; the config,
event and output types in :mod:`gcs.mission.sequencer_types`, the smoothstep in
:mod:`gcs.mission.ramps`, the speed schedule in :mod:`gcs.mission.speed_schedule` (all
importable from here as before).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from math import atan

import numpy as np

from gcs.mission.eta_trav_command import EtaTravCommand
from gcs.mission.field import combine
from gcs.mission.geometry import (
    TWO_PI,
    CircleGeometry,
    CompiledPath,
    SegmentGeometry,
    compile_path,
    point_geometry,
    wrap_pi,
    xyz,
)
from gcs.mission.model import Mission
from gcs.mission.ramps import smoothstep, smoothstep_rate
from gcs.mission.sequencer_types import GuidanceOutput, SequencerConfig, SequencerEvent
from gcs.mission.speed_schedule import SpeedScheduler

TWO_OVER_PI = 2.0 / math.pi


class Sequencer:
    """Thesis Algorithm 1 with reactive eta_trav, pause, reversal and re-acquisition.

    ``path`` is a validated :class:`~gcs.mission.model.Mission` or a
    :class:`~gcs.mission.geometry.CompiledPath`. Commands (set_speed, pause, ...) take
    effect from the time of the latest :meth:`step` (the first step's time before any).
    """

    def __init__(self, path: Mission | CompiledPath, config: SequencerConfig | None = None):
        self.path: CompiledPath = path if isinstance(path, CompiledPath) else compile_path(path)
        self.config = config or SequencerConfig()
        self.events: list[SequencerEvent] = []
        segs = self.path.segments
        self._segs = segs
        weights = [s.nominal_time_s for s in segs]
        if not sum(weights) > 0.0:
            weights = [1.0] * len(segs)
        total = sum(weights)
        self._weight = [w / total for w in weights]
        self._cum = [0.0, *itertools.accumulate(self._weight)][:len(segs)]
        first, last = segs[0], segs[-1]
        self._start_hold = point_geometry(first.start_point, first.eta_conv, first.k_f, 0)
        self._end_hold = point_geometry(last.end_point, last.eta_conv, last.k_f, len(segs) - 1)
        self._i = 0
        self._started = False
        self._t = 0.0
        self._complete = False
        self._holding_start = False
        # Circle progress: swept angle (unwrapped) and the last raw angle.
        self._phi = 0.0
        self._psi_prev = 0.0
        self._hover_elapsed = 0.0
        self._cmd = EtaTravCommand(self.config.ramp_time_s, self.config.pause_ramp_s)
        self._armed = False
        self._reacquire_reason: str | None = None
        self._reacquire_over_m = (self.config.reacquire_distance_m if self.config.auto_reacquire
                                  else math.inf)

    # ----- state --------------------------------------------------------------------------
    @property
    def active_index(self) -> int:
        """Index of the active segment."""
        return self._i

    @property
    def active_segment(self) -> SegmentGeometry:
        """Geometry of the active segment."""
        return self._segs[self._i]

    @property
    def complete(self) -> bool:
        """True once the last segment has ended."""
        return self._complete

    @property
    def paused(self) -> bool:
        """True between pause() and resume()."""
        return self._cmd.paused

    @property
    def holding_start(self) -> bool:
        """True while stopped at the mission start after flying backwards."""
        return self._holding_start

    @property
    def swept_angle_rad(self) -> float:
        """Accumulated swept angle of the active circle [rad] (0 for other segments)."""
        return self._phi if self._segs[self._i].kind == "circle" else 0.0

    # ----- commands -----------------------------------------------------------------------
    def set_speed(self, eta_trav_m_s: float | None, ramp_s: float = 0.0,
                  t_s: float | None = None) -> None:
        """Override eta_trav [m/s] (0 hold, < 0 backwards); None returns to the planned
        per-segment speeds. Blends from the current value over ``ramp_s`` seconds starting
        at ``t_s`` (default: the latest step's time)."""
        if eta_trav_m_s is not None and not math.isfinite(eta_trav_m_s):
            raise ValueError(f"eta_trav must be finite, got {eta_trav_m_s}")
        if not (math.isfinite(ramp_s) and ramp_s >= 0.0):
            raise ValueError(f"ramp_s must be a finite number >= 0, got {ramp_s}")
        t = self._command_time(t_s)
        self._cmd.set_speed(eta_trav_m_s, ramp_s, t, self._segs[self._i].eta_trav)
        target = "planned" if eta_trav_m_s is None else f"{eta_trav_m_s:g} m/s"
        self._event("speed", f"eta_trav -> {target} over {ramp_s:g} s", t_s=t)

    def reverse(self, ramp_s: float = 0.0, t_s: float | None = None) -> None:
        """Fly the other way at the same speed (negates the eta_trav command). From a hold
        (command 0) or on a hover with the planned speeds, fly backwards at the planned
        speed of the nearest travelling segment."""
        sp_to = self._cmd.sp_to
        base = sp_to if sp_to is not None else self._segs[self._i].eta_trav
        if base == 0.0:
            base = self._planned_travel_speed()
        self.set_speed(-base, ramp_s, t_s)

    def pause(self, ramp_s: float | None = None, t_s: float | None = None) -> None:
        """Bring eta_trav smoothly to 0 (hold on the path) over ``ramp_s`` (default the
        config's pause_ramp_s); hover timers stop."""
        if not self._cmd.paused:
            self._cmd.paused = True
            t = self._command_time(t_s)
            self._cmd.blend_pause(0.0, ramp_s, t)
            self._event("pause", "", t_s=t)

    def resume(self, ramp_s: float | None = None, t_s: float | None = None) -> None:
        """Undo :meth:`pause`: eta_trav back to its command, smoothly."""
        if self._cmd.paused:
            self._cmd.paused = False
            t = self._command_time(t_s)
            self._cmd.blend_pause(1.0, ramp_s, t)
            self._event("resume", "", t_s=t)

    def request_reacquire(self, reason: str = "estimator reset") -> None:
        """Pick the nearest segment of the whole mission at the next step (e.g. after an
        estimator reset)."""
        self._reacquire_reason = reason

    # ----- the step -----------------------------------------------------------------------
    def step(self, pos_ned_m: Sequence[float] | np.ndarray, t_s: float) -> GuidanceOutput:
        """Advance to time t_s [s] with the position estimate pos_ned_m [m, NED]."""
        if type(pos_ned_m) is np.ndarray:
            px, py, pz = pos_ned_m.tolist()
        else:
            px, py, pz = xyz(pos_ned_m)
        t = float(t_s)
        if not self._started:
            self._begin(px, py, pz, t)
        dt = t - self._t
        if dt < 0.0:
            dt = 0.0
        self._t = t
        if self._complete:
            return self._hold_output(self._end_hold, px, py, pz, t, 1.0, 1.0)
        if self._segs[self._i].kind == "hover" and not self._cmd.paused:
            self._hover_elapsed += dt
        if self._reacquire_reason is not None:
            reason, self._reacquire_reason = self._reacquire_reason, None
            self._reacquire(px, py, pz, t, reason)

        loc = self._advance(px, py, pz, t)
        if self._complete:
            return self._hold_output(self._end_hold, px, py, pz, t, 1.0, 1.0)
        if self._holding_start:
            dist = self._start_hold.locate(px, py, pz)[10]
            if self._check_auto_reacquire(dist, px, py, pz, t):
                return self.step_again(px, py, pz, t)
            return self._hold_output(self._start_hold, px, py, pz, t, 0.0, 0.0)
        if self._armed and loc[10] <= self._reacquire_over_m:
            return self._output(loc, px, py, pz, t)  # the common case, checked inline
        if self._check_auto_reacquire(loc[10], px, py, pz, t):
            return self.step_again(px, py, pz, t)
        return self._output(loc, px, py, pz, t)

    def step_again(self, px: float, py: float, pz: float, t: float) -> GuidanceOutput:
        """Re-evaluate at the same time and position (after a re-acquisition)."""
        loc = self._advance(px, py, pz, t)
        if self._complete:
            return self._hold_output(self._end_hold, px, py, pz, t, 1.0, 1.0)
        if self._holding_start:
            return self._hold_output(self._start_hold, px, py, pz, t, 0.0, 0.0)
        return self._output(loc, px, py, pz, t)

    # ----- internals ----------------------------------------------------------------------
    def _event(self, kind: str, detail: str, from_index: int | None = None,
               t_s: float | None = None) -> None:
        t = self._t if t_s is None else t_s
        self.events.append(SequencerEvent(t, kind, self._i, detail, from_index))

    def _command_time(self, t_s: float | None) -> float:
        if t_s is None:
            return self._t
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"t_s must be finite, got {t_s}")
        return t

    def _begin(self, px: float, py: float, pz: float, t: float) -> None:
        self._started = True
        self._t = t
        self._cmd.begin(t, self.config.ramp_at_start)
        self._enter(0, "fresh", px, py, pz)
        self._event("start", f"segment 0 ({self._segs[0].kind})")

    def _planned_travel_speed(self) -> float:
        """The planned speed of the nearest travelling segment (used to reverse on hovers)."""
        n = len(self._segs)
        for k in range(n):
            for i in (self._i + k, self._i - k):
                if 0 <= i < n and self._segs[i].kind != "hover":
                    return self._segs[i].eta_trav
        return 0.0

    def _enter(self, index: int, how: str, px: float, py: float, pz: float) -> None:
        """Make segment ``index`` active; ``how`` is "forward", "backward" or "fresh"."""
        leaving_hover = self._segs[self._i].kind == "hover" and index != self._i
        self._i = index
        seg = self._segs[index]
        if leaving_hover:
            self._cmd.release_t = self._t
        if seg.kind == "hover":
            self._hover_elapsed = 0.0
        elif seg.kind == "circle":
            psi = seg.locate(px, py, pz)[11]
            self._psi_prev = psi
            self._phi = self._initial_sweep(seg, psi, how)

    @staticmethod
    def _initial_sweep(seg: CircleGeometry, psi: float, how: str) -> float:
        if how == "forward":
            return wrap_pi(psi)
        if how == "backward":
            return seg.sweep_rad + wrap_pi(psi - math.fmod(seg.sweep_rad, TWO_PI))
        if seg.full:
            return psi - TWO_PI if psi > 1.5 * math.pi else psi
        # Arc: outside it, count from the nearer end.
        if psi > seg.sweep_rad and psi - seg.sweep_rad >= TWO_PI - psi:
            return psi - TWO_PI
        return psi

    def _advance(self, px: float, py: float, pz: float, t: float) -> tuple:
        """Apply termination / backward rules; returns the active segment's locate tuple."""
        n = len(self._segs)
        direction = self._cmd.direction(t, self._segs[self._i].eta_trav)
        if self._holding_start:
            if direction < 0.0:
                return ()
            self._holding_start = False
            self._enter(0, "forward", px, py, pz)
        loc: tuple = ()
        for _ in range(2 * n + 2):
            seg = self._segs[self._i]
            if seg.kind == "hover":
                loc = seg.locate(px, py, pz)
                if direction < 0.0 and not self._cmd.paused:
                    if not self._go_back(px, py, pz):
                        return loc
                    continue
                if self._hover_elapsed >= seg.duration_s:
                    if not self._go_forward(px, py, pz):
                        return loc
                    continue
                return loc
            loc = seg.locate(px, py, pz)
            if seg.kind == "line":
                progress, end = loc[11], seg.length_m
            else:
                psi = loc[11]
                self._phi += wrap_pi(psi - self._psi_prev)
                self._psi_prev = psi
                progress, end = self._phi, seg.sweep_rad
            if direction >= 0.0 and progress >= end:
                if not self._go_forward(px, py, pz):
                    return loc
                continue
            if direction < 0.0 and progress <= 0.0:
                if not self._go_back(px, py, pz):
                    return loc
                continue
            return loc
        return loc

    def _go_forward(self, px: float, py: float, pz: float) -> bool:
        old = self._i
        if old + 1 >= len(self._segs):
            self._complete = True
            if self._segs[old].kind == "hover":
                self._cmd.release_t = None
            self._event("complete", f"segment {old} ended; mission complete", old)
            return False
        self._enter(old + 1, "forward", px, py, pz)
        self._event("segment", f"segment {old} ended -> {old + 1} ({self._segs[old + 1].kind})",
                    old)
        return True

    def _go_back(self, px: float, py: float, pz: float) -> bool:
        old = self._i
        if old == 0:
            if not self._holding_start:
                self._holding_start = True
                self._event("hold_start", "flying backwards: stopped at the mission start")
            return False
        self._enter(old - 1, "backward", px, py, pz)
        self._event("back", f"backwards past the start of segment {old} -> {old - 1}", old)
        return True

    def _check_auto_reacquire(self, dist: float, px: float, py: float, pz: float,
                              t: float) -> bool:
        cfg = self.config
        if not cfg.auto_reacquire:
            return False
        if not self._armed:
            if dist <= cfg.reacquire_distance_m - cfg.reacquire_hysteresis_m:
                self._armed = True
            return False
        if dist > cfg.reacquire_distance_m:
            self._reacquire(px, py, pz, t, f"{dist:.2f} m from the active segment")
            return True
        return False

    def _reacquire(self, px: float, py: float, pz: float, t: float, reason: str) -> None:
        old = self._i
        new, dist = self.path.nearest_segment((px, py, pz), old, self.config.tie_tolerance_m)
        self._armed = False
        was_holding = self._holding_start
        self._holding_start = False
        if new != old or (was_holding and self._segs[new].kind == "circle"):
            self._enter(new, "fresh", px, py, pz)
        self._event("reacquire", f"{reason}: segment {old} -> {new} ({dist:.2f} m away)", old)

    def _progress(self, seg: SegmentGeometry, loc: tuple) -> float:
        if seg.kind == "line":
            return loc[6] / seg.length_m
        if seg.kind == "circle":
            p = self._phi / seg.sweep_rad
        else:
            if seg.duration_s <= 0.0:
                return 1.0
            p = self._hover_elapsed / seg.duration_s
        return 0.0 if p < 0.0 else (1.0 if p > 1.0 else p)

    def _output(self, loc: tuple, px: float, py: float, pz: float, t: float) -> GuidanceOutput:
        seg = self._segs[self._i]
        ec, kf = seg.eta_conv, seg.k_f
        if seg.kind == "hover":
            et, det = 0.0, 0.0
        else:
            et, det = self._cmd.value(t, seg.eta_trav)
        xs, ys, zs, tx, ty, tz, _, dx, dy, dz, dist, _, _ = loc
        vx, vy, vz = combine(loc, ec, et, kf)
        sp = self._progress(seg, loc)
        i = self._i
        rows = np.array((vx, vy, vz, xs, ys, zs, dx, dy, dz, tx, ty, tz)).reshape(4, 3)
        return GuidanceOutput(
            t, rows[0], rows[1], rows[2], rows[3], dist, i, seg.kind, sp,
            self._cum[i] + self._weight[i] * sp, et, ec, kf, det, False, False)

    def _hold_output(self, hold: SegmentGeometry, px: float, py: float, pz: float, t: float,
                     seg_progress: float, mission_progress: float) -> GuidanceOutput:
        loc = hold.locate(px, py, pz)
        ec, kf = hold.eta_conv, hold.k_f
        dist = loc[10]
        if dist > 0.0:
            c = -ec * TWO_OVER_PI * atan(kf * dist) / dist
            v = (c * loc[7], c * loc[8], c * loc[9])
        else:
            v = (0.0, 0.0, 0.0)
        i = self._i
        return GuidanceOutput(
            t, np.array(v), np.array(loc[0:3]), np.array(loc[7:10]), np.zeros(3), dist, i,
            self._segs[i].kind, seg_progress, mission_progress, 0.0, ec, kf, 0.0, True,
            self._complete)


__all__ = ["GuidanceOutput", "Sequencer", "SequencerConfig", "SequencerEvent",
           "SpeedScheduler", "smoothstep", "smoothstep_rate"]
