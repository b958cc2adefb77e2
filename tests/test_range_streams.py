"""The range streams of the MAVLink endpoint: DISTANCE_SENSOR and OBSTACLE_DISTANCE at PX4's
profile rates, sent only when the sensor has a new frame, built from the world's sensors on
a real SimCore (no sockets)."""

from __future__ import annotations

from sim_bridge.core import SimCore
from sim_bridge.mavlink.range_streams import RangeStreams
from sim_bridge.mavlink.streams import NORMAL_RATES_HZ, ONBOARD_RATES_HZ, STREAM_IDS
from sim_bridge.world import load_world

WORLD = {
    "obstacles": [{"type": "cylinder", "center_ne_m": [4.0, 0.0], "radius_m": 0.5,
                   "height_m": 3.0}],
    "sensors": {"rangefinder": {"noise_m": 0.0}, "scanner": {"noise_m": 0.0},
                "dropouts": [{"sensor": "all", "t_start_s": 0.5, "t_end_s": 1.0}]},
}


def test_px4_profile_rates():
    # PX4 mavlink_main.cpp configure_streams_to_default: Normal 0.5 / 1 Hz, Onboard 10 / 10 Hz
    assert NORMAL_RATES_HZ["DISTANCE_SENSOR"] == 0.5
    assert NORMAL_RATES_HZ["OBSTACLE_DISTANCE"] == 1.0
    assert ONBOARD_RATES_HZ["DISTANCE_SENSOR"] == 10.0
    assert ONBOARD_RATES_HZ["OBSTACLE_DISTANCE"] == 10.0
    assert STREAM_IDS["OBSTACLE_DISTANCE"] == 330 and STREAM_IDS["DISTANCE_SENSOR"] == 132


def test_streams_send_each_new_frame_once_and_nothing_in_a_dropout():
    core = SimCore("custom_hexa", world=load_world(WORLD))
    rs = RangeStreams(core)
    od = rs.build("OBSTACLE_DISTANCE", "api")
    ds = rs.build("DISTANCE_SENSOR", "api")
    assert od.frame == 12 and od.distances[0] == 350  # 4 m - 0.5 m radius, from the origin
    assert ds.current_distance == 350 and ds.orientation == 0
    assert rs.build("OBSTACLE_DISTANCE", "api") is None  # nothing new yet
    assert rs.build("OBSTACLE_DISTANCE", "gcs") is not None  # another link's stream
    sent = {"od": 0, "ds": 0}
    for _ in range(100):  # 1 s in 10 ms steps
        core.step(4)
        sent["od"] += rs.build("OBSTACLE_DISTANCE", "api") is not None
        sent["ds"] += rs.build("DISTANCE_SENSOR", "api") is not None
    # 10 Hz scanner, 20 Hz rangefinder over (0, 1] s with [0.5, 1.0) silent
    assert sent == {"od": 5, "ds": 10}


def test_no_sensors_no_messages():
    core = SimCore("custom_hexa")
    rs = RangeStreams(core)
    assert rs.build("OBSTACLE_DISTANCE", "api") is None
    assert rs.build("DISTANCE_SENSOR", "api") is None
