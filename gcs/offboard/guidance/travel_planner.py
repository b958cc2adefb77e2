"""The reactive coefficient planner (pure): the admissible traversal speed |eta_trav| from
the clearance ahead along the path (thesis sections 2.4 and 5.2: eta_trav does not affect
convergence, so range readings may drive it; eta_conv is never touched).

Per tick ``update(now_s, readings, speed_m_s, eta_abs_m_s)`` takes the along-path clearance
of each new range frame (``Reading``: source, frame time, clearance [m] from
guidance.path_clearance) and returns ``PlannerOutput`` with the speed cap [m/s].

* Stop distance (PX4 CollisionPrevention's rule, src/lib/collision_prevention: the distance
  less the distance to keep less what is flown during the delay, then the fastest speed that
  can still stop there; PX4 shapes the braking with the velocity loop's gain
  MPC_XY_VEL_P_ACC, here its time constant response_s = 1 / MPC_XY_VEL_P_ACC is part of the
  delay, since the vehicle follows a velocity command with that first-order lag): with c the
  clearance now (the frame's clearance less what was flown
  since the frame), L = latency_s + (confirm_frames - 1) frame periods and a = decel_m_s2,
  v_adm = -a L + sqrt((a L)^2 + 2 a (c - keep_m)) (0 when c <= keep_m): flying at v_adm for
  L then braking at a stops keep_m short of the return.
* False echoes: per source the clearance used is the LARGEST of its last ``confirm_frames``
  frames, so a return must persist that many frames to slow the vehicle (a one-frame spike
  does nothing); the extra frame of delay is in L.
* Hysteresis: below ``stop_speed_m_s`` the state is "blocked" (cap 0; "waiting" once the
  vehicle is slower than ``stopped_speed_m_s``), and it stays so until c - keep_m has been
  above ``resume_margin_m`` for ``resume_after_s``; the cap then rises at most at
  ``resume_accel_m_s2`` (it falls at once).
* Dropout: no frame for ``stale_after_s`` (PX4's RANGE_STREAM_TIMEOUT_US, 0.5 s) -> state
  "dropout": the cap is ``dropout_speed_m_s`` and never more than v_adm of the last known
  clearance less what was flown since (not blind).
* Blocked policy: after ``wait_timeout_s`` of waiting (None: wait for ever), ``on_timeout``:
  "hold" or "land" (requested_action) or "reverse": state "reversing" at
  ``reverse_speed_m_s`` back along the path (the driver flies it; the clearance is then the
  one behind) to the previous hover point, then ``after_reverse`` ("land" or "hold").
* Operator overrides: ``override("resume")`` (at own risk: obstacles ignored, cap
  ``override_speed_m_s``, until the path is clear again), ``override("reverse")``,
  ``override("land")``, ``override("hold")``.

No I/O: the driver (guidance.planned_sequencer) feeds it. Speeds [m/s], distances [m], times
[s] on one clock.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

STATES = ("clear", "slowing", "blocked", "waiting", "reversing", "dropout", "override",
          "stopped")
TIMEOUT_POLICIES = ("hold", "land", "reverse")
AFTER_REVERSE = ("land", "hold")
DEFAULT_RESPONSE_S = 1.0 / 1.8
"""1 / MPC_XY_VEL_P_ACC at PX4's default gain 1.8 [s]: the velocity loop's time constant."""


@dataclass(frozen=True)
class PlannerConfig:
    """Tuning of the coefficient planner (module docstring; [m], [m/s], [m/s^2], [s]).

    response_s: the vehicle's velocity response time constant (None: the driver sets
    1 / MPC_XY_VEL_P_ACC of the vehicle, else PX4's default 1 / 1.8 s)."""

    decel_m_s2: float = 1.0
    latency_s: float = 0.35
    response_s: float | None = None
    hold_gain_1_s: float = 1.0
    hold_speed_m_s: float = 0.3
    keep_m: float = 0.5
    half_width_m: float = 0.55
    lookahead_m: float = 8.0
    stop_speed_m_s: float = 0.05
    stopped_speed_m_s: float = 0.1
    resume_margin_m: float = 0.5
    resume_after_s: float = 1.0
    resume_accel_m_s2: float = 0.5
    stale_after_s: float = 0.5
    dropout_speed_m_s: float = 0.3
    confirm_frames: int = 2
    wait_timeout_s: float | None = None
    on_timeout: str = "hold"
    reverse_speed_m_s: float = 0.5
    after_reverse: str = "land"
    override_speed_m_s: float = 0.3
    warn_half_width_m: float = 1.3
    warn_lookahead_m: float = 4.0
    warn_speed_m_s: float = 0.5

    def __post_init__(self) -> None:
        if self.response_s is not None and not (math.isfinite(self.response_s)
                                                and self.response_s >= 0.0):
            raise ValueError(f"response_s must be a finite number >= 0, got {self.response_s}")
        for name in ("decel_m_s2", "half_width_m", "lookahead_m", "stale_after_s",
                     "reverse_speed_m_s", "resume_accel_m_s2", "warn_half_width_m",
                     "warn_lookahead_m", "warn_speed_m_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        for name in ("latency_s", "keep_m", "stop_speed_m_s", "stopped_speed_m_s",
                     "resume_margin_m", "resume_after_s", "dropout_speed_m_s",
                     "override_speed_m_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not (isinstance(self.confirm_frames, int) and self.confirm_frames >= 1):
            raise ValueError(f"confirm_frames must be an integer >= 1, got {self.confirm_frames}")
        if self.wait_timeout_s is not None and not self.wait_timeout_s >= 0.0:
            raise ValueError(f"wait_timeout_s must be >= 0 or None, got {self.wait_timeout_s}")
        if self.on_timeout not in TIMEOUT_POLICIES:
            raise ValueError(f"on_timeout must be one of {TIMEOUT_POLICIES}, got "
                             f"{self.on_timeout!r}")
        if self.after_reverse not in AFTER_REVERSE:
            raise ValueError(f"after_reverse must be one of {AFTER_REVERSE}, got "
                             f"{self.after_reverse!r}")

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> PlannerConfig:
        """From a scenario's / CLI's plain dict (unknown keys refused by name)."""
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ValueError(f"unknown travel planner setting(s) {unknown}; known: "
                             f"{sorted(known)}")
        return cls(**raw)


def admissible_speed(clearance_m: float, keep_m: float, decel_m_s2: float,
                     latency_s: float) -> float:
    """The fastest speed [m/s] that, flown for latency_s then braked at decel_m_s2, stops
    keep_m short of a return clearance_m ahead (inf for an infinite clearance)."""
    if math.isinf(clearance_m):
        return math.inf
    free = clearance_m - keep_m
    if free <= 0.0:
        return 0.0
    al = decel_m_s2 * latency_s
    return -al + math.sqrt(al * al + 2.0 * decel_m_s2 * free)


def stop_distance_m(speed_m_s: float, decel_m_s2: float, latency_s: float) -> float:
    """Distance [m] flown from speed_m_s over latency_s then braking at decel_m_s2."""
    v = max(speed_m_s, 0.0)
    return v * latency_s + v * v / (2.0 * decel_m_s2)


@dataclass(frozen=True)
class Reading:
    """The along-path clearance of one range frame: source, frame time [s], clearance [m]
    (inf: nothing in the corridor within range); warn: a return in the warning field."""

    source: str
    t_s: float
    clearance_m: float
    warn: bool = False


@dataclass(frozen=True)
class PlannerOutput:
    """One planner step: cap_m_s (the admissible |eta_trav|, inf = no limit), state,
    clearance_m (None when unknown), waiting_s, message, and requested_action ("land" |
    "hold" | None) for the driver; reverse: True while the vehicle should fly back;
    hold_eta_m_s: while blocked / waiting, the signed eta_trav (in the direction of travel)
    that holds the vehicle keep_m short of the obstacle (None otherwise)."""

    cap_m_s: float
    state: str
    clearance_m: float | None
    waiting_s: float
    message: str
    requested_action: str | None = None
    reverse: bool = False
    hold_eta_m_s: float | None = None

    def status(self) -> dict[str, Any]:
        """The runner status' ``travel_planner`` value."""
        c = self.clearance_m
        return {"state": self.state,
                "clearance_m": None if c is None or math.isinf(c) else round(c, 3),
                "waiting_s": round(self.waiting_s, 2), "message": self.message}


@dataclass
class _Source:
    history: deque = field(default_factory=deque)
    warns: deque = field(default_factory=deque)
    last_t: float | None = None
    period_s: float = 0.1


class TravelPlanner:
    """The coefficient planner's state machine (see the module docstring)."""

    def __init__(self, config: PlannerConfig | None = None):
        self.config = config or PlannerConfig()
        self.state = "clear"
        self._sources: dict[str, _Source] = {}
        self._clear_since: float | None = None
        self._wait_t0: float | None = None
        self._waiting_s = 0.0
        self._cap = math.inf
        self._last_t: float | None = None
        self._last_frame_t: float | None = None
        self._travelled_since_frame = 0.0
        self._known_clearance = math.inf
        self._pending_override: str | None = None
        self._action: str | None = None
        self.events: list[tuple[float, str, str]] = []

    # -- operator ---------------------------------------------------------------------------
    def override(self, kind: str) -> None:
        """The operator's choice: "resume" (at own risk), "reverse", "land" or "hold"."""
        if kind not in ("resume", "reverse", "land", "hold"):
            raise ValueError(f"override takes resume|reverse|land|hold, got {kind!r}")
        self._pending_override = kind

    def arrived(self, now_s: float) -> None:
        """The driver reports the vehicle back at the previous hover point (reversing ends)."""
        if self.state == "reversing":
            self._set(now_s, "stopped", f"back at the previous hover point; "
                      f"{self.config.after_reverse}")
            self._action = self.config.after_reverse

    # -- the step ---------------------------------------------------------------------------
    def _set(self, now_s: float, state: str, detail: str) -> None:
        if state != self.state:
            self.events.append((now_s, state, detail))
            self.state = state

    def _latency(self) -> float:
        periods = [s.period_s for s in self._sources.values()] or [0.1]
        return self.config.latency_s + (self.config.confirm_frames - 1) * max(periods)

    def _ingest(self, readings: Sequence[Reading]) -> None:
        n = self.config.confirm_frames
        for r in readings:
            src = self._sources.setdefault(r.source, _Source(deque(maxlen=n), deque(maxlen=n)))
            src.warns.append(bool(r.warn))
            if src.last_t is not None and r.t_s > src.last_t:
                src.period_s = 0.7 * src.period_s + 0.3 * (r.t_s - src.last_t)
            src.last_t = r.t_s
            src.history.append(r.clearance_m)
            if self._last_frame_t is None or r.t_s >= self._last_frame_t:
                self._last_frame_t = r.t_s
                self._travelled_since_frame = 0.0

    def _filtered_clearance(self, now_s: float) -> float | None:
        """min over fresh sources of (max of that source's last confirm_frames clearances),
        less the distance flown since the newest frame; None when no source is fresh."""
        best: float | None = None
        for src in self._sources.values():
            if src.last_t is None or now_s - src.last_t > self.config.stale_after_s:
                continue
            if not src.history:
                continue
            c = max(src.history)
            best = c if best is None else min(best, c)
        if best is None:
            return None
        return best - self._travelled_since_frame

    def _warned(self, now_s: float) -> bool:
        """A fresh source saw a return in the warning field in each of its last frames."""
        n = self.config.confirm_frames
        return any(src.last_t is not None and now_s - src.last_t <= self.config.stale_after_s
                   and len(src.warns) >= n and all(src.warns)
                   for src in self._sources.values())

    def update(self, now_s: float, readings: Sequence[Reading], speed_m_s: float,
               eta_abs_m_s: float) -> PlannerOutput:
        """One step at now_s with the frames new since the last step, the vehicle's speed
        along the path [m/s] and the |eta_trav| the sequencer commands [m/s]."""
        cfg = self.config
        dt = 0.0 if self._last_t is None else max(now_s - self._last_t, 0.0)
        self._last_t = now_s
        self._travelled_since_frame += abs(speed_m_s) * dt
        self._known_clearance -= abs(speed_m_s) * dt
        self._ingest(readings)
        self._action = None if self.state != "stopped" else self._action
        c = self._filtered_clearance(now_s)
        if c is not None:
            self._known_clearance = c
        lat = self._latency()
        tau = DEFAULT_RESPONSE_S if cfg.response_s is None else cfg.response_s
        v_adm = max(admissible_speed(c if c is not None else self._known_clearance,
                                     cfg.keep_m, cfg.decel_m_s2, lat)
                    - cfg.decel_m_s2 * tau, 0.0)
        free = (c if c is not None else -math.inf) - cfg.keep_m

        ov, self._pending_override = self._pending_override, None
        if ov == "land" or ov == "hold":
            self._set(now_s, "stopped", f"operator: {ov}")
            self._action = ov
        elif ov == "reverse":
            self._set(now_s, "reversing", "operator: reverse to the previous hover point")
        elif ov == "resume":
            self._set(now_s, "override", "operator: resume at own risk")

        st = self.state
        if st == "stopped":
            return self._out(now_s, 0.0, c, self._action)
        if st == "override":
            if c is not None and free > cfg.resume_margin_m and v_adm >= eta_abs_m_s:
                self._set(now_s, "clear", "path clear again; planner active")
            else:
                return self._out(now_s, self._rise(min(cfg.override_speed_m_s, eta_abs_m_s),
                                                   dt), c)
        if st == "reversing":
            cap = min(cfg.reverse_speed_m_s, v_adm)
            return self._out(now_s, self._rise(cap, dt), c, reverse=True)

        if c is None:  # no fresh frame: dropout
            self._set(now_s, "dropout", "no range data: slowing to a safe speed")
            self._clear_since = None
            return self._out(now_s, min(self._rise(cfg.dropout_speed_m_s, dt), v_adm), c)

        if st in ("blocked", "waiting"):
            if free > cfg.resume_margin_m:
                self._clear_since = now_s if self._clear_since is None else self._clear_since
            else:
                self._clear_since = None
            if self._clear_since is None or now_s - self._clear_since < cfg.resume_after_s:
                if st == "blocked" and abs(speed_m_s) < cfg.stopped_speed_m_s:
                    self._wait_t0 = now_s
                    self._set(now_s, "waiting", "stopped short of the obstacle; waiting")
                if self.state == "waiting":
                    assert self._wait_t0 is not None
                    self._waiting_s = now_s - self._wait_t0
                    if cfg.wait_timeout_s is not None and self._waiting_s >= cfg.wait_timeout_s:
                        return self._on_timeout(now_s, c)
                return self._out(now_s, 0.0, c)
            self._set(now_s, "clear", "path clear: going on")
            self._waiting_s = 0.0
            self._wait_t0 = None

        if v_adm < cfg.stop_speed_m_s:
            self._set(now_s, "blocked", "obstacle on the path: stopping")
            self._clear_since = None
            self._cap = 0.0
            return self._out(now_s, 0.0, c)
        if self._warned(now_s):
            v_adm = min(v_adm, cfg.warn_speed_m_s)
        if v_adm < eta_abs_m_s:
            self._set(now_s, "slowing", "obstacle on the path: slowing")
        else:
            self._set(now_s, "clear", "path clear")
        return self._out(now_s, self._rise(v_adm, dt), c)

    def _on_timeout(self, now_s: float, c: float | None) -> PlannerOutput:
        cfg = self.config
        if cfg.on_timeout == "reverse":
            self._set(now_s, "reversing", f"waited {self._waiting_s:.0f} s: reversing to the "
                      "previous hover point")
            return self._out(now_s, 0.0, c, reverse=True)
        self._set(now_s, "stopped", f"waited {self._waiting_s:.0f} s: {cfg.on_timeout}")
        self._action = cfg.on_timeout
        return self._out(now_s, 0.0, c, self._action)

    def _rise(self, target: float, dt: float) -> float:
        """The cap moves to target: down at once, up at most resume_accel_m_s2."""
        if target <= self._cap or math.isinf(self._cap):
            self._cap = target
        else:
            self._cap = min(target, self._cap + self.config.resume_accel_m_s2 * dt)
        return self._cap

    def _out(self, now_s: float, cap: float, c: float | None, action: str | None = None,
             reverse: bool = False) -> PlannerOutput:
        if cap == 0.0:
            self._cap = 0.0
        hold = None
        if self.state in ("blocked", "waiting") and c is not None and math.isfinite(c):
            cfg = self.config
            hold = min(max(cfg.hold_gain_1_s * (c - cfg.keep_m), -cfg.hold_speed_m_s),
                       cfg.stop_speed_m_s)
        return PlannerOutput(cap, self.state, c, self._waiting_s, self._message(c), action,
                             reverse, hold)

    def _message(self, c: float | None) -> str:
        st = self.state
        dist = "?" if c is None or math.isinf(c) else f"{max(c, 0.0):.1f} m"
        if st == "waiting":
            return f"blocked: obstacle {dist} ahead, waiting {self._waiting_s:.0f} s"
        if st == "blocked":
            return f"blocked: obstacle {dist} ahead, stopping"
        if st == "slowing":
            return (f"slowing: obstacle {dist} ahead" if dist != "?"
                    else "slowing: obstacle near the path ahead")
        if st == "dropout":
            return (f"dropout: no range data, slowed to {self.config.dropout_speed_m_s:.1f} "
                    "m/s")
        if st == "reversing":
            return "reversing to the previous hover point"
        if st == "override":
            return "override: operator resumed at own risk"
        if st == "stopped":
            return f"stopped: {self._action or 'hold'}"
        return "clear" if c is None or math.isinf(c) else f"clear: nearest on path {dist}"
