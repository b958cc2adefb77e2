"""The MAVLink endpoint's rooms one at a time, without sockets or a simulator: stream
schedules and message intervals, STATUSTEXT chunking, the parameter protocol, the mission
upload protocol and command ACKs, each against a recording link and small stand-ins."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from airframe.params import ParamType, load_vehicle_params
from sim_bridge.autopilot import (
    CommandOutcome,
    CommandResult,
    MissionResult,
    MissionUploadError,
    Severity,
)
from sim_bridge.mavlink import NORMAL_RATES_HZ, STREAM_IDS, Link, mavlink
from sim_bridge.mavlink.commands import CommandHandler
from sim_bridge.mavlink.links import Outbox
from sim_bridge.mavlink.missions import MISSION_MAX_RETRIES, MISSION_RETRY_S, MissionProtocol
from sim_bridge.mavlink.params import PARAMS_PER_POLL, ParamProtocol
from sim_bridge.mavlink.streams import StreamSchedule

GCS = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)


class RecordingLink(Link):
    """A link whose transport keeps what was sent, decoded."""

    def __init__(self, name: str = "test"):
        super().__init__(name, 1, NORMAL_RATES_HZ)
        self.sent: list = []
        self._decoder = mavlink.MAVLink(None)

    def write(self, buf: bytes) -> bool:
        self.sent.extend(self._decoder.parse_buffer(buf) or [])
        return True

    def fileno(self) -> int:
        return -1

    def read(self) -> list[bytes]:
        return []

    def close(self) -> None:
        pass

    def of_type(self, name: str) -> list:
        return [m for m in self.sent if m.get_type() == name]


def _wire(msg):
    """``msg`` as the vehicle would decode it (source ids set)."""
    return mavlink.MAVLink(None).parse_buffer(msg.pack(GCS))[0]


# -- streams


def test_a_schedule_starts_from_the_profile_and_obeys_message_intervals():
    s = StreamSchedule(NORMAL_RATES_HZ)
    att = STREAM_IDS["ATTITUDE"]
    odo = STREAM_IDS["ODOMETRY"]
    assert s.interval_us(att) == round(1e6 / NORMAL_RATES_HZ["ATTITUDE"])
    assert s.interval_us(odo) == -1  # 0 Hz in the profile: not streamed
    assert s.set_interval(odo, 20_000, now_s=5.0)
    assert s.interval_us(odo) == 20_000
    assert s.set_interval(odo, -1, now_s=5.0)
    assert s.interval_us(odo) == -1
    assert s.set_interval(att, 0, now_s=5.0)  # 0: back to the profile rate
    assert s.interval_us(att) == round(1e6 / NORMAL_RATES_HZ["ATTITUDE"])
    assert not s.set_interval(mavlink.MAVLINK_MSG_ID_PARAM_VALUE, 1000, now_s=5.0)


def test_a_late_stream_skips_ahead_instead_of_bursting():
    s = StreamSchedule({"HEARTBEAT": 1.0})
    hb = STREAM_IDS["HEARTBEAT"]
    assert s.due(0.0) == [hb]
    assert s.due(0.5) == []
    assert s.due(10.0) == [hb]  # ten intervals late: sent once
    assert s.next_deadline() == pytest.approx(11.0)
    assert s.due(10.5) == []


# -- STATUSTEXT


@pytest.mark.parametrize(("length", "chunks"), [(10, 1), (50, 1), (100, 3), (120, 3)])
def test_statustext_goes_in_50_byte_chunks_to_every_link(length: int, chunks: int):
    links = [RecordingLink("a"), RecordingLink("b")]
    Outbox(links).statustext(Severity.WARNING, "x" * length)
    for link in links:
        msgs = link.of_type("STATUSTEXT")
        assert len(msgs) == chunks
        assert all(m.severity == Severity.WARNING for m in msgs)
        assert [m.chunk_seq for m in msgs] == list(range(chunks))
        assert len({m.id for m in msgs}) == 1 and (msgs[0].id != 0) == (chunks > 1)


# -- parameters


@pytest.fixture()
def param_room():
    core = SimpleNamespace(params=load_vehicle_params("custom_hexa"))
    core.set_param = core.params.set
    link = RecordingLink()
    return ParamProtocol(core, Outbox([link])), link, core


def test_a_parameter_list_goes_out_in_batches(param_room):
    room, link, core = param_room
    room.on_request_list(link, _wire(mavlink.MAVLink_param_request_list_message(1, 1)), 0.0)
    room.service(link)
    assert len(link.of_type("PARAM_VALUE")) == min(PARAMS_PER_POLL, len(core.params))
    while len(link.of_type("PARAM_VALUE")) < len(core.params):
        room.service(link)
    indices = sorted(m.param_index for m in link.of_type("PARAM_VALUE"))
    assert indices == list(range(len(core.params)))


def test_a_parameter_set_of_the_wrong_type_is_refused_and_echoed(param_room):
    room, link, core = param_room
    before = core.params.get("MPC_XY_CRUISE")
    msg = mavlink.MAVLink_param_set_message(1, 1, b"MPC_XY_CRUISE", 3.0,
                                            mavlink.MAV_PARAM_TYPE_INT32)
    room.on_set(link, _wire(msg), 0.0)
    assert core.params.get("MPC_XY_CRUISE") == before
    assert "Param set refused" in link.of_type("STATUSTEXT")[0].text
    assert link.of_type("PARAM_VALUE")[0].param_value == pytest.approx(before)


def test_a_parameter_set_is_applied_and_echoed(param_room):
    room, link, core = param_room
    msg = mavlink.MAVLink_param_set_message(1, 1, b"MPC_XY_CRUISE", 3.5,
                                            int(ParamType.REAL32))
    room.on_set(link, _wire(msg), 0.0)
    assert core.params.get("MPC_XY_CRUISE") == pytest.approx(3.5)
    echo = link.of_type("PARAM_VALUE")
    assert len(echo) == 1 and echo[0].param_value == pytest.approx(3.5)


# -- missions


class StubAutopilot:
    """What MissionProtocol and CommandHandler use of the autopilot."""

    def __init__(self, refuse: MissionUploadError | None = None):
        self.refuse = refuse
        self.mission_items: list = []
        self.mission_current = 0
        self.mission_state = 1
        self.status_texts: list = []
        self.home_geodetic = (47.0, 8.0, 400.0)

    def set_mission(self, items):
        if self.refuse is not None:
            raise self.refuse
        self.mission_items = list(items)

    def clear_mission(self):
        self.mission_items = []

    def drain_reached(self):
        return []

    def land(self, now):
        return CommandOutcome(CommandResult.DENIED, "Land denied: vehicle not armed")


def _upload(room: MissionProtocol, link: RecordingLink, n: int) -> None:
    room.on_count(link, _wire(mavlink.MAVLink_mission_count_message(1, 1, n, 0)), 0.0)
    for seq in range(n):
        item = mavlink.MAVLink_mission_item_int_message(
            1, 1, seq, 6, 16, 0, 1, 0, 0, 0, 0, 473977420 + seq * 100, 85455940, 5.0, 0)
        room.on_item(link, _wire(item), 0.0)


def test_a_mission_upload_requests_every_item_and_acks_accepted():
    ap, link = StubAutopilot(), RecordingLink()
    room = MissionProtocol(ap, Outbox([link]), lambda: None)
    _upload(room, link, 3)
    assert [m.seq for m in link.of_type("MISSION_REQUEST_INT")] == [0, 1, 2]
    assert link.of_type("MISSION_ACK")[-1].type == mavlink.MAV_MISSION_ACCEPTED
    assert [it.seq for it in ap.mission_items] == [0, 1, 2]


def test_a_refused_mission_acks_the_autopilots_verdict():
    refusal = MissionUploadError(MissionResult.UNSUPPORTED_FRAME, 1, "frame 1 unsupported")
    ap, link = StubAutopilot(refuse=refusal), RecordingLink()
    room = MissionProtocol(ap, Outbox([link]), lambda: None)
    _upload(room, link, 2)
    assert link.of_type("MISSION_ACK")[-1].type == MissionResult.UNSUPPORTED_FRAME
    assert "Mission rejected" in link.of_type("STATUSTEXT")[0].text


def test_a_stalled_upload_is_re_requested_then_cancelled():
    ap, link = StubAutopilot(), RecordingLink()
    room = MissionProtocol(ap, Outbox([link]), lambda: None)
    room.on_count(link, _wire(mavlink.MAVLink_mission_count_message(1, 1, 2, 0)), 0.0)
    t = 0.0
    for _ in range(MISSION_MAX_RETRIES + 1):
        t += MISSION_RETRY_S
        room.service(link, t)
    assert len(link.of_type("MISSION_REQUEST_INT")) == 1 + MISSION_MAX_RETRIES
    assert link.of_type("MISSION_ACK")[-1].type == mavlink.MAV_MISSION_OPERATION_CANCELLED


# -- commands


def _command_room(link: RecordingLink):
    ap = StubAutopilot()
    builder = SimpleNamespace(build=lambda name: None, autopilot_version=lambda: None)
    flushed: list[float] = []
    core = SimpleNamespace(estimate=None)
    room = CommandHandler(core, ap, None, builder, Outbox([link]), flushed.append)
    return room, flushed


def _command(room: CommandHandler, link: RecordingLink, command: int, *params: float):
    p = [*params] + [0.0] * (7 - len(params))
    room.on_command_long(link, _wire(mavlink.MAVLink_command_long_message(1, 1, command, 0, *p)),
                         1.0)
    return link.of_type("COMMAND_ACK")[-1]


def test_every_command_gets_one_ack_and_a_denial_its_reason():
    link = RecordingLink()
    room, flushed = _command_room(link)
    ack = _command(room, link, 31999)
    assert ack.command == 31999 and ack.result == mavlink.MAV_RESULT_UNSUPPORTED
    ack = _command(room, link, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                   mavlink.MAVLINK_MSG_ID_PARAM_VALUE, 1000)
    # PX4's set_message_interval returns an error for a message it has no stream for, which
    # mavlink_receiver.cpp answers FAILED (not UNSUPPORTED: the command itself is supported)
    assert ack.result == mavlink.MAV_RESULT_FAILED
    ack = _command(room, link, mavlink.MAV_CMD_NAV_LAND)
    assert ack.result == mavlink.MAV_RESULT_DENIED
    assert link.of_type("STATUSTEXT")[-1].text == "Land denied: vehicle not armed"
    assert len(link.of_type("COMMAND_ACK")) == 3 and flushed == [1.0, 1.0, 1.0]
