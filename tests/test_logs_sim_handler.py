"""The simulator's logs as PX4 serves them (sim_bridge.mavlink.log_handler, after PX4's
mavlink_log_handler.cpp) and writes them (sim_bridge.ulog): LOG_ENTRY ids, sizes, time_utc,
num_logs / last_log_num, the empty list, 90-byte LOG_DATA in order with a short last one,
requests past the end, erase and end; and one ULog per arm..disarm on the simulation clock
that pyulog reads."""

from __future__ import annotations

import datetime as dt
import os
from pathlib import Path
from types import SimpleNamespace

import pytest

from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.log_handler import LOG_DATA_LEN, MESSAGES_PER_SERVICE, LogHandler
from sim_bridge.ulog import FlightLogger


class FakeLink:
    name = "api"

    def __init__(self) -> None:
        self.sent: list = []

    def send(self, msg) -> bool:
        self.sent.append(msg)
        return True

    def has_budget(self, nbytes: int) -> bool:
        return True


def make_logs(root: Path, sizes: list[int]) -> list[Path]:
    paths = []
    for i, size in enumerate(sizes):
        p = root / "2026-12-17" / f"08_00_{i:02d}.ulg"
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(bytes((i * 7 + k) % 251 for k in range(size)))
        os.utime(p, (1_800_000_000 + i, 1_800_000_000 + i))
        paths.append(p)
    return paths


def handler(root: Path | None) -> LogHandler:
    return LogHandler(SimpleNamespace(), SimpleNamespace(armed=False), None, root)


def ask(h: LogHandler, link: FakeLink, msg, services: int = 1000) -> list:
    h.handlers()[msg.get_msgId()](link, msg, 0.0)
    link.sent.clear()
    for _ in range(services):
        h.service(link)
    return list(link.sent)


def req_list(start=0, end=0xFFFF):
    return mavlink.MAVLink_log_request_list_message(1, 1, start, end)


def req_data(log_id, ofs=0, count=0xFFFFFFFF):
    return mavlink.MAVLink_log_request_data_message(1, 1, log_id, ofs, count)


def test_no_logs_is_one_entry_with_num_logs_zero(tmp_path):
    link = FakeLink()
    for root in (None, tmp_path):
        got = ask(handler(root), link, req_list())
        assert [(m.id, m.num_logs, m.last_log_num, m.size) for m in got] == [(0, 0, 0, 0)]


def test_entries_are_listed_oldest_first_with_size_and_time(tmp_path):
    make_logs(tmp_path, [500, 90, 0])
    h, link = handler(tmp_path), FakeLink()
    got = ask(h, link, req_list())
    assert [(m.id, m.num_logs, m.last_log_num, m.size, m.time_utc) for m in got] == [
        (0, 3, 2, 500, 1_800_000_000), (1, 3, 2, 90, 1_800_000_001),
        (2, 3, 2, 0, 1_800_000_002)]
    got = ask(h, link, req_list(1, 1))  # a range within the list: clamped, not rescanned
    assert [(m.id, m.last_log_num) for m in got] == [(1, 1)]
    got = ask(h, link, req_list(5, 9))  # past the end: clamped to the last
    assert [(m.id, m.last_log_num) for m in got] == [(2, 2)]


@pytest.mark.parametrize("size", [500, 180, 1])
def test_data_comes_in_90_byte_pieces_in_order_with_a_short_last_one(tmp_path, size):
    (path,) = make_logs(tmp_path, [size])
    h, link = handler(tmp_path), FakeLink()
    ask(h, link, req_list())
    got = ask(h, link, req_data(0))
    assert [m.ofs for m in got] == list(range(0, size, LOG_DATA_LEN))
    assert all(m.id == 0 for m in got)
    assert b"".join(bytes(m.data[:m.count]) for m in got) == path.read_bytes()
    assert [m.count for m in got[:-1]] == [LOG_DATA_LEN] * (len(got) - 1)
    if size == 500:  # MAVSDK's re-request of a missing range
        got = ask(h, link, req_data(0, ofs=90, count=100))
        assert [(m.ofs, m.count) for m in got] == [(90, 90), (180, 10)]


def test_past_the_end_unknown_ids_and_no_list(tmp_path):
    make_logs(tmp_path, [200])
    h, link = handler(tmp_path), FakeLink()
    assert ask(h, link, req_data(0)) == []  # no list requested yet: PX4 ignores it
    ask(h, link, req_list())
    assert ask(h, link, req_data(3)) == []  # no such log
    got = ask(h, link, req_data(0, ofs=200))
    assert [(m.ofs, m.count) for m in got] == [(200, 0)]
    ask(h, link, mavlink.MAVLink_log_request_end_message(1, 1))
    assert ask(h, link, req_data(0)) == []  # the list is gone


def test_one_service_call_sends_a_bounded_burst(tmp_path):
    make_logs(tmp_path, [90 * 100])
    h, link = handler(tmp_path), FakeLink()
    ask(h, link, req_list())
    assert len(ask(h, link, req_data(0), services=1)) == MESSAGES_PER_SERVICE


def test_erase_deletes_every_log(tmp_path):
    make_logs(tmp_path, [10, 20])
    h, link = handler(tmp_path), FakeLink()
    ask(h, link, req_list())
    ask(h, link, mavlink.MAVLink_log_erase_message(1, 1))
    assert list(tmp_path.glob("*/*.ulg")) == []
    assert [m.num_logs for m in ask(h, link, req_list())] == [0]


def test_one_ulog_per_arm_to_disarm_that_pyulog_reads(tmp_path):
    pyulog = pytest.importorskip("pyulog")
    fl = FlightLogger(tmp_path, rate_hz=50.0,
                      utc=lambda: dt.datetime(2026, 12, 17, 8, 0, 0, tzinfo=dt.UTC))

    def sample():
        return {"vehicle_local_position": (1.0, 2.0, -3.0, 0.1, 0.2, 0.3, 0.5),
                "vehicle_attitude": (1.0, 0.0, 0.0, 0.0),
                "vehicle_global_position": (47.397742, 8.545594, 488.0),
                "vehicle_status": (2,)}

    for flight in range(2):
        t0 = 10.0 + 100.0 * flight
        for k in range(401):  # 4 s armed at 100 Hz ticks, then one disarmed tick
            fl.tick(t0 + 0.01 * k, k < 400, sample)
        fl.tick(t0 + 10.0, False, sample)  # disarmed: nothing more
    files = sorted(tmp_path.glob("2026-12-17/*.ulg"))
    assert [f.name for f in files] == ["08_00_00.ulg", "08_00_00_1.ulg"]
    u = pyulog.ULog(str(files[1]))
    data = {d.name: d.data for d in u.data_list}
    ts = data["vehicle_local_position"]["timestamp"]
    assert ts[0] == 110_000_000 and len(ts) == 200 + 1  # 50 Hz over 4 s, and the disarm
    assert data["vehicle_global_position"]["lat"][0] == pytest.approx(47.397742, abs=1e-12)
    assert list(data["vehicle_attitude"]) == ["timestamp", "q[0]", "q[1]", "q[2]", "q[3]"]
    assert u.msg_info_dict["sys_name"] == "PX4"
    assert [m.message for m in u.logged_messages] == ["Armed", "Disarmed"]
    assert u.start_timestamp == 110_000_000
