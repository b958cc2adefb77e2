"""The run-time range sensors: frames at each sensor's own rate, and their MAVLink fields.

``RangeRig.update(t_s, pos_ned_m, yaw_rad, obstacles)`` samples every sensor whose next
sample time has come (true position and heading: the sensors are on the airframe; planar:
the rays are horizontal at the vehicle's altitude, as PX4's collision prevention assumes for
OBSTACLE_DISTANCE) and returns the frames released now (a frame is released ``latency_s``
after it was measured). Distances in a frame [m]: finite = a return, ``inf`` = nothing within
the maximum range. Noise is seeded (``random.Random(f"range:{seed}:{sensor}")``).

The MAVLink encoding follows common.xml and PX4's ObstacleDistance.msg (and PX4
src/lib/collision_prevention/CollisionPrevention.cpp, which consumes them):

* OBSTACLE_DISTANCE: distances[72] in cm; index 0 at ``angle_offset`` deg from the nose
  (frame MAV_FRAME_BODY_FRD = 12), each bin ``increment_f`` deg wide clockwise (the uint8
  ``increment`` is its rounded value, PX4 uses increment_f when non-zero); a return is its
  distance (0 valid: touching); no obstacle within range is ``max_distance + 1``; bins the
  sensor does not have (sectors < 72) are UINT16_MAX ("unknown / not used"); min_distance
  and max_distance in cm; sensor_type MAV_DISTANCE_SENSOR_LASER.
* DISTANCE_SENSOR: min/max/current distance in cm, type MAV_DISTANCE_SENSOR_LASER,
  orientation MAV_SENSOR_ROTATION_NONE (forward; a multiple of 45 deg of yaw maps to
  MAV_SENSOR_ROTATION_YAW_45..315), covariance 255 (unknown is UINT8_MAX), horizontal and
  vertical fov [rad], signal_quality 100 for a return; nothing within range: current
  distance max_distance + 1 with signal_quality 0 (PX4 reads an out-of-range, valid reading
  as max_distance).
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from sim_bridge.sensors.config import SensorsConfig
from sim_bridge.sensors.raycast import cast

UINT16_MAX = 65535
UINT8_MAX = 255
BINS = 72
MAV_FRAME_BODY_FRD = 12
MAV_DISTANCE_SENSOR_LASER = 0
# MAV_SENSOR_ORIENTATION: ROTATION_NONE = 0, YAW_45 = 1, ... YAW_315 = 7 (common.xml)
MAV_SENSOR_ROTATION_NONE = 0


@dataclass(frozen=True)
class RangeFrame:
    """One measurement of one sensor.

    sensor: "rangefinder" | "scanner"; t_s: measurement time [s sim]; angles_body_rad: bearing
    of each beam / bin centre, clockwise from the nose [rad, body FRD yaw]; distances_m:
    per beam [m], inf = nothing within max_m; min_m / max_m: the sensor's limits [m].
    """

    sensor: str
    t_s: float
    angles_body_rad: tuple[float, ...]
    distances_m: tuple[float, ...]
    min_m: float
    max_m: float
    fov_rad: float = 0.0


def _bin_of(bearing_deg: float, offset_deg: float, increment_deg: float, n: int) -> int:
    return int(math.floor(((bearing_deg - offset_deg + increment_deg / 2.0) % 360.0)
                          / increment_deg)) % n


class RangeRig:
    """The sensors of a ``SensorsConfig`` at run time (see the module docstring)."""

    def __init__(self, config: SensorsConfig, seed: int = 0):
        self.config = config
        self._rng = {name: random.Random(f"range:{seed}:{name}")
                     for name in ("rangefinder", "scanner", "loss")}
        self._next: dict[str, float] = {}
        if config.rangefinder is not None:
            self._next["rangefinder"] = 0.0
        if config.scanner is not None:
            self._next["scanner"] = 0.0
        self._echoes = sorted(config.false_echoes, key=lambda e: e.t_s)
        self._echo_used = [False] * len(self._echoes)
        self._queue: deque[RangeFrame] = deque()
        self.latest: dict[str, RangeFrame] = {}
        self.frames = 0
        self.lost = 0

    def update(self, t_s: float, pos_ned_m: Sequence[float], yaw_rad: float,
               obstacles: Iterable[Any]) -> list[RangeFrame]:
        """Sample the sensors due at t_s [s]; the frames released now (after latency)."""
        obstacles = tuple(obstacles)
        for name, t_next in list(self._next.items()):
            if t_s < t_next - 1e-9:
                continue
            rate = (self.config.rangefinder.rate_hz if name == "rangefinder"  # type: ignore[union-attr]
                    else self.config.scanner.rate_hz)  # type: ignore[union-attr]
            period = 1.0 / rate
            nxt = t_next + period
            self._next[name] = nxt if nxt > t_s else t_s + period
            if any(d.covers(name, t_s) for d in self.config.dropouts):
                continue
            if self.config.frame_loss > 0.0 and self._rng["loss"].random() < self.config.frame_loss:
                self.lost += 1
                continue
            self._queue.append(self._measure(name, t_s, pos_ned_m, yaw_rad, obstacles))
        out = []
        while self._queue and self._queue[0].t_s + self.config.latency_s <= t_s + 1e-9:
            f = self._queue.popleft()
            self.latest[f.sensor] = f
            self.frames += 1
            out.append(f)
        return out

    def _measure(self, name: str, t_s: float, pos: Sequence[float], yaw: float,
                 obstacles: tuple) -> RangeFrame:
        rng = self._rng[name]
        if name == "rangefinder":
            rf = self.config.rangefinder
            assert rf is not None
            angles = (math.radians(rf.yaw_deg),)
            lo, hi, noise, fov = rf.min_m, rf.max_m, rf.noise_m, math.radians(rf.fov_deg)
        else:
            sc = self.config.scanner
            assert sc is not None
            inc = sc.increment_deg
            angles = tuple(math.radians(sc.angle_offset_deg + i * inc) for i in range(sc.sectors))
            lo, hi, noise, fov = sc.min_m, sc.max_m, sc.noise_m, math.radians(inc)
        dist = []
        for a in angles:
            d = cast(pos, yaw + a, obstacles, hi)
            if math.isfinite(d) and noise > 0.0:
                d = max(d + rng.gauss(0.0, noise), 0.0)
            dist.append(d if d <= hi else math.inf)
        for k, echo in enumerate(self._echoes):
            if echo.sensor != name or self._echo_used[k] or echo.t_s > t_s + 1e-9:
                continue
            self._echo_used[k] = True
            if name == "rangefinder":
                i = 0
            else:
                sc = self.config.scanner
                assert sc is not None
                i = _bin_of(echo.bearing_deg, sc.angle_offset_deg, sc.increment_deg, sc.sectors)
            dist[i] = min(dist[i], echo.distance_m)
        return RangeFrame(name, t_s, angles, tuple(dist), lo, hi, fov)


# -- MAVLink field values (PX4's semantics, module docstring) ---------------------------------


def _cm(x_m: float) -> int:
    return max(0, min(int(round(x_m * 100.0)), UINT16_MAX - 1))


def obstacle_distance_fields(frame: RangeFrame, time_usec: int, angle_offset_deg: float = 0.0
                             ) -> dict[str, Any]:
    """OBSTACLE_DISTANCE field values for a scanner frame (keyword arguments of pymavlink's
    ``obstacle_distance_encode``)."""
    n = len(frame.distances_m)
    if n > BINS:
        raise ValueError(f"OBSTACLE_DISTANCE holds {BINS} bins, the frame has {n}")
    max_cm = _cm(frame.max_m)
    dist = [max_cm + 1 if not math.isfinite(d) else min(_cm(d), max_cm)
            for d in frame.distances_m]
    dist += [UINT16_MAX] * (BINS - n)
    inc = 360.0 / n
    return {
        "time_usec": int(time_usec),
        "sensor_type": MAV_DISTANCE_SENSOR_LASER,
        "distances": dist,
        "increment": max(1, min(int(round(inc)), UINT8_MAX)),
        "min_distance": _cm(frame.min_m),
        "max_distance": max_cm,
        "increment_f": float(inc),
        "angle_offset": float(angle_offset_deg),
        "frame": MAV_FRAME_BODY_FRD,
    }


def sensor_orientation(yaw_deg: float) -> int:
    """MAV_SENSOR_ORIENTATION of a beam at yaw_deg clockwise from the nose (multiples of 45:
    ROTATION_NONE = 0, YAW_45 = 1, ..., YAW_315 = 7)."""
    k = round((yaw_deg % 360.0) / 45.0) % 8
    if abs((yaw_deg % 360.0) - 45.0 * k) > 1e-6 and k != 0:
        raise ValueError(f"yaw {yaw_deg} deg is not a multiple of 45")
    return MAV_SENSOR_ROTATION_NONE + k


def distance_sensor_fields(frame: RangeFrame, time_boot_ms: int, sensor_id: int = 0,
                           vertical_fov_rad: float | None = None) -> dict[str, Any]:
    """DISTANCE_SENSOR field values for a rangefinder frame (keyword arguments of pymavlink's
    ``distance_sensor_encode``)."""
    d = frame.distances_m[0]
    max_cm = _cm(frame.max_m)
    hit = math.isfinite(d)
    return {
        "time_boot_ms": int(time_boot_ms) & 0xFFFFFFFF,
        "min_distance": _cm(frame.min_m),
        "max_distance": max_cm,
        "current_distance": min(_cm(d), max_cm) if hit else max_cm + 1,
        "type": MAV_DISTANCE_SENSOR_LASER,
        "id": int(sensor_id),
        "orientation": sensor_orientation(math.degrees(frame.angles_body_rad[0])),
        "covariance": UINT8_MAX,
        "horizontal_fov": float(frame.fov_rad),
        "vertical_fov": float(frame.fov_rad if vertical_fov_rad is None else vertical_fov_rad),
        "quaternion": [0.0, 0.0, 0.0, 0.0],
        "signal_quality": 100 if hit else 0,
    }
