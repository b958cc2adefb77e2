"""The coefficient planner on the sequencer's output (pure): ``PlannedSequencer`` wraps the
mission sequencer (the GuidanceLoop's ``SequencerLike``) and scales ONLY the traversal part
of the field; ``PlannedTrajectoryController`` applies the same distance rule to the
trajectory baseline's time scaling (the fair comparison).

The field is V = -eta_conv g D/|D| + eta_trav sqrt(1 - g^2) T with g = (2/pi) atan(k_f |D|)
(gcs.mission.field.combine): linear in eta_trav. With the planner's eta_trav' (the command
capped at the planner's cap, or its along-path hold while blocked) the output becomes
V' = V + (eta_trav' - eta_trav) sqrt(1 - g^2) T: the convergence term is untouched, and
with nothing in the way the output is returned as it is, V' = V bit for bit.

Each step the wrapper reads the range source (``RangeSource``: a callable returning the
range scans received since it was last called, guidance.range_scan.RangeScan), turns each
scan into its along-path clearance (guidance.path_clearance) in the direction of travel,
feeds the TravelPlanner and applies its cap. Reversing (the blocked policy or the operator):
the wrapper commands the sequencer backwards at the planner's reverse speed and stops it on
the path at the previous hover point (or the mission start), then the planner's
``after_reverse`` action is ``requested_action`` (the driver lands or holds; ``on_action``
is called once with it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from gcs.mission.geometry import CompiledPath
from gcs.offboard.controllers.trajectory import TrajectoryController
from gcs.offboard.guidance.path_clearance import PathClearance
from gcs.offboard.guidance.range_scan import RangeScan
from gcs.offboard.guidance.travel_planner import PlannerOutput, Reading, TravelPlanner

TWO_OVER_PI = 2.0 / math.pi
RangeSource = Callable[[], Sequence[RangeScan]]


def scan_clearance(clear: PathClearance, scan: RangeScan, s0: float, direction: float,
                   lookahead_m: float, half_width_m: float) -> float:
    """Along-path clearance [m] of one scan, taken from the vehicle's place s0 [m of arc]."""
    return clear.clearance_m(scan.hits_ne_m(), s0, direction, min(lookahead_m, scan.max_m),
                             half_width_m)


class _PlannerCore:
    """What both wrappers share: the range source, the sampled path, the planner."""

    def __init__(self, path: CompiledPath, planner: TravelPlanner, source: RangeSource,
                 on_action: Callable[[str], None] | None = None):
        self.path = path
        self.planner = planner
        self.source = source
        self.clear = PathClearance(path)
        self.on_action = on_action
        self.output: PlannerOutput | None = None
        self._acted = False
        self._prev: tuple[float, np.ndarray] | None = None
        self.log: list[tuple[float, float, float, float]] = []  # (t, clearance, cap, eta)

    def _speed(self, t: float, pos: np.ndarray) -> float:
        prev, self._prev = self._prev, (t, pos.copy())
        if prev is None or t <= prev[0]:
            return 0.0
        return float(np.linalg.norm(pos[:2] - prev[1][:2]) / (t - prev[0]))

    def plan(self, t: float, pos: np.ndarray, s0: float, direction: float,
             eta_abs: float) -> PlannerOutput:
        cfg = self.planner.config
        readings = []
        for sc in self.source():
            hits = sc.hits_ne_m()
            c = self.clear.clearance_m(hits, s0, direction, min(cfg.lookahead_m, sc.max_m),
                                       cfg.half_width_m)
            warn = (cfg.warn_half_width_m > cfg.half_width_m and math.isinf(c) and bool(hits)
                    and math.isfinite(self.clear.clearance_m(
                        hits, s0, direction, min(cfg.warn_lookahead_m, sc.max_m),
                        cfg.warn_half_width_m)))
            readings.append(Reading(sc.source, sc.t_s, c, warn))
        out = self.planner.update(t, readings, self._speed(t, pos), eta_abs)
        self.output = out
        if out.requested_action is not None and not self._acted:
            self._acted = True
            if self.on_action is not None:
                self.on_action(out.requested_action)
        return out

    def status(self) -> dict[str, Any] | None:
        """The runner status' ``travel_planner`` value (None before the first step)."""
        return None if self.output is None else self.output.status()


class PlannedSequencer(_PlannerCore):
    """A SequencerLike: the sequencer with the planner's cap on eta_trav (module docstring)."""

    def __init__(self, sequencer: Any, path: CompiledPath, planner: TravelPlanner,
                 source: RangeSource, on_action: Callable[[str], None] | None = None):
        super().__init__(path, planner, source, on_action)
        self.sequencer = sequencer
        self._direction = 1.0
        self._reversing = False
        self._reverse_target: int = -1
        self._hold_sent = False

    # the SequencerLike commands pass through
    def set_speed(self, eta_trav_m_s: float | None, ramp_s: float = 0.0) -> None:
        self.sequencer.set_speed(eta_trav_m_s, ramp_s)

    def pause(self, ramp_s: float | None = None) -> None:
        self.sequencer.pause(ramp_s)

    def resume(self, ramp_s: float | None = None) -> None:
        self.sequencer.resume(ramp_s)

    def reverse(self, ramp_s: float = 0.0) -> None:
        self.sequencer.reverse(ramp_s)

    def request_reacquire(self, reason: str) -> None:
        self.sequencer.request_reacquire(reason)

    def __getattr__(self, name: str) -> Any:  # complete, events, paused, ... of the sequencer
        return getattr(self.sequencer, name)

    def _previous_hover(self, index: int) -> int:
        for i in range(index - 1, -1, -1):
            if self.path.segments[i].kind == "hover":
                return i
        return -1

    def step(self, pos_ned_m: Any, t_s: float) -> Any:
        """The sequencer step with the planner's cap applied to eta_trav."""
        g = self.sequencer.step(pos_ned_m, t_s)
        pos = np.asarray(pos_ned_m, dtype=float)
        et = float(g.eta_trav)
        if et > 0.0:
            self._direction = 1.0
        elif et < 0.0:
            self._direction = -1.0
        s0 = self.clear.arc_at(int(g.segment_index), float(g.segment_progress))
        out = self.plan(float(t_s), pos, s0, self._direction, abs(et))
        if out.reverse and not self._reversing:
            self._reversing = True
            self._reverse_target = self._previous_hover(int(g.segment_index) + 1
                                                        if g.segment_kind == "hover"
                                                        else int(g.segment_index))
            self.sequencer.set_speed(-self.planner.config.reverse_speed_m_s, 1.0)
        if self._reversing and not self._hold_sent and self._back_at_target(g, s0):
            self._hold_sent = True
            self.sequencer.set_speed(0.0, 0.5)
            self.planner.arrived(float(t_s))
        cap = out.cap_m_s
        if out.hold_eta_m_s is not None and g.segment_kind != "hover" and not g.holding:
            new_et = self._direction * out.hold_eta_m_s
            rate_scale = 0.0
        elif abs(et) > cap:
            new_et = math.copysign(cap, et)
            rate_scale = cap / abs(et)
        else:
            return g
        dist = float(g.distance_m)
        gk = TWO_OVER_PI * math.atan(float(g.k_f) * dist)
        root = math.sqrt(max(1.0 - gk * gk, 0.0))
        g.vel_ned_m_s = (np.asarray(g.vel_ned_m_s)
                         + (new_et - et) * root * np.asarray(g.tangent))
        g.eta_trav = new_et
        g.eta_trav_rate_m_s2 = float(g.eta_trav_rate_m_s2) * rate_scale
        return g

    def _back_at_target(self, g: Any, s0: float) -> bool:
        if getattr(g, "holding", False):
            return True  # at the mission start
        k = self._reverse_target
        target_s = self.clear.seg_start_s[k] if k >= 0 else 0.0
        return s0 <= target_s + 0.05 or int(g.segment_index) < max(k, 0)


class PlannedTrajectoryController(TrajectoryController):
    """The trajectory baseline with the same distance rule on its time scaling: the
    reference's rate is multiplied by s = cap / nominal speed (negative while reversing),
    velocity feed-forward by s and acceleration by s^2 (module docstring)."""

    name = "trajectory+planner"

    def __init__(self, reference: Any, nominal_speed_m_s: float, path: CompiledPath,
                 planner: TravelPlanner, source: RangeSource,
                 on_action: Callable[[str], None] | None = None,
                 send_acceleration: bool = True):
        self.core = _PlannerCore(path, planner, source, on_action)
        self._scale = 1.0
        self._reverse_target_s: float | None = None
        super().__init__(reference, nominal_speed_m_s, send_acceleration)

    def _advance(self, t_s: float) -> None:
        tau0 = self.tau_s
        super()._advance(t_s)
        self.tau_s = max(0.0, tau0 + (self.tau_s - tau0) * self._scale)

    def control(self, t_s: float, snap: Any, guidance: Any, vel_cmd_ned_m_s: np.ndarray,
                yaw_rad: float) -> Any:
        """The planner's scale from the reference's place on the path, then the reference."""
        ref = self.reference.at(self.tau_s)
        idx = int(ref.segment_index)
        seg = self.core.path.segments[idx]
        along = 0.0 if seg.kind == "hover" else float(seg.closest(ref.pos_ned_m).along_m)
        s0 = self.core.clear.seg_start_s[idx] + along
        reversing = self._scale < 0.0 or self.core.planner.state == "reversing"
        direction = -1.0 if reversing else 1.0
        pos = np.asarray(snap.pos_ned_m if snap.pos_ned_m is not None else ref.pos_ned_m,
                         dtype=float)
        out = self.core.plan(t_s, pos, s0, direction, self.nominal_speed_m_s)
        if out.reverse:
            if self._reverse_target_s is None:
                hovers = [h for h in self.core.clear.hover_s if h < s0 - 1e-6]
                self._reverse_target_s = hovers[-1] if hovers else 0.0
            if s0 <= self._reverse_target_s + 0.05:
                self.core.planner.arrived(t_s)
                self._scale = 0.0
            else:
                self._scale = -min(out.cap_m_s, self.nominal_speed_m_s) / self.nominal_speed_m_s
        elif out.hold_eta_m_s is not None:
            self._scale = direction * out.hold_eta_m_s / self.nominal_speed_m_s
        else:
            self._scale = min(out.cap_m_s, self.nominal_speed_m_s) / self.nominal_speed_m_s
        sp = super().control(t_s, snap, guidance, vel_cmd_ned_m_s, yaw_rad)
        s = self._scale
        vel = tuple(v * s for v in sp.vel_ned_m_s) if sp.vel_ned_m_s is not None else None
        acc = (tuple(a * s * s for a in sp.acc_ned_m_s2)
               if getattr(sp, "acc_ned_m_s2", None) is not None else None)
        return type(sp)(sp.pos_ned_m, vel, acc, sp.yaw_rad)

    def status(self) -> dict[str, Any] | None:
        """The planner's status (as PlannedSequencer.status)."""
        return self.core.status()
