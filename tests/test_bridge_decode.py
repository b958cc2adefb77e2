"""Setpoint decoding in the MAVLink endpoint (in-process, no traffic): type masks and frames
become the Setpoint kind PX4 would fly, body frames rotate by the heading, and unusable
values are refused and counted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contract.setpoints import (
    AttitudeSetpoint,
    PositionSetpoint,
    RateSetpoint,
    ThrustMomentSetpoint,
    VelocitySetpoint,
)
from sim_bridge.mavlink import (
    BridgeConfig,
    BridgeConfigError,
    MavlinkBridge,
    body_yaw_to_ned,
    full_scale_moments_nm,
    mavlink,
    parse_serial,
)

NAN = math.nan


@pytest.fixture(scope="module")
def bridge():
    b = MavlinkBridge(BridgeConfig(api_port=9, gcs_enabled=False))
    yield b
    b.close()


def _feed(bridge: MavlinkBridge, msg):
    link = bridge.links[0]
    sender = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    for m in link.parse(msg.pack(sender)):
        bridge._handle(link, m, now=1.0)
    return bridge.autopilot.last_offboard_setpoint


def _local(frame: int, mask: int, pos=(0, 0, 0), vel=(0, 0, 0), acc=(0, 0, 0), yaw=0.0,
           yaw_rate=0.0):
    return mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, mask, *pos, *vel, *acc, yaw, yaw_rate)


def test_mavsdk_velocity_ned_mask_2503(bridge):
    sp = _feed(bridge, _local(mavlink.MAV_FRAME_LOCAL_NED, 2503, vel=(1.0, -2.0, 0.5), yaw=0.7))
    assert isinstance(sp, VelocitySetpoint)
    assert sp.vel_ned_m_s == pytest.approx((1.0, -2.0, 0.5))
    assert sp.yaw_rad == pytest.approx(0.7) and sp.yaw_rate_rad_s is None


def test_mavsdk_velocity_body_mask_1479_rotates_by_heading(bridge):
    yaw = float(np.arctan2(*reversed(_heading_vector(bridge))))
    sp = _feed(bridge, _local(mavlink.MAV_FRAME_BODY_NED, 1479, vel=(1.0, 0.0, -0.3),
                              yaw_rate=0.2))
    assert isinstance(sp, VelocitySetpoint)
    expect = (math.cos(yaw), math.sin(yaw), -0.3)
    assert sp.vel_ned_m_s == pytest.approx(expect, abs=1e-6)
    assert sp.yaw_rad is None and sp.yaw_rate_rad_s == pytest.approx(0.2)


def test_body_frame_rotation_is_by_heading_only():
    east = body_yaw_to_ned((1.0, 0.0, 0.5), math.pi / 2)
    assert east == pytest.approx((0.0, 1.0, 0.5), abs=1e-12)
    right_when_south = body_yaw_to_ned((0.0, 1.0, 0.0), math.pi)
    assert right_when_south == pytest.approx((0.0, -1.0, 0.0), abs=1e-12)


def _heading_vector(bridge):
    q = bridge.core.estimate.q_wxyz
    w, x, y, z = q
    return (1 - 2 * (y * y + z * z), 2 * (w * z + x * y))


@pytest.mark.parametrize("mask, has_vel, has_acc", [(3576, False, False), (3520, True, False),
                                                    (3072, True, True)])
def test_position_with_optional_feed_forward(bridge, mask, has_vel, has_acc):
    sp = _feed(bridge, _local(mavlink.MAV_FRAME_LOCAL_NED, mask, pos=(3, 4, -5), vel=(1, 0, 0),
                              acc=(0, 0.5, 0), yaw=1.0))
    assert isinstance(sp, PositionSetpoint)
    assert sp.pos_ned_m == pytest.approx((3, 4, -5))
    assert (sp.vel_ned_m_s is not None) == has_vel
    assert (sp.acc_ned_m_s2 is not None) == has_acc


def test_attitude_rate_and_attitude_and_thrust_torque(bridge):
    rate = mavlink.MAVLink_set_attitude_target_message(0, 1, 1, 128, (1, 0, 0, 0), 0.1, -0.2,
                                                       0.3, 0.55)
    sp = _feed(bridge, rate)
    assert isinstance(sp, RateSetpoint)
    assert sp.rates_frd_rad_s == pytest.approx((0.1, -0.2, 0.3))
    assert sp.thrust_norm == pytest.approx(0.55)
    q = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)
    sp = _feed(bridge, mavlink.MAVLink_set_attitude_target_message(0, 1, 1, 7, q, 0, 0, 0, 0.6))
    assert isinstance(sp, AttitudeSetpoint) and sp.q_wxyz == pytest.approx(q)
    act = mavlink.MAVLink_set_actuator_control_target_message(
        0, 0, 1, 1, [0.5, -0.25, 0.1, 0.6, 0, 0, 0, 0])
    sp = _feed(bridge, act)
    assert isinstance(sp, ThrustMomentSetpoint)
    spec = bridge.core.spec
    full = full_scale_moments_nm(spec)
    assert sp.thrust_n == pytest.approx(0.6 * spec.max_total_thrust_n)
    assert sp.moment_frd_nm == pytest.approx((0.5 * full[0], -0.25 * full[1], 0.1 * full[2]))


def test_unusable_setpoints_are_refused_and_counted(bridge):
    before = bridge.autopilot.last_offboard_setpoint
    stats = bridge.links[0].stats
    n = stats.bad_setpoints
    _feed(bridge, _local(mavlink.MAV_FRAME_LOCAL_NED, 2503, vel=(NAN, 0, 0)))
    _feed(bridge, _local(mavlink.MAV_FRAME_GLOBAL, 2503))
    _feed(bridge, _local(mavlink.MAV_FRAME_LOCAL_NED, 0b110000111111))  # nothing set
    _feed(bridge, mavlink.MAVLink_set_attitude_target_message(0, 1, 1, 7, (0, 0, 0, 0), 0, 0,
                                                              0, 0.5))
    _feed(bridge, mavlink.MAVLink_set_position_target_global_int_message(
        0, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 3576, 1_000_000_000, 0, 3.0,
        0, 0, 0, 0, 0, 0, 0, 0))
    assert stats.bad_setpoints == n + 5
    assert bridge.autopilot.last_offboard_setpoint is before
    assert stats.handler_errors == 0


def test_wrong_target_is_counted_not_handled(bridge):
    stats = bridge.links[0].stats
    n = stats.wrong_target
    before = bridge.autopilot.last_offboard_setpoint
    msg = mavlink.MAVLink_set_position_target_local_ned_message(
        0, 2, 1, mavlink.MAV_FRAME_LOCAL_NED, 2503, 0, 0, 0, 9, 9, 9, 0, 0, 0, 0, 0)
    _feed(bridge, msg)
    assert stats.wrong_target == n + 1
    assert bridge.autopilot.last_offboard_setpoint is before


@pytest.mark.parametrize(
    "kwargs, fragment",
    [({"speed": 0.0}, "--speed"), ({"instance": -1}, "--instance"),
     ({"api_port": 70000}, "--api-port"), ({"serial": "/dev/ttyUSB0"}, "DEV:BAUD"),
     ({"serial": "/dev/ttyUSB0:fast"}, "baud must be an integer")],
)
def test_config_errors_name_the_option(kwargs, fragment):
    with pytest.raises(BridgeConfigError, match=fragment):
        BridgeConfig(**kwargs)


def test_instance_offsets_ports_and_sysid():
    c = BridgeConfig(instance=3)
    assert c.sysid == 4 and c.api_address == ("127.0.0.1", 14543)
    assert c.gcs_address == ("127.0.0.1", 14553)
    assert parse_serial("/dev/pts/3:921600") == ("/dev/pts/3", 921600)
