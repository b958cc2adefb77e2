"""The bridge's MAVLink protocol seen from a raw pymavlink peer: identity, commands and acks,
message intervals, parameters (INT32 bytewise), missions with a lost request, estimator faults
in telemetry, and 10,000 fuzzed frames."""

from __future__ import annotations

import json
import random
import struct
import time

import pytest
from bridge_fixtures import MavPeer, running_bridge

from airframe.params import float_bits_to_int32, int32_to_float_bits, load_vehicle_params
from contract.modes import FlightMode
from sim_bridge.mavlink import PX4_SITL_HOME, mavlink

pytestmark = pytest.mark.mavlink
PARAMS = load_vehicle_params("custom_hexa")


@pytest.fixture
def bridge_and_gcs():
    with running_bridge() as bridge:
        peer = MavPeer(bridge.gcs_port)
        try:
            assert peer.wait_for("HEARTBEAT", 5) is not None, bridge.log_text()
            yield bridge, peer
        finally:
            peer.close()


def test_identity_heartbeat_and_autopilot_version(bridge_and_gcs):
    bridge, peer = bridge_and_gcs
    raw, _ = peer.sock.recvfrom(65535)
    assert raw[0] == 0xFD, "MAVLink 2 framing"
    hb = peer.wait_for("HEARTBEAT", 3)
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == mavlink.MAV_TYPE_HEXAROTOR and hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == FlightMode.HOLD.custom_mode == 50593792
    assert hb.system_status == mavlink.MAV_STATE_STANDBY
    ack = peer.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (250, 190)
    ver = peer.wait_for("AUTOPILOT_VERSION", 3, since=peer.last_sent_t)
    assert ver.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert ver.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    ack = peer.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    origin = peer.wait_for("GPS_GLOBAL_ORIGIN", 2, since=peer.last_sent_t)
    assert (origin.latitude, origin.longitude) == (473977420, 85455940)
    home = peer.wait_for("HOME_POSITION", 3)
    assert (home.latitude, home.longitude, home.altitude) == (473977420, 85455940, 488000)


def test_commands_acked_unknown_unsupported_wrong_target_ignored_modes(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    ack = peer.command(31337)
    assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED
    ack = peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, target_system=7, timeout_s=1.0)
    assert ack.result == mavlink.MAV_RESULT_FAILED, "PX4 ACKs another system's command FAILED"
    # disarmed, PX4 accepts any mode (UserModeIntention.cpp); arming checks what it needs:
    # Position without manual control input is refused at arming, with a reason
    ack = peer.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 3, 0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert peer.wait_for("HEARTBEAT", 2, lambda m: m.custom_mode == FlightMode.POSCTL.custom_mode)
    ack = peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mavlink.MAV_RESULT_DENIED
    text = peer.wait_for("STATUSTEXT", 3, since=peer.last_sent_t)
    assert "Arming denied" in text.text and "manual control" in text.text
    # offboard while disarmed is accepted too; arming in it needs a setpoint newer than
    # COM_OF_LOSS_T (offboardCheck.cpp): one setpoint is enough
    ack = peer.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == (
        mavlink.MAV_RESULT_DENIED)
    hb = peer.wait_for("HEARTBEAT", 2, lambda m: m.custom_mode == FlightMode.OFFBOARD.custom_mode)
    assert hb is not None
    # the setpoint and ARM in one datagram: no stall of this process can age the setpoint
    # past COM_OF_LOSS_T between them
    peer.send_together(
        mavlink.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 2503, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    ack = peer.wait_for("COMMAND_ACK", 3,
                        lambda m: m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                        since=peer.last_sent_t)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    hb, t_end = None, time.monotonic() + 2.5
    while hb is None and time.monotonic() < t_end:  # keep the setpoint fresh meanwhile
        peer.send(mavlink.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 2503, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
        hb = next((m for m in peer.recv(0.1) if m.get_type() == "HEARTBEAT"
                   and m.custom_mode == FlightMode.OFFBOARD.custom_mode and m.base_mode & 128),
                  None)
    assert hb is not None and hb.base_mode == 145, hb  # PX4 HEARTBEAT.hpp: armed|stab|custom
    assert peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == 0
    # the setpoint is now older than COM_OF_LOSS_T (0.5 s): arming in offboard is refused
    time.sleep(0.6)
    ack = peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mavlink.MAV_RESULT_DENIED
    # DO_SET_MODE without CUSTOM_MODE_ENABLED: PX4 maps the plain flags (AUTO -> Mission)
    ack = peer.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_AUTO_ENABLED)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert peer.wait_for("HEARTBEAT", 2, lambda m: m.custom_mode == FlightMode.MISSION.custom_mode)


def test_message_interval_stop_restore_and_get(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    att = mavlink.MAVLINK_MSG_ID_ATTITUDE
    ack = peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    peer.recv(0.2)
    assert peer.wait_for("ATTITUDE", 1.0) is None, "ATTITUDE still streamed after -1"
    assert peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, 0).result == 0
    assert peer.wait_for("ATTITUDE", 1.0) is not None
    peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ODOMETRY, 20000)
    assert peer.command(mavlink.MAV_CMD_GET_MESSAGE_INTERVAL,
                        mavlink.MAVLINK_MSG_ID_ODOMETRY).result == 0
    iv = peer.wait_for("MESSAGE_INTERVAL", 2,
                       lambda m: m.message_id == mavlink.MAVLINK_MSG_ID_ODOMETRY,
                       since=peer.last_sent_t)
    assert iv.interval_us == 20000
    assert peer.wait_for("ODOMETRY", 1.0) is not None
    ack = peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 12345, 100000)
    assert ack.result == mavlink.MAV_RESULT_FAILED  # PX4: set_message_interval -> PX4_ERROR


def _param_value(peer: MavPeer, name: str, timeout_s: float = 2.0):
    return peer.wait_for("PARAM_VALUE", timeout_s, lambda m: m.param_id == name,
                         since=peer.last_sent_t)


def test_param_protocol_index_name_bytewise_int32_and_type_check(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    n = len(PARAMS)
    peer.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 0))
    first = peer.wait_for("PARAM_VALUE", 2)
    assert (first.param_index, first.param_count) == (0, n)
    assert first.param_id == PARAMS.by_index(0)[0]
    peer.send(mavlink.MAVLink_param_request_read_message(1, 1, b"COM_DL_LOSS_T", -1))
    pv = _param_value(peer, "COM_DL_LOSS_T")
    assert pv.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert float_bits_to_int32(pv.param_value) == 10, "INT32 bytewise in the float field"
    # wrong type: refused, the current value echoed with its real type, and a reason given
    peer.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_DL_LOSS_T", 30.0,
                                                mavlink.MAV_PARAM_TYPE_REAL32))
    pv = _param_value(peer, "COM_DL_LOSS_T")
    assert pv.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert float_bits_to_int32(pv.param_value) == 10
    text = peer.wait_for("STATUSTEXT", 2, lambda m: "refused" in m.text, since=peer.last_sent_t)
    assert "INT32" in text.text and "REAL32" in text.text
    # right type, bytewise: accepted and echoed
    peer.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_DL_LOSS_T", int32_to_float_bits(30),
                                                mavlink.MAV_PARAM_TYPE_INT32))
    pv = _param_value(peer, "COM_DL_LOSS_T")
    assert float_bits_to_int32(pv.param_value) == 30
    # out of range: refused with PX4's range in the reason
    peer.send(mavlink.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_P_ACC", 99.0,
                                                mavlink.MAV_PARAM_TYPE_REAL32))
    pv = _param_value(peer, "MPC_XY_VEL_P_ACC")
    assert pv.param_value == pytest.approx(float(PARAMS.get("MPC_XY_VEL_P_ACC")))
    text = peer.wait_for("STATUSTEXT", 2, lambda m: "refused" in m.text, since=peer.last_sent_t)
    assert "maximum" in text.text
    # the full list arrives complete
    peer.send(mavlink.MAVLink_param_request_list_message(1, 1))
    seen: set[int] = set()
    end = time.monotonic() + 5
    while len(seen) < n and time.monotonic() < end:
        for m in peer.recv(0.2):
            if m.get_type() == "PARAM_VALUE":
                seen.add(m.param_index)
    assert seen == set(range(n))


def test_mission_upload_survives_a_lost_request_then_downloads(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    items = [
        (mavlink.MAV_CMD_NAV_WAYPOINT, 473978500, 85456000, 3.0),
        (mavlink.MAV_CMD_NAV_LOITER_TIME, 473978500, 85457000, 3.0),
        (mavlink.MAV_CMD_NAV_LAND, 473978500, 85457000, 0.0),
    ]
    peer.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
    req = peer.wait_for("MISSION_REQUEST_INT", 2)
    assert req.seq == 0
    # ignore the first request: the vehicle asks again after its timeout
    t0 = time.monotonic()
    req = peer.wait_for("MISSION_REQUEST_INT", 2)
    assert req.seq == 0 and time.monotonic() - t0 > 0.3
    for seq, (cmd, lat, lon, alt) in enumerate(items):
        assert req.seq == seq
        peer.send(mavlink.MAVLink_mission_item_int_message(
            1, 1, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
            2.0 if cmd == mavlink.MAV_CMD_NAV_LOITER_TIME else 0.0, 0, 0, float("nan"),
            lat, lon, alt, 0))
        if seq + 1 < len(items):  # (a late retry of this seq is not the next request)
            req = peer.wait_for("MISSION_REQUEST_INT", 2, lambda m, s=seq: m.seq == s + 1)
    ack = peer.wait_for("MISSION_ACK", 2)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED
    peer.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0))
    assert peer.wait_for("MISSION_COUNT", 2).count == len(items)
    peer.send(mavlink.MAVLink_mission_request_int_message(1, 1, 1, 0))
    item = peer.wait_for("MISSION_ITEM_INT", 2)
    assert (item.command, item.x, item.y, item.z) == items[1][:1] + items[1][1:]
    peer.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
    assert peer.wait_for("MISSION_ACK", 2).type == mavlink.MAV_MISSION_ACCEPTED
    peer.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0))
    assert peer.wait_for("MISSION_COUNT", 2).count == 0


def test_estimator_faults_reach_telemetry_like_an_ekf(tmp_path):
    world = tmp_path / "faults.json"
    world.write_text(json.dumps({
        "estimation": {"invalid": [{"t_start_s": 0.0, "t_end_s": 3.0}],
                       "offsets": [{"t_start_s": 5.0, "offset_ned_m": [2.0, 0.0, 0.0]}]},
        "sensor_faults": [{"sensor": "gps", "t_start_s": 0.0, "t_end_s": 3.0}],
    }))
    with running_bridge("--world", str(world)) as bridge:
        peer = MavPeer(bridge.gcs_port)
        try:
            peer.wait_for("HEARTBEAT", 5)
            st = peer.wait_for("SYS_STATUS", 2)
            assert not st.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_GPS
            assert not st.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
            assert st.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
            ack = peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            assert ack.result == mavlink.MAV_RESULT_DENIED
            text = peer.wait_for("STATUSTEXT", 2, lambda m: "Arming denied" in m.text,
                                 since=peer.last_sent_t)
            assert "no valid position estimate" in text.text and "gps" in text.text
            st = peer.wait_for("SYS_STATUS", 5, lambda m: m.onboard_control_sensors_health
                               & mavlink.MAV_SYS_STATUS_PREARM_CHECK)
            assert st.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_GPS
            peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ODOMETRY,
                         50000)
            peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                         mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 50000)
            peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                         mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50000)
            before = peer.wait_for("ODOMETRY", 2)
            assert before.reset_counter == 0 and abs(before.x) < 0.05
            reset = peer.wait_for("STATUSTEXT", 4, lambda m: "Estimator reset" in m.text)
            assert reset is not None
            after = peer.wait_for("ODOMETRY", 2, lambda m: m.reset_counter == 1)
            assert after.x == pytest.approx(2.0, abs=0.05)
            lpn = peer.wait_for("LOCAL_POSITION_NED", 2)
            assert lpn.x == pytest.approx(2.0, abs=0.05)
            truth = peer.wait_for("HIL_STATE_QUATERNION", 2)
            assert truth.lat == 473977420, "ground truth does not jump"
        finally:
            peer.close()


_INT_RANGES = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-32768, 32767),
               "uint16_t": (0, 65535), "int32_t": (-2**31, 2**31 - 1),
               "uint32_t": (0, 2**32 - 1), "int64_t": (-2**63, 2**63 - 1),
               "uint64_t": (0, 2**64 - 1)}
_HANDLED = [mavlink.MAVLink_set_position_target_local_ned_message,
            mavlink.MAVLink_set_position_target_global_int_message,
            mavlink.MAVLink_set_attitude_target_message,
            mavlink.MAVLink_set_actuator_control_target_message,
            mavlink.MAVLink_param_request_read_message, mavlink.MAVLink_param_set_message,
            mavlink.MAVLink_mission_count_message, mavlink.MAVLink_mission_item_int_message,
            mavlink.MAVLink_mission_item_message, mavlink.MAVLink_mission_request_int_message,
            mavlink.MAVLink_mission_set_current_message, mavlink.MAVLink_command_int_message,
            mavlink.MAVLink_timesync_message, mavlink.MAVLink_heartbeat_message]


def _random_value(rng: random.Random, ftype: str):
    if ftype in ("float", "double"):
        return rng.choice([float("nan"), float("inf"), -float("inf"), 0.0, 1e38,
                           rng.uniform(-1e3, 1e3), rng.uniform(-1e9, 1e9)])
    if ftype == "char":
        return bytes(rng.randrange(1, 128) for _ in range(rng.randint(0, 16)))
    lo, hi = _INT_RANGES[ftype]
    return rng.choice([lo, hi, 0, 1, rng.randint(lo, hi)])


def _random_message(rng: random.Random, proto) -> bytes:
    """A well-formed message of a type the bridge handles, addressed to it, random fields."""
    cls = rng.choice(_HANDLED)
    args = []
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        alen = lengths[name]
        if name in ("target_system", "target_component"):
            args.append(1)
        elif alen and ftype != "char":
            args.append([_random_value(rng, ftype) for _ in range(alen)])
        else:
            args.append(_random_value(rng, ftype))
    msg = cls(*args)
    if getattr(msg, "command", None) in (mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                                         mavlink.MAV_CMD_DO_FLIGHTTERMINATION):
        msg.command = 31337
    return msg.pack(proto)


def _fuzz_frames(rng: random.Random, n: int) -> list[bytes]:
    """Random bytes, valid frames with random payloads (right CRC), mutated frames, and
    well-formed messages with random field values addressed to the vehicle."""
    proto = mavlink.MAVLink(None, srcSystem=200, srcComponent=1)
    ids = sorted(mavlink.mavlink_map)
    crc = {mid: mavlink.mavlink_map[mid].crc_extra for mid in ids}
    frames = []
    for i in range(n):
        kind = i % 4
        if kind == 0:
            frames.append(rng.randbytes(rng.randint(1, 300)) if i % 8 == 0
                          else _random_message(rng, proto))
            continue
        mid = rng.choice(ids)
        length = rng.randint(0, 255)
        payload = rng.randbytes(length)
        header = struct.pack("<BBBBBBBHB", 0xFD, length, 0, 0, i & 0xFF, rng.randint(0, 255),
                             rng.randint(0, 255), mid & 0xFFFF, mid >> 16)
        x25 = mavlink.x25crc(header[1:] + payload)
        x25.accumulate(struct.pack("B", crc[mid]))
        frame = header + payload + struct.pack("<H", x25.crc)
        if kind == 2:  # mutate: flip, truncate or duplicate bytes
            b = bytearray(frame)
            for _ in range(rng.randint(1, 4)):
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            frame = bytes(b[: rng.randint(1, len(b))]) if rng.random() < 0.3 else bytes(b)
        elif kind == 3:  # a real message with a random target aimed at us half the time
            msg = mavlink.MAVLink_command_long_message(
                rng.choice([1, 0, 9]), rng.choice([1, 0, 100]), rng.randint(0, 65535), 0,
                *[rng.uniform(-1e6, 1e6) for _ in range(7)])
            if msg.command in (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_DO_SET_MODE,
                               mavlink.MAV_CMD_DO_FLIGHTTERMINATION):
                msg.command = 31337
            frame = msg.pack(proto)
        frames.append(frame)
    return frames


def _sync(peer: MavPeer, seq: int) -> None:
    """Wait until the bridge has read everything sent so far (it answers PINGs in order)."""
    for _ in range(20):
        peer.send(mavlink.MAVLink_ping_message(seq, seq & 0xFFFFFFFF, 0, 0))
        if peer.wait_for("PING", 0.3, lambda m, s=seq: m.time_usec == s) is not None:
            return


def test_fuzz_10000_frames_then_heartbeat_and_arm(bridge_and_gcs):
    bridge, peer = bridge_and_gcs
    frames = _fuzz_frames(random.Random(4), 10_000)
    t0 = time.monotonic()
    for i in range(0, len(frames), 200):
        for frame in frames[i:i + 200]:
            peer.send_raw(frame)
        _sync(peer, i)  # flow control: the bridge answered a PING sent after the batch
    send_s = time.monotonic() - t0
    time.sleep(1.2)  # past the flood window
    assert bridge.alive, bridge.log_text()[-2000:]
    peer.heartbeat()
    assert peer.wait_for("HEARTBEAT", 3) is not None
    ack = peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, bridge.log_text()[-2000:]
    hb = peer.wait_for("HEARTBEAT", 3, lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb is not None
    assert "Traceback" not in bridge.log_text(), "a handler raised while fuzzed"
    bridge.stop()
    line = next(ln for ln in bridge.log_text().splitlines() if "link gcs counters" in ln)
    counters = json.loads(line.split("counters: ", 1)[1])
    print(f"fuzz: 10,000 frames in {send_s:.2f} s; counters {counters}")
    assert counters["rx_datagrams"] >= 10_000, "every fuzz datagram reached the bridge"
    assert counters["handler_errors"] == 0
    assert counters["bad_frames"] >= 2000, "random bytes and mutated frames are counted"
    assert counters["bad_setpoints"] > 0, "non-finite setpoints are refused and counted"
    assert counters["wrong_target"] > 0 and counters["unknown_messages"] >= 0


def test_timesync_and_ping_are_answered(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    peer.send(mavlink.MAVLink_timesync_message(0, 123456789))
    ts = peer.wait_for("TIMESYNC", 2, lambda m: m.ts1 == 123456789, since=peer.last_sent_t)
    assert ts is not None and ts.tc1 > 0
    peer.send(mavlink.MAVLink_ping_message(42, 7, 0, 0))
    ping = peer.wait_for("PING", 2, lambda m: m.seq == 7, since=peer.last_sent_t)
    assert (ping.target_system, ping.target_component, ping.time_usec) == (250, 190, 42)


def test_serial_link_over_a_pseudo_terminal():
    import os
    import pty
    import select

    master, slave = pty.openpty()
    path = os.ttyname(slave)
    proto = mavlink.MAVLink(None, srcSystem=250, srcComponent=190)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True

    def read_until(msg_type: str, timeout_s: float):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            r, _, _ = select.select([master], [], [], 0.1)
            if not r:
                continue
            for m in parser.parse_buffer(os.read(master, 4096)) or []:
                if m.get_type() == msg_type:
                    return m
        return None

    try:
        with running_bridge("--serial", f"{path}:57600", "--no-gcs-port") as bridge:
            hb = read_until("HEARTBEAT", 5)
            assert hb is not None, bridge.log_text()[-1500:]
            assert hb.get_srcSystem() == 1 and hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
            os.write(master, mavlink.MAVLink_command_long_message(
                1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(proto))
            ack = read_until("COMMAND_ACK", 3)
            assert ack.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM
            assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    finally:
        os.close(master)
        os.close(slave)


def test_takeoff_altitude_below_home_is_accepted_as_px4_does(bridge_and_gcs):
    """PX4 navigator takeoff.cpp: a NAV_TAKEOFF altitude below the current one is raised to it
    ("Already higher than takeoff altitude"), the command is not refused."""
    _bridge, peer = bridge_and_gcs
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:  # wait for the estimate (pre-arm checks)
        st = peer.wait_for("SYS_STATUS", 2)
        prearm = mavlink.MAV_SYS_STATUS_PREARM_CHECK
        if st is not None and st.onboard_control_sensors_health & prearm:
            break
    assert peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
    ack = peer.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"),
                       float("nan"), PX4_SITL_HOME.alt_m - 3.0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    text = peer.wait_for("STATUSTEXT", 3, lambda m: "Already higher" in m.text,
                         since=peer.last_sent_t)
    assert text is not None
    assert peer.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == 0
