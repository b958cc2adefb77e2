"""Range sensors on the simulated airframe: ray-casting, noise/limits/rates/dropouts/false
echoes from the world file, moving obstacles, and the MAVLink fields as PX4 defines them
(checked by packing and decoding through pymavlink's common dialect)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from sim_bridge.moving_obstacles import MovingContact
from sim_bridge.sensors.config import ScannerConfig, SensorsConfig
from sim_bridge.sensors.raycast import cast
from sim_bridge.sensors.rig import (
    UINT16_MAX,
    RangeFrame,
    RangeRig,
    distance_sensor_fields,
    obstacle_distance_fields,
)
from sim_bridge.world import Box, Cylinder, WorldError, load_world

WALL = Box((-5.0, 1.5, -3.0), (20.0, 1.7, 0.0), "wall")
POST = Cylinder((6.0, 0.0), 0.25, 3.0, "post")


def _roundtrip(msg):
    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    buf = msg.pack(m)
    return m.parse_char(buf)


def test_rays_hit_cylinders_and_boxes_at_the_exact_distance():
    assert cast((0, 0, -1), 0.0, [POST]) == pytest.approx(5.75)
    assert cast((0, 0, -1), math.pi / 2, [WALL]) == pytest.approx(1.5)
    # 30 deg right of north: the wall at east 1.5 m is 1.5 / sin(30 deg) = 3 m away
    assert cast((0, 0, -1), math.radians(30), [WALL]) == pytest.approx(3.0)
    assert cast((0, 0, -1), math.pi, [POST, WALL]) == math.inf
    assert cast((0, 0, -4), 0.0, [POST]) == math.inf  # above the post
    assert cast((6.0, 0.1, -1), 1.0, [POST]) == 0.0  # inside
    assert cast((0, 0, -1), 0.0, [POST], max_m=5.0) == math.inf  # beyond range


def test_obstacle_distance_fields_follow_px4_semantics():
    sc = ScannerConfig(sectors=72, min_m=0.2, max_m=10.0, rate_hz=10.0, noise_m=0.0)
    rig = RangeRig(SensorsConfig(scanner=sc))
    (frame,) = rig.update(0.0, (0.0, 0.0, -1.0), 0.0, [POST, WALL])
    f = obstacle_distance_fields(frame, 123_000)
    msg = _roundtrip(mav.MAVLink_obstacle_distance_message(**f))
    assert msg.get_type() == "OBSTACLE_DISTANCE"
    assert msg.frame == mav.MAV_FRAME_BODY_FRD == 12
    assert msg.increment_f == pytest.approx(5.0) and msg.increment == 5
    assert msg.angle_offset == 0.0
    assert (msg.min_distance, msg.max_distance) == (20, 1000)
    assert msg.sensor_type == mav.MAV_DISTANCE_SENSOR_LASER
    d = list(msg.distances)
    assert len(d) == 72
    assert d[0] == 575  # the post straight ahead (bin 0 = the nose), cm
    assert d[18] == 150  # the wall at 90 deg clockwise (east, vehicle facing north)
    assert d[36] == 1001  # nothing behind within 10 m: max_distance + 1
    # a 36-sector scanner fills only half the array: the rest is UINT16_MAX (not used)
    rig36 = RangeRig(SensorsConfig(scanner=ScannerConfig(sectors=36, noise_m=0.0)))
    (f36,) = rig36.update(0.0, (0.0, 0.0, -1.0), 0.0, [POST])
    m36 = _roundtrip(mav.MAVLink_obstacle_distance_message(**obstacle_distance_fields(f36, 0)))
    assert m36.increment_f == pytest.approx(10.0)
    assert list(m36.distances[36:]) == [UINT16_MAX] * 36


def test_scanner_bins_turn_with_the_vehicle_body_frame():
    rig = RangeRig(SensorsConfig(scanner=ScannerConfig(noise_m=0.0)))
    # facing east (yaw +90 deg): the post (north) is at 270 deg body = bin 54
    (frame,) = rig.update(0.0, (0.0, 0.0, -1.0), math.pi / 2, [POST])
    assert frame.distances_m[54] == pytest.approx(5.75)
    assert math.isinf(frame.distances_m[0])


def test_distance_sensor_fields_follow_px4_semantics():
    hit = RangeFrame("rangefinder", 1.5, (0.0,), (3.456,), 0.2, 12.0, math.radians(3.0))
    msg = _roundtrip(mav.MAVLink_distance_sensor_message(**distance_sensor_fields(hit, 1500)))
    assert msg.get_type() == "DISTANCE_SENSOR"
    assert (msg.min_distance, msg.max_distance, msg.current_distance) == (20, 1200, 346)
    assert msg.orientation == mav.MAV_SENSOR_ROTATION_NONE
    assert msg.type == mav.MAV_DISTANCE_SENSOR_LASER
    assert msg.covariance == 255 and msg.signal_quality == 100
    assert msg.horizontal_fov == pytest.approx(math.radians(3.0), rel=1e-6)
    miss = RangeFrame("rangefinder", 1.5, (0.0,), (math.inf,), 0.2, 12.0)
    m2 = _roundtrip(mav.MAVLink_distance_sensor_message(**distance_sensor_fields(miss, 0)))
    assert m2.current_distance == 1201 and m2.signal_quality == 0
    back = RangeFrame("rangefinder", 0.0, (math.pi,), (1.0,), 0.2, 12.0)
    assert distance_sensor_fields(back, 0)["orientation"] == mav.MAV_SENSOR_ROTATION_YAW_180


WORLD = {
    "collision_policy": "stop",
    "obstacles": [
        {"type": "moving", "name": "walker", "shape": "cylinder", "radius_m": 0.3,
         "height_m": 1.8, "path": [{"t_s": 10.0, "ne_m": [5.0, -3.0]},
                                   {"t_s": 16.0, "ne_m": [5.0, 3.0]}]},
        {"type": "moving", "name": "forklift", "shape": "box", "size_m": [1.0, 2.0, 2.0],
         "path": [{"t_s": 0.0, "ne_m": [10.0, 0.0]}], "present": {"t_start_s": 5.0,
                                                                  "t_end_s": 25.0}},
    ],
    "sensors": {
        "rangefinder": {"max_m": 12.0, "rate_hz": 20.0, "noise_m": 0.0},
        "scanner": {"sectors": 72, "max_m": 10.0, "rate_hz": 10.0, "noise_m": 0.05},
        "dropouts": [{"sensor": "scanner", "t_start_s": 2.0, "t_end_s": 3.0}],
        "false_echoes": [{"sensor": "scanner", "t_s": 1.0, "bearing_deg": 2.0,
                          "distance_m": 0.8}],
    },
}


def test_world_file_moving_obstacles_follow_their_schedule():
    w = load_world(WORLD)
    walker, fork = w.moving_obstacles
    assert walker.position_ne_m(0.0) == (5.0, -3.0)
    assert walker.position_ne_m(13.0) == pytest.approx((5.0, 0.0))
    assert walker.position_ne_m(99.0) == (5.0, 3.0)
    assert fork.at(4.9) is None and fork.at(24.9) is not None and fork.at(25.0) is None
    names = [o.name for o in w.obstacles_at(13.0)]
    assert names == ["walker", "forklift"]
    assert w.obstacles == ()  # the static ones only: SimCore's own check
    contact = MovingContact(w.moving_obstacles, 0.24, "stop")
    assert contact.check(13.0, (5.0, 0.4, -1.0)) == ["walker"]  # 0.1 m from its surface
    assert contact.check(13.1, (5.0, 0.4, -1.0)) == []  # the same episode
    assert contact.count == 1


def test_rates_dropouts_and_false_echo_come_from_the_world_file():
    w = load_world(WORLD)
    rig = RangeRig(w.sensors, seed=3)
    counts = {"rangefinder": 0, "scanner": 0}
    echo_frames = []
    t = 0.0
    while t < 4.0 - 1e-9:
        for f in rig.update(t, (0.0, 0.0, -1.0), 0.0, w.obstacles_at(t)):
            counts[f.sensor] += 1
            if f.sensor == "scanner" and f.distances_m[0] < 1.0:
                echo_frames.append(f.t_s)
            assert not (f.sensor == "scanner" and 2.0 <= f.t_s < 3.0)  # dropout
        t = round(t + 0.0025, 6)
    assert counts["rangefinder"] == 80  # 20 Hz for 4 s
    assert counts["scanner"] == 30  # 10 Hz for 4 s less the 1 s dropout
    assert echo_frames == [1.0]  # one frame, in the bin containing 2 deg (bin 0)


def test_world_file_errors_name_the_location():
    bad = {"sensors": {"scanner": {"sectors": 100}}}
    with pytest.raises(WorldError, match=r"sensors\.scanner\.sectors"):
        load_world(bad)
    bad = {"obstacles": [{"type": "moving", "shape": "cylinder", "radius_m": 0.3,
                          "height_m": 1.0, "path": [{"t_s": 2, "ne_m": [0, 0]},
                                                    {"t_s": 1, "ne_m": [1, 0]}]}]}
    with pytest.raises(WorldError, match=r"obstacles\[0\]\.path\[1\]\.t_s"):
        load_world(bad)
    with pytest.raises(WorldError, match=r"sensors\.rangefinder\.yaw_deg"):
        load_world({"sensors": {"rangefinder": {"yaw_deg": 10}}})
