"""What a ground station asks at connect, as a pymavlink script behaving like QGC/MAVProxy.

AUTOPILOT_VERSION with PX4's capability bits and non-zero custom version hashes;
PROTOCOL_VERSION (MAVLink 2); MAVLink FTP answered at once with PX4's NAK for a missing file
(MAVProxy asks for ``@PARAM/param.pck`` before falling back to PARAM_REQUEST_LIST, and waited
8.6 s for a timeout when FTP was ignored).
"""

from __future__ import annotations

import os
import struct
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink


def _gcs(sim):
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{sim.api_port}", source_system=255,
                                     source_component=190)
    assert gcs.wait_heartbeat(timeout=10) is not None
    return gcs


def _command(gcs, command: int, *params: float, want: str):
    """COMMAND_LONG; returns (its COMMAND_ACK, the first ``want`` message), either order."""
    p = list(params) + [0.0] * (7 - len(params))
    gcs.mav.command_long_send(1, 1, command, 0, *p)
    ack = reply = None
    deadline = time.monotonic() + 3.0
    while (ack is None or reply is None) and time.monotonic() < deadline:
        msg = gcs.recv_match(type=["COMMAND_ACK", want], blocking=True, timeout=0.5)
        if msg is None:
            continue
        if msg.get_type() == want:
            reply = reply or msg
        elif msg.command == command:
            ack = msg
    return ack, reply


def test_autopilot_version_and_protocol_version_as_px4(sim_factory):
    gcs = _gcs(sim_factory(speed=1.0))
    try:
        ack, ver = _command(gcs, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                            want="AUTOPILOT_VERSION")
        assert ack.result == M.MAV_RESULT_ACCEPTED and ver is not None
        for bit in (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2, M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
                    M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY, M.MAV_PROTOCOL_CAPABILITY_FTP,
                    M.MAV_PROTOCOL_CAPABILITY_MISSION_INT, M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT):
            assert ver.capabilities & bit, bit
        for h in (ver.flight_custom_version, ver.middleware_custom_version,
                  ver.os_custom_version):
            assert any(h), "git hash is zeros"
        # PROTOCOL_VERSION (#300) is not in pymavlink's dialects: it arrives as UNKNOWN_300
        ack, pv = _command(gcs, M.MAV_CMD_REQUEST_PROTOCOL_VERSION, want="UNKNOWN_300")
        assert ack.result == M.MAV_RESULT_ACCEPTED and pv is not None
        payload = bytes(pv.get_msgbuf())[10:]  # after the MAVLink 2 header
        assert struct.unpack_from("<HHH", payload.ljust(22, b"\0")) == (200, 100, 200)
    finally:
        gcs.close()


def _ftp(gcs, seq: int, opcode: int, path: bytes = b"", session: int = 0):
    payload = struct.pack("<HBBBBBBI", seq, session, opcode, len(path), 0, 0, 0, 0) + path
    t0 = time.monotonic()
    gcs.mav.file_transfer_protocol_send(0, 1, 1, list(payload.ljust(251, b"\0")))
    reply = gcs.recv_match(type="FILE_TRANSFER_PROTOCOL", blocking=True, timeout=2)
    assert reply is not None, f"no FTP reply to opcode {opcode}"
    data = bytes(reply.payload)
    r_seq, _sess, r_op, size, req_op = struct.unpack_from("<HBBBB", data)
    assert r_seq == seq + 1 and req_op == opcode
    return r_op, data[12:12 + size], time.monotonic() - t0


def test_mavlink_ftp_answers_like_px4_sitl_without_the_file(sim_factory):
    gcs = _gcs(sim_factory(speed=1.0))
    try:
        op, _data, _dt = _ftp(gcs, 0, 2)  # ResetSessions
        assert op == 128  # ACK
        op, data, dt = _ftp(gcs, 1, 4, b"@PARAM/param.pck")  # OpenFileRO, MAVProxy's first ask
        assert op == 129 and data == bytes([10]), (op, data)  # NAK FileNotFound
        print(f"FTP NAK after {dt * 1000:.0f} ms")
        assert dt < 1.0
        op, data, _dt = _ftp(gcs, 2, 5, session=0)  # ReadFile without a session
        assert op == 129 and data == bytes([4])  # InvalidSession
        op, data, _dt = _ftp(gcs, 3, 3, b"/fs/microsd")  # ListDirectory
        assert op == 129 and data == bytes([10])
    finally:
        gcs.close()


def test_inject_failure_denied_while_sys_failure_en_is_0(sim_factory):
    """PX4 refuses MAV_CMD_INJECT_FAILURE with SYS_FAILURE_EN = 0 (its default): DENIED."""
    gcs = _gcs(sim_factory(speed=1.0))
    try:
        gcs.mav.command_long_send(1, 1, M.MAV_CMD_INJECT_FAILURE, 0, 4, 1, 0, 0, 0, 0, 0)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=3,
                             condition=f"COMMAND_ACK.command=={M.MAV_CMD_INJECT_FAILURE}")
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED
    finally:
        gcs.close()


def test_highres_imu_streams_at_the_onboard_rate_and_reads_gravity(sim_factory):
    """PX4's onboard profile streams HIGHRES_IMU at 50 Hz; at rest it reads -g on z (FRD)."""
    gcs = _gcs(sim_factory(speed=1.0))
    try:
        ack, iv = _command(gcs, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIGHRES_IMU,
                           want="MESSAGE_INTERVAL")
        assert ack.result == M.MAV_RESULT_ACCEPTED and iv.interval_us == 20000
        samples, t0 = [], time.monotonic()
        while time.monotonic() - t0 < 2.0:
            m = gcs.recv_match(type="HIGHRES_IMU", blocking=True, timeout=0.5)
            if m is not None:
                samples.append(m)
        stamps = [s.time_usec for s in samples]
        span_s = (stamps[-1] - stamps[0]) * 1e-6
        rate = (len(samples) - 1) / span_s  # on the vehicle's clock
        print(f"HIGHRES_IMU: {rate:.1f} Hz, zacc {samples[-1].zacc:.2f} m/s^2, "
              f"{samples[-1].abs_pressure:.1f} hPa")
        assert 40.0 <= rate <= 55.0
        assert abs(samples[-1].zacc + 9.81) < 0.2 and abs(samples[-1].xacc) < 0.2
        assert 950.0 < samples[-1].abs_pressure < 960.0  # ISA at 488 m
        assert samples[-1].fields_updated == 0x1FFF
    finally:
        gcs.close()
