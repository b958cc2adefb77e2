"""Pure safety guards applied to every setpoint: speed clamp, altitude band, geofence.

Frames: local NED metres; altitude ``alt_m`` = -down [m] above the local origin (home).
Fences are horizontal inclusion regions in the local north-east plane [m].

Velocity setpoints are limited by a barrier: the velocity component towards a boundary may
not exceed ``barrier_gain_1_s`` x (distance to that boundary - margin). Far from a boundary
nothing changes; at the margin the vehicle may only move parallel to it or away; beyond it
(outside) the guard commands a return at the same gain. Position setpoints are projected
into the allowed region. No I/O, no state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from contract.setpoints import (
    PositionSetpoint,
    RateSetpoint,
    Setpoint,
    ThrustMomentSetpoint,
    VelocitySetpoint,
)


class Fence(Protocol):
    """A horizontal inclusion region in local north-east metres."""

    name: str

    def contains(self, p_ne_m: np.ndarray) -> bool:
        """True when the NE point [m] is inside."""
        ...

    def nearest_boundary_points(self, p_ne_m: np.ndarray) -> list[np.ndarray]:
        """Closest boundary point [m NE] of each boundary piece (edge, or the circle)."""
        ...


@dataclass(frozen=True)
class CircleFence:
    """Inclusion circle: centre [m NE] and radius [m]."""

    center_ne_m: tuple[float, float]
    radius_m: float
    name: str = "circle fence"

    def __post_init__(self) -> None:
        if not self.radius_m > 0.0:
            raise ValueError(f"{self.name}: radius_m must be > 0, got {self.radius_m}")

    def contains(self, p_ne_m: np.ndarray) -> bool:
        return float(np.hypot(*(p_ne_m - np.asarray(self.center_ne_m)))) <= self.radius_m

    def nearest_boundary_points(self, p_ne_m: np.ndarray) -> list[np.ndarray]:
        c = np.asarray(self.center_ne_m, dtype=float)
        r = p_ne_m - c
        n = float(np.hypot(*r))
        u = np.array([1.0, 0.0]) if n < 1e-9 else r / n
        return [c + self.radius_m * u]


@dataclass(frozen=True)
class PolygonFence:
    """Inclusion polygon: vertices [m NE] in order (either winding), at least 3."""

    vertices_ne_m: tuple[tuple[float, float], ...]
    name: str = "polygon fence"

    def __post_init__(self) -> None:
        if len(self.vertices_ne_m) < 3:
            raise ValueError(f"{self.name}: a polygon needs at least 3 vertices")

    def contains(self, p_ne_m: np.ndarray) -> bool:
        x, y = float(p_ne_m[0]), float(p_ne_m[1])
        inside = False
        v = self.vertices_ne_m
        j = len(v) - 1
        for i in range(len(v)):
            xi, yi = v[i]
            xj, yj = v[j]
            if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
                inside = not inside
            j = i
        return inside

    def nearest_boundary_points(self, p_ne_m: np.ndarray) -> list[np.ndarray]:
        out = []
        v = np.asarray(self.vertices_ne_m, dtype=float)
        for i in range(len(v)):
            a, b = v[i], v[(i + 1) % len(v)]
            ab = b - a
            L2 = float(ab @ ab)
            s = 0.0 if L2 < 1e-18 else float(np.clip((p_ne_m - a) @ ab / L2, 0.0, 1.0))
            out.append(a + s * ab)
        return out


@dataclass(frozen=True)
class SafetyLimits:
    """Limits every setpoint is held to.

    max_speed_m_s: total speed [m/s]; max_up_m_s / max_down_m_s: vertical [m/s];
    alt_floor_m / alt_ceiling_m: altitude band above the local origin [m], None = unbounded;
    fences: horizontal inclusion regions (all must contain the vehicle); margin_m: keep-out
    distance inside every boundary [m]; barrier_gain_1_s: allowed approach speed per metre of
    remaining distance [1/s].
    """

    max_speed_m_s: float = 3.0
    max_up_m_s: float = 1.5
    max_down_m_s: float = 1.0
    alt_floor_m: float | None = 0.5
    alt_ceiling_m: float | None = 50.0
    fences: tuple[Fence, ...] = field(default=())
    margin_m: float = 0.5
    barrier_gain_1_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("max_speed_m_s", "max_up_m_s", "max_down_m_s", "barrier_gain_1_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"SafetyLimits.{name} must be a finite number > 0, got {value}")
        if not (math.isfinite(self.margin_m) and self.margin_m >= 0.0):
            raise ValueError(f"SafetyLimits.margin_m must be >= 0, got {self.margin_m}")
        if (
            self.alt_floor_m is not None
            and self.alt_ceiling_m is not None
            and self.alt_floor_m + 2 * self.margin_m >= self.alt_ceiling_m
        ):
            raise ValueError(
                f"SafetyLimits: altitude floor {self.alt_floor_m} m and ceiling "
                f"{self.alt_ceiling_m} m leave no room with margin {self.margin_m} m"
            )


@dataclass(frozen=True, slots=True)
class GuardResult:
    """The guarded setpoint and the names of the guards that changed it (empty: untouched)."""

    setpoint: Setpoint
    applied: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class LimitViolation:
    """A point that breaks the limits: which limit and by how much [m]."""

    limit: str
    excess_m: float
    point_ned_m: tuple[float, float, float]


def check_point(p_ned_m: np.ndarray, limits: SafetyLimits) -> LimitViolation | None:
    """The first limit the point [m NED] breaks (within the margin counts), or None."""
    p = np.asarray(p_ned_m, dtype=float)
    alt = -float(p[2])
    pt = (float(p[0]), float(p[1]), float(p[2]))
    if limits.alt_floor_m is not None and alt < limits.alt_floor_m:
        return LimitViolation("altitude floor", limits.alt_floor_m - alt, pt)
    if limits.alt_ceiling_m is not None and alt > limits.alt_ceiling_m:
        return LimitViolation("altitude ceiling", alt - limits.alt_ceiling_m, pt)
    for fence in limits.fences:
        inside, dist = _fence_distance(fence, p[:2])
        if not inside:
            return LimitViolation(fence.name, dist + limits.margin_m, pt)
        if dist < limits.margin_m:
            return LimitViolation(f"{fence.name} margin", limits.margin_m - dist, pt)
    return None


def _fence_distance(fence: Fence, p_ne: np.ndarray) -> tuple[bool, float]:
    """(inside, distance to the nearest boundary point [m])."""
    pts = fence.nearest_boundary_points(p_ne)
    dist = min(float(np.hypot(*(q - p_ne))) for q in pts)
    return fence.contains(p_ne), dist


def _barrier(v: np.ndarray, u: np.ndarray, room_m: float, gain: float) -> tuple[np.ndarray, bool]:
    """Limit v's component along unit u to gain * room_m; returns (v, changed)."""
    excess = float(v @ u) - gain * room_m
    if excess > 1e-12:
        return v - excess * u, True
    return v, False


def guard_velocity(
    vel_ned_m_s: np.ndarray, pos_ned_m: np.ndarray, limits: SafetyLimits
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Velocity [m/s NED] at position [m NED] after the fence, altitude and speed guards."""
    v = np.array(vel_ned_m_s, dtype=float)
    p = np.asarray(pos_ned_m, dtype=float)
    applied: list[str] = []
    if not np.all(np.isfinite(v)):
        v = np.zeros(3)
        applied.append("non-finite")
    # Horizontal fences: one barrier per boundary piece.
    reach = limits.margin_m + limits.max_speed_m_s / limits.barrier_gain_1_s + 1.0
    for fence in limits.fences:
        p_ne = p[:2]
        inside = fence.contains(p_ne)
        changed_any = False
        pts = fence.nearest_boundary_points(p_ne)
        if not inside:
            # Outside: one barrier, against the nearest boundary point only.
            pts = [min(pts, key=lambda b: float(np.hypot(*(b - p_ne))))]
        for q in pts:
            r = q - p_ne
            dist = float(np.hypot(*r))
            if (inside and dist > reach) or dist < 1e-9:
                continue
            # u points from the vehicle towards the boundary when inside, away when outside.
            u_ne = r / dist if inside else -r / dist
            room = dist - limits.margin_m if inside else -(dist + limits.margin_m)
            vh, changed = _barrier(v[:2], u_ne, room, limits.barrier_gain_1_s)
            if changed:
                v[:2] = vh
                changed_any = True
        if changed_any:
            applied.append(fence.name)
    # Altitude band (up = -down).
    alt = -float(p[2])
    v_up = -float(v[2])
    if limits.alt_ceiling_m is not None:
        cap = limits.barrier_gain_1_s * (limits.alt_ceiling_m - limits.margin_m - alt)
        if v_up > cap:
            v_up = cap
            applied.append("altitude ceiling")
    if limits.alt_floor_m is not None:
        floor = -limits.barrier_gain_1_s * (alt - limits.alt_floor_m - limits.margin_m)
        if v_up < floor:
            v_up = floor
            applied.append("altitude floor")
    # Vertical and total speed.
    if v_up > limits.max_up_m_s:
        v_up = limits.max_up_m_s
        applied.append("climb rate")
    elif v_up < -limits.max_down_m_s:
        v_up = -limits.max_down_m_s
        applied.append("descent rate")
    v[2] = -v_up
    speed = float(np.linalg.norm(v))
    if speed > limits.max_speed_m_s:
        v *= limits.max_speed_m_s / speed
        applied.append("speed")
    return v, tuple(applied)


def clamp_position(
    pos_ned_m: np.ndarray, limits: SafetyLimits
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Position [m NED] moved into the allowed region (altitude band, fences with margin)."""
    p = np.array(pos_ned_m, dtype=float)
    applied: list[str] = []
    if not np.all(np.isfinite(p)):
        raise ValueError(f"position setpoint is not finite: {p.tolist()}")
    alt = -float(p[2])
    if limits.alt_ceiling_m is not None and alt > limits.alt_ceiling_m - limits.margin_m:
        p[2] = -(limits.alt_ceiling_m - limits.margin_m)
        applied.append("altitude ceiling")
    if limits.alt_floor_m is not None and alt < limits.alt_floor_m + limits.margin_m:
        p[2] = -(limits.alt_floor_m + limits.margin_m)
        applied.append("altitude floor")
    for fence in limits.fences:
        p_ne = p[:2]
        inside, dist = _fence_distance(fence, p_ne)
        if inside and dist >= limits.margin_m:
            continue
        pts = fence.nearest_boundary_points(p_ne)
        q = min(pts, key=lambda b: float(np.hypot(*(b - p_ne))))
        r = q - p_ne
        n = float(np.hypot(*r))
        if n < 1e-9:
            continue
        inward = r / n if not inside else -r / n
        p[:2] = q + inward * limits.margin_m
        applied.append(fence.name)
    return p, tuple(applied)


def guard_setpoint(sp: Setpoint, pos_ned_m: np.ndarray, limits: SafetyLimits) -> GuardResult:
    """Apply every guard to a setpoint built at the estimated position [m NED].

    Velocity: fence/altitude barriers and speed limits. Position: the target is projected into
    the region and its velocity feed-forward guarded like a velocity setpoint at the target.
    Rate and thrust + moment setpoints carry no position or velocity: returned unchanged
    (their controller limits its own velocity command before converting it).
    """
    if isinstance(sp, VelocitySetpoint):
        v, applied = guard_velocity(np.asarray(sp.vel_ned_m_s), pos_ned_m, limits)
        if not applied:
            return GuardResult(sp, ())
        return GuardResult(VelocitySetpoint(_vec3(v), sp.yaw_rad, sp.yaw_rate_rad_s), applied)
    if isinstance(sp, PositionSetpoint):
        p, applied_p = clamp_position(np.asarray(sp.pos_ned_m), limits)
        vel = sp.vel_ned_m_s
        applied_v: tuple[str, ...] = ()
        if vel is not None:
            v, applied_v = guard_velocity(np.asarray(vel), p, limits)
            vel = _vec3(v)
        acc = sp.acc_ned_m_s2
        applied = tuple(dict.fromkeys(applied_p + applied_v))
        if applied and acc is not None:
            # A clamped target invalidates the feed-forward acceleration.
            acc = (0.0, 0.0, 0.0)
        if not applied:
            return GuardResult(sp, ())
        return GuardResult(
            PositionSetpoint(_vec3(p), vel, acc, sp.yaw_rad, sp.yaw_rate_rad_s), applied
        )
    if isinstance(sp, RateSetpoint | ThrustMomentSetpoint):
        return GuardResult(sp, ())
    raise TypeError(f"not a setpoint: {type(sp).__name__}")


def _vec3(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


@dataclass(frozen=True, slots=True)
class StaleState:
    """What the stale-telemetry guard says: ok | brake (send zero velocity) | hold."""

    status: str
    age_s: float


def telemetry_staleness(
    position_age_s: float, stale_after_s: float = 0.5, hold_after_s: float = 1.0
) -> StaleState:
    """Classify the age of the latest position sample [s].

    age <= stale_after_s: "ok"; up to hold_after_s: "brake" (command zero velocity);
    beyond: "hold" (give the vehicle to the autopilot's Hold).
    """
    if not 0.0 < stale_after_s <= hold_after_s:
        raise ValueError(
            f"need 0 < stale_after_s <= hold_after_s, got {stale_after_s}, {hold_after_s}"
        )
    if position_age_s <= stale_after_s:
        return StaleState("ok", position_age_s)
    if position_age_s <= hold_after_s:
        return StaleState("brake", position_age_s)
    return StaleState("hold", position_age_s)
