"""Range readings as the ground station gets them (pure): ``RangeScan`` from the MAVLink
fields of OBSTACLE_DISTANCE and DISTANCE_SENSOR, with PX4's semantics.

Decoding (common.xml; PX4 ObstacleDistance.msg and src/lib/collision_prevention):

* OBSTACLE_DISTANCE: bin i at ``angle_offset + i x increment`` deg clockwise (increment_f
  when non-zero, else the uint8 increment), from the nose in MAV_FRAME_BODY_FRD, from north
  in MAV_FRAME_GLOBAL / LOCAL_NED; a value above max_distance (max_distance + 1) is "no
  obstacle within range" (inf), UINT16_MAX is "unknown / not used" (dropped), anything else
  a return [cm];
* DISTANCE_SENSOR: one beam along its orientation (MAV_SENSOR_ROTATION_NONE..YAW_315 =
  0..7: k x 45 deg clockwise; upward / downward beams are not for obstacles and give None);
  current_distance above max_distance is "nothing within range", below min_distance or with
  signal_quality 1 ("invalid") dropped, as PX4 discards readings below the minimum.

Every scan is stamped with the vehicle's pose when it was received (the GCS pairs a reading
with its latest attitude and position, as PX4 pairs it with vehicle_attitude): bearings are
then known in NED. Distances [m], angles [rad], times [s] on the vehicle clock.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

UINT16_MAX = 65535
MAV_FRAME_GLOBAL = 0
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_FRD = 12


@dataclass(frozen=True)
class RangeScan:
    """One reading of one range sensor, stamped with the vehicle's pose at receipt.

    source: "scanner" | "rangefinder" (or a sensor id); t_s: receipt time [s, vehicle
    clock]; bearings_rad: per return, the bearing from NORTH clockwise [rad] (the body
    angles already turned by the heading at receipt); distances_m: per return [m], inf =
    nothing within max_m; pos_ned_m / speed_m_s: the vehicle's estimate at receipt.
    """

    source: str
    t_s: float
    bearings_rad: tuple[float, ...]
    distances_m: tuple[float, ...]
    min_m: float
    max_m: float
    pos_ned_m: tuple[float, float, float]
    speed_m_s: float = 0.0

    def hits_ne_m(self) -> list[tuple[float, float]]:
        """The (north, east) [m] of every finite return, from the pose at receipt."""
        n0, e0 = self.pos_ned_m[0], self.pos_ned_m[1]
        return [(n0 + d * math.cos(b), e0 + d * math.sin(b))
                for b, d in zip(self.bearings_rad, self.distances_m, strict=True)
                if math.isfinite(d)]


def _f(fields: Mapping[str, Any], key: str, default: Any = 0) -> Any:
    v = fields.get(key, default)
    return default if v is None else v


def scan_from_obstacle_distance(fields: Mapping[str, Any], t_s: float, yaw_rad: float,
                                pos_ned_m: Sequence[float], speed_m_s: float = 0.0,
                                source: str = "scanner") -> RangeScan | None:
    """A RangeScan from OBSTACLE_DISTANCE field values (None when it carries no bins)."""
    inc = float(_f(fields, "increment_f", 0.0)) or float(_f(fields, "increment", 0))
    if not inc > 0.0:
        return None
    frame = int(_f(fields, "frame", MAV_FRAME_GLOBAL))
    if frame not in (MAV_FRAME_GLOBAL, MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_FRD):
        return None
    turn = yaw_rad if frame == MAV_FRAME_BODY_FRD else 0.0
    offset = math.radians(float(_f(fields, "angle_offset", 0.0)))
    max_cm = int(_f(fields, "max_distance", 0))
    bearings, dist = [], []
    for i, raw in enumerate(list(_f(fields, "distances", []))[: max(1, round(360.0 / inc))]):
        v = int(raw)
        if v == UINT16_MAX:
            continue
        bearings.append(turn + offset + math.radians(i * inc))
        dist.append(math.inf if v > max_cm else v / 100.0)
    p = (float(pos_ned_m[0]), float(pos_ned_m[1]), float(pos_ned_m[2]))
    return RangeScan(source, float(t_s), tuple(bearings), tuple(dist),
                     int(_f(fields, "min_distance", 0)) / 100.0, max_cm / 100.0, p,
                     float(speed_m_s))


def scan_from_distance_sensor(fields: Mapping[str, Any], t_s: float, yaw_rad: float,
                              pos_ned_m: Sequence[float], speed_m_s: float = 0.0
                              ) -> RangeScan | None:
    """A one-beam RangeScan from DISTANCE_SENSOR field values (None for a beam that is not
    horizontal, i.e. not MAV_SENSOR_ROTATION_NONE..YAW_315)."""
    orientation = int(_f(fields, "orientation", 0))
    if not 0 <= orientation <= 7:
        return None
    cur = int(_f(fields, "current_distance", 0))
    lo, hi = int(_f(fields, "min_distance", 0)), int(_f(fields, "max_distance", 0))
    if cur < lo or int(_f(fields, "signal_quality", 0)) == 1:
        bearings: tuple[float, ...] = ()
        dist: tuple[float, ...] = ()
    else:
        bearings = (yaw_rad + math.radians(45.0 * orientation),)
        dist = (math.inf if cur > hi else cur / 100.0,)
    p = (float(pos_ned_m[0]), float(pos_ned_m[1]), float(pos_ned_m[2]))
    return RangeScan(f"rangefinder{int(_f(fields, 'id', 0))}", float(t_s), bearings, dist,
                     lo / 100.0, hi / 100.0, p, float(speed_m_s))
