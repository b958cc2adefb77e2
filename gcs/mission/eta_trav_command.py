"""The sequencer's eta_trav command [m/s] and its ramps, as functions of time [s]. Pure.

eta_trav = base x release x pause, with
* base: the planned speed of the active segment, or the operator's override (`set_speed`:
  0 holds on the path, negative flies back, None returns to the plan), blended from the value
  it had over ``ramp_s`` with the C1 smoothstep;
* release: 0 -> 1 over ``ramp_time_s`` after a hover (and at the start if asked): `release`;
* pause: a factor blended to 0 by `blend_pause(0, ...)` and back to 1 by `blend_pause(1, ...)`.

The planned speed is the caller's (the active segment's), passed in on every call. Blends
that have finished collapse to their targets, so the common case costs two comparisons.
"""

from __future__ import annotations

import math

from gcs.mission.ramps import smoothstep, smoothstep_rate


class EtaTravCommand:
    """The speed command, the release ramp and the pause factor of one sequencer."""

    def __init__(self, ramp_time_s: float, pause_ramp_s: float):
        self.ramp_time_s = ramp_time_s
        self.pause_ramp_s = pause_ramp_s
        self.release_t: float | None = None
        # Speed command: blend from sp_from to sp_to (None = planned) from sp_t0.
        self.sp_from = 0.0
        self.sp_to: float | None = None
        self.sp_t0 = -math.inf
        self.sp_ramp = 0.0
        # Pause factor: blend from p_from to p_to (0 or 1) from p_t0.
        self.paused = False
        self.p_from = 1.0
        self.p_to = 1.0
        self.p_t0 = -math.inf
        self.p_ramp = 0.0

    def begin(self, t: float, ramp_at_start: bool) -> None:
        """The first step at t [s]: commands given before it start their blends now."""
        self.sp_t0 = max(self.sp_t0, t)
        self.p_t0 = max(self.p_t0, t)
        if ramp_at_start:
            self.release_t = t

    def set_speed(self, eta_trav_m_s: float | None, ramp_s: float, t: float,
                  planned: float) -> None:
        """Blend from the current base to eta_trav_m_s (None: the plan) over ramp_s from t."""
        self.sp_from = self.base(t, planned)[0]
        self.sp_to = None if eta_trav_m_s is None else float(eta_trav_m_s)
        self.sp_t0 = t
        self.sp_ramp = float(ramp_s)

    def blend_pause(self, target: float, ramp_s: float | None, t: float) -> None:
        """Blend the pause factor to target (0 or 1) over ramp_s (None: pause_ramp_s) from t."""
        if ramp_s is not None and not (math.isfinite(ramp_s) and ramp_s >= 0.0):
            raise ValueError(f"ramp_s must be a finite number >= 0, got {ramp_s}")
        self.p_from = self.pause_factor(t)[0]
        self.p_to = target
        self.p_t0 = t
        self.p_ramp = self.pause_ramp_s if ramp_s is None else float(ramp_s)

    def pause_factor(self, t: float) -> tuple[float, float]:
        """(pause factor, its time derivative [1/s]) at t."""
        if self.p_from == self.p_to:
            return self.p_to, 0.0
        ramp = self.p_ramp
        if ramp <= 0.0 or t >= self.p_t0 + ramp:
            self.p_from = self.p_to  # blend finished
            return self.p_to, 0.0
        tau = (t - self.p_t0) / ramp
        span = self.p_to - self.p_from
        return self.p_from + span * smoothstep(tau), span * smoothstep_rate(tau) / ramp

    def base(self, t: float, planned: float) -> tuple[float, float]:
        """(commanded eta_trav before ramps and pause [m/s], its time derivative [m/s^2])."""
        target = planned if self.sp_to is None else self.sp_to
        ramp = self.sp_ramp
        if ramp <= 0.0:
            return target, 0.0
        if t >= self.sp_t0 + ramp:
            self.sp_ramp = 0.0  # blend finished
            return target, 0.0
        tau = (t - self.sp_t0) / ramp
        span = target - self.sp_from
        return self.sp_from + span * smoothstep(tau), span * smoothstep_rate(tau) / ramp

    def direction(self, t: float, planned: float) -> float:
        """Sign of the command, ignoring ramps and pause (+1 on planned hovers)."""
        if self.sp_ramp <= 0.0 and self.sp_to is None:
            return 1.0
        b = self.base(t, planned)[0]
        if b > 0.0:
            return 1.0
        if b < 0.0:
            return -1.0
        return 1.0 if self.sp_to is None else 0.0

    def value(self, t: float, planned: float) -> tuple[float, float]:
        """(eta_trav [m/s], d(eta_trav)/dt [m/s^2]) at t: base x release x pause."""
        base, dbase = self.base(t, planned)
        if self.release_t is None and self.p_to == 1.0 and self.p_from == 1.0:
            return base, dbase
        ramp, dramp = 1.0, 0.0
        if self.release_t is not None and self.ramp_time_s > 0.0:
            tau = (t - self.release_t) / self.ramp_time_s
            if tau >= 1.0:
                self.release_t = None
            else:
                ramp = smoothstep(tau)
                dramp = smoothstep_rate(tau) / self.ramp_time_s
        p, dp = self.pause_factor(t)
        return base * ramp * p, dbase * ramp * p + base * dramp * p + base * ramp * dp
