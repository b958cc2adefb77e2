"""The range-sensor streams: DISTANCE_SENSOR and OBSTACLE_DISTANCE, as PX4 sends them.

PX4 mavlink_main.cpp (configure_streams_to_default) streams DISTANCE_SENSOR at 0.5 Hz and
OBSTACLE_DISTANCE at 1 Hz on a "Normal" (ground-station) link and both at 10 Hz on an
"Onboard" (offboard API) link; a stream sends only when its sensor has a new sample (PX4's
stream ``send()`` returns false without a uORB update), so a sensor in a dropout sends
nothing and the receiver sees its data go stale. The field semantics are those of
``sim_bridge.sensors.rig`` (common.xml, PX4 ObstacleDistance.msg).

``RangeStreams.build(name)`` first brings the world's sensor suite up to the core's time
(the sensors are sampled from the true state outside the core, at their own rates, and the
moving-obstacle contact check runs with them), then returns the newest frame as a pymavlink
message, or None when there is nothing new for that link's stream.
"""

from __future__ import annotations

from typing import Any

from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.sensors.rig import distance_sensor_fields, obstacle_distance_fields
from sim_bridge.sensors.suite import SensorSuite

RANGE_NORMAL_RATES_HZ: dict[str, float] = {"DISTANCE_SENSOR": 0.5, "OBSTACLE_DISTANCE": 1.0}
RANGE_ONBOARD_RATES_HZ: dict[str, float] = {"DISTANCE_SENSOR": 10.0, "OBSTACLE_DISTANCE": 10.0}
RANGE_STREAMS = frozenset(RANGE_NORMAL_RATES_HZ)
_SENSOR_OF = {"DISTANCE_SENSOR": "rangefinder", "OBSTACLE_DISTANCE": "scanner"}


class RangeStreams:
    """Builds the range messages for one vehicle (see the module docstring)."""

    def __init__(self, core: Any, suite: SensorSuite | None = None):
        self.core = core
        if suite is None:
            spec = getattr(core, "spec", None)
            suite = SensorSuite(getattr(core, "world", None), float(getattr(spec, "radius_m", 0.0)),
                                int(getattr(core, "seed", 0)))
        self.suite = suite
        self._sent: dict[tuple[int, str], float] = {}
        self._link_ids: dict[int, int] = {}

    def update(self) -> None:
        """Bring the sensors (and the moving-obstacle contact check) to the core's time."""
        if self.suite.active:
            self.suite.update(self.core)

    def advertised(self, name: str) -> bool:
        """Whether ``name``'s sensor has published a frame (PX4: its uORB topic exists)."""
        return _SENSOR_OF[name] in self.suite.latest

    def build(self, name: str, link: Any = None) -> Any:
        """The newest ``name`` message not yet sent on ``link``, or None."""
        self.update()
        frame = self.suite.latest.get(_SENSOR_OF[name])
        if frame is None:
            return None
        key = (id(link), name)
        if self._sent.get(key) == frame.t_s:
            return None
        self._sent[key] = frame.t_s
        if name == "DISTANCE_SENSOR":
            f = distance_sensor_fields(frame, int(frame.t_s * 1000.0))
            return mavlink.MAVLink_distance_sensor_message(**f)
        cfg = self.suite.rig.config.scanner if self.suite.rig is not None else None
        offset = cfg.angle_offset_deg if cfg is not None else 0.0
        f = obstacle_distance_fields(frame, int(frame.t_s * 1e6), offset)
        return mavlink.MAVLink_obstacle_distance_message(**f)
