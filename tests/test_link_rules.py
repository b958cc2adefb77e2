"""The simulator's links as PX4's (issue 15, item 2): loopback by default, a partner that one
stray datagram cannot take, PX4's target rule on commands and parameters, message intervals
clamped to what PX4 accepts, one parameter pass however many list requests arrive.

Every test drives a real ``python -m sim_bridge`` process from pymavlink sockets on loopback
(before this work each failed: the link bound 0.0.0.0, a heartbeat from another port took all
telemetry, broadcast ARM/DISARM/FLIGHTTERMINATION/PARAM_SET were obeyed, interval -1 stopped
HEARTBEAT and 0.001 us gave ~13,700 ATTITUDE/s, 200 list requests gave 25,400 PARAM_VALUE).
"""

from __future__ import annotations

import socket
import time

import pytest
from bridge_fixtures import MavPeer, running_bridge

from airframe.params import load_vehicle_params
from sim_bridge.mavlink import mavlink

pytestmark = pytest.mark.mavlink
N_PARAMS = len(load_vehicle_params("custom_hexa"))


@pytest.fixture
def bridge_and_gcs():
    with running_bridge() as bridge:
        peer = MavPeer(bridge.gcs_port)
        try:
            assert peer.wait_for("HEARTBEAT", 5) is not None, bridge.log_text()
            peer.heartbeat()
            yield bridge, peer
        finally:
            peer.close()


def _count(peer: MavPeer, seconds: float, msg_type: str | None = None) -> int:
    n = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for m in peer.recv(min(0.1, max(0.01, end - time.monotonic()))):
            if msg_type is None or m.get_type() == msg_type:
                n += 1
    return n


def _armed(peer: MavPeer) -> bool:
    hb = peer.wait_for("HEARTBEAT", 2.5, lambda m: m.get_srcSystem() == 1)
    assert hb is not None
    return bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def test_udp_links_bind_loopback_unless_told_otherwise():
    from sim_bridge.mavlink import BridgeConfig, MavlinkBridge

    bridge = MavlinkBridge(BridgeConfig(api_port=1, gcs_port=2))
    try:
        assert {link.sock.getsockname()[0] for link in bridge.links} == {"127.0.0.1"}
    finally:
        bridge.close()
    bridge = MavlinkBridge(BridgeConfig(api_port=1, gcs_port=2, bind_host="0.0.0.0"))
    try:
        assert {link.sock.getsockname()[0] for link in bridge.links} == {"0.0.0.0"}
    finally:
        bridge.close()


def test_a_heartbeat_from_another_port_does_not_take_the_link(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    assert peer.remote is not None
    thief = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    thief.bind(("127.0.0.1", 0))
    thief.settimeout(0.05)
    try:
        mav = mavlink.MAVLink(None, srcSystem=66, srcComponent=190)
        for _ in range(60):  # the 60 datagrams that set the web GCS link to "lost"
            thief.sendto(mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3).pack(mav),
                peer.remote)
        # the real partner keeps its telemetry: the GCS link sends ~60 messages/s
        got = _count(peer, 3.0)
        stolen = 0
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            try:
                thief.recvfrom(65535)
                stolen += 1
            except TimeoutError:
                pass
        assert got >= 60, f"only {got} messages reached the partner in 3 s"
        assert stolen == 0, f"{stolen} datagrams went to the other port"
    finally:
        thief.close()


def _send_command(peer: MavPeer, command: int, *params: float, target_system: int,
                  target_component: int = 1) -> None:
    p = list(params) + [0.0] * (7 - len(params))
    peer.send(mavlink.MAVLink_command_long_message(target_system, target_component, command,
                                                   0, *p))


def _ack(peer: MavPeer, command: int):
    return peer.wait_for("COMMAND_ACK", 1.5, lambda m: m.command == command,
                         since=peer.last_sent_t)


def test_arm_disarm_termination_need_this_system_as_target(bridge_and_gcs):
    """PX4 mavlink_receiver.cpp handle_message_command_both: a command failing
    evaluate_target_ok is not executed and is answered COMMAND_ACK FAILED."""
    _bridge, peer = bridge_and_gcs
    arm = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    for ts, tc in ((0, 0), (0, 1), (1, 50), (7, 1)):  # broadcast, broadcast system, other
        _send_command(peer, arm, 1, target_system=ts, target_component=tc)  # comp., other sys
        ack = _ack(peer, arm)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_FAILED, (ts, tc, ack)
        assert (ack.target_system, ack.target_component) == (peer.mav.srcSystem,
                                                             peer.mav.srcComponent)
    assert not _armed(peer), "broadcast ARM armed the vehicle"
    ack = peer.command(arm, 1)  # control: this system, this component arms
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert _armed(peer)
    _send_command(peer, arm, 0, 21196, target_system=0, target_component=0)  # force disarm
    assert _ack(peer, arm).result == mavlink.MAV_RESULT_FAILED
    _send_command(peer, mavlink.MAV_CMD_DO_FLIGHTTERMINATION, 1, target_system=0,
                  target_component=0)
    assert _ack(peer, mavlink.MAV_CMD_DO_FLIGHTTERMINATION).result == mavlink.MAV_RESULT_FAILED
    time.sleep(0.5)
    assert _armed(peer), "broadcast DISARM / FLIGHTTERMINATION acted"
    ack = peer.command(arm, 0)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED


def test_command_int_to_another_system_is_failed_and_broadcast_requests_are_answered(
        bridge_and_gcs):
    bridge, peer = bridge_and_gcs
    land = mavlink.MAV_CMD_NAV_LAND
    peer.send(mavlink.MAVLink_command_int_message(9, 1, 0, land, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert _ack(peer, land).result == mavlink.MAV_RESULT_FAILED
    # evaluate_target_ok's broadcast case: system 0, any component, answered and ACCEPTED
    caps = mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
    _send_command(peer, caps, 1, target_system=0, target_component=0)
    assert _ack(peer, caps).result == mavlink.MAV_RESULT_ACCEPTED
    assert peer.wait_for("AUTOPILOT_VERSION", 2, since=peer.last_sent_t) is not None


def test_a_vehicle_command_from_the_vehicles_own_ids_is_ignored(bridge_and_gcs):
    """PX4: "ignoring CMD with same SYS/COMP (1/1) ID" — no ACK, nothing done."""
    _bridge, peer = bridge_and_gcs
    spoof = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    arm = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    buf = mavlink.MAVLink_command_long_message(1, 1, arm, 0, 1, 0, 0, 0, 0, 0, 0).pack(spoof)
    peer.send_raw(buf)
    peer.last_sent_t = time.monotonic()
    assert _ack(peer, arm) is None
    assert not _armed(peer)


def test_param_set_needs_this_system_as_target(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    name = b"MPC_XY_VEL_MAX"
    peer.send(mavlink.MAVLink_param_request_read_message(1, 1, name, -1))
    before = peer.wait_for("PARAM_VALUE", 2, lambda m: m.param_id == name.decode(),
                           since=peer.last_sent_t)
    assert before is not None
    for ts, tc in ((0, 0), (0, 1), (1, 77)):
        peer.send(mavlink.MAVLink_param_set_message(ts, tc, name, before.param_value + 1.0,
                                                    mavlink.MAV_PARAM_TYPE_REAL32))
    assert peer.wait_for("PARAM_VALUE", 1.0, lambda m: m.param_id == name.decode(),
                         since=peer.last_sent_t) is None
    peer.send(mavlink.MAVLink_param_request_read_message(1, 1, name, -1))
    after = peer.wait_for("PARAM_VALUE", 2, lambda m: m.param_id == name.decode(),
                          since=peer.last_sent_t)
    assert after.param_value == before.param_value


def _set_interval(peer: MavPeer, msg_id: int, interval_us: float):
    return peer.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)


def test_interval_minus_one_cannot_stop_heartbeat_and_stops_one_message(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    ack = _set_interval(peer, mavlink.MAVLINK_MSG_ID_HEARTBEAT, -1)
    # PX4 set_message_interval: HEARTBEAT -> PX4_ERROR, ACKed VEHICLE_RESULT_FAILED
    assert ack is not None and ack.result == mavlink.MAV_RESULT_FAILED
    ack = _set_interval(peer, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    peer.recv(0.2)
    seen: dict[str, int] = {}
    end = time.monotonic() + 3.5
    while time.monotonic() < end:
        for m in peer.recv(0.1):
            seen[m.get_type()] = seen.get(m.get_type(), 0) + 1
    # 1 Hz: 3 or 4 in 3.5 s; interval -1 used to stop it (0). 2 allows a 1.5 s stall.
    assert seen.get("HEARTBEAT", 0) >= 2, seen
    assert seen.get("ATTITUDE", 0) == 0, seen
    assert seen.get("GLOBAL_POSITION_INT", 0) >= 10, seen  # 5 Hz: only ATTITUDE stopped


def test_set_message_interval_answers_as_px4(bridge_and_gcs):
    """HEARTBEAT at any interval and an id with no stream: FAILED (was UNSUPPORTED); NaN is
    neither < -1e-5 nor > 1e-5 in PX4's comparisons, so it asks for the default rate."""
    _bridge, peer = bridge_and_gcs
    for interval in (1e6, 0.0, 5e5):
        ack = _set_interval(peer, mavlink.MAVLINK_MSG_ID_HEARTBEAT, interval)
        assert ack.result == mavlink.MAV_RESULT_FAILED, interval
    assert _set_interval(peer, 12345, 1e5).result == mavlink.MAV_RESULT_FAILED
    assert _set_interval(peer, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1).result == 0
    assert _set_interval(peer, mavlink.MAVLINK_MSG_ID_ATTITUDE, float("nan")).result == 0
    assert peer.command(mavlink.MAV_CMD_GET_MESSAGE_INTERVAL,
                        mavlink.MAVLINK_MSG_ID_ATTITUDE).result == 0
    iv = peer.wait_for("MESSAGE_INTERVAL", 2, lambda m: m.message_id == 30,
                       since=peer.last_sent_t)
    assert iv is not None and iv.interval_us > 0, "NaN did not restore the default rate"
    assert _count(peer, 3.0, "HEARTBEAT") >= 2  # still 1 Hz


def test_a_tiny_interval_is_clamped_to_px4s_main_loop_rate(bridge_and_gcs):
    _bridge, peer = bridge_and_gcs
    ack = _set_interval(peer, mavlink.MAVLINK_MSG_ID_ATTITUDE, 0.001)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert peer.command(mavlink.MAV_CMD_GET_MESSAGE_INTERVAL,
                        mavlink.MAVLINK_MSG_ID_ATTITUDE).result == 0
    iv = peer.wait_for("MESSAGE_INTERVAL", 2, lambda m: m.message_id == 30,
                       since=peer.last_sent_t)
    # PX4 SITL's 4 MB/s UDP link: main loop 10 ms x 1000 / 4e6 -> MAVLINK_MIN_INTERVAL 1.5 ms
    assert iv.interval_us == 1500
    # count from an empty socket: what queued while the reader waited is not in the 2 s (the
    # sender never bursts to catch up, so 2 s of arrivals is at most 2 s of sending)
    peer.drain()
    n = _count(peer, 2.0, "ATTITUDE")
    assert n <= 2.0 * 667 * 1.1, f"{n} ATTITUDE in 2 s: above PX4's ~667 Hz"


def _param_indices(peer: MavPeer, quiet_s: float = 2.0, limit_s: float = 30.0) -> list[int]:
    """param_index of every PARAM_VALUE received until ``quiet_s`` passes without one."""
    indices: list[int] = []
    quiet_since = time.monotonic()
    end = time.monotonic() + limit_s
    while time.monotonic() < end and time.monotonic() - quiet_since < quiet_s:
        got = [m for m in peer.recv(0.2) if m.get_type() == "PARAM_VALUE"]
        if got:
            indices += [m.param_index for m in got]
            quiet_since = time.monotonic()
    return indices


def _passes(indices: list[int]) -> list[list[int]]:
    """The index sequence cut where it goes back to 0: one list per (re)started pass."""
    passes: list[list[int]] = []
    for i in indices:
        if i == 0 or not passes:
            passes.append([])
        passes[-1].append(i)
    return passes


def test_200_list_requests_give_one_pass_not_200(bridge_and_gcs):
    """The 200 requests travel in one datagram, so the bridge handles them all before it sends
    a value: exactly one pass. (As 200 datagrams the count depends on how many polls they
    straddle: a CI run saw 6 restarted prefixes of 25 and one pass, 290 values.)"""
    _bridge, peer = bridge_and_gcs
    peer.send_together(*[mavlink.MAVLink_param_request_list_message(1, 1)] * 200)
    indices = _param_indices(peer)
    assert indices == list(range(N_PARAMS)), (
        f"{len(indices)} PARAM_VALUE for {N_PARAMS} params, {len(_passes(indices))} passes")


def test_a_list_request_during_a_pass_restarts_it_at_index_0(bridge_and_gcs):
    """PX4 (mavlink_parameters.cpp): a PARAM_REQUEST_LIST while ``_send_all_index >= 0`` sets it
    to 0, so the pass starts again; it is neither ignored nor queued behind the first. Whenever
    the second request lands (mid-pass or after the first pass ended), the values form two
    passes from index 0, each in order, and the last one is complete."""
    _bridge, peer = bridge_and_gcs
    peer.send(mavlink.MAVLink_param_request_list_message(1, 1))
    started: list[int] = []
    end = time.monotonic() + 5.0
    while not started and time.monotonic() < end:
        started = [m.param_index for m in peer.recv(0.2) if m.get_type() == "PARAM_VALUE"]
    assert started[:1] == [0], "the first request started no pass"
    peer.send(mavlink.MAVLink_param_request_list_message(1, 1))
    passes = _passes(started + _param_indices(peer))
    assert len(passes) == 2, [p[:3] + ["..."] + p[-2:] for p in passes]
    for p in passes:
        assert p == list(range(len(p))), "a pass skipped or repeated an index"
    assert len(passes[1]) == N_PARAMS
