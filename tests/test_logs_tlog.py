"""gcs.logs.tlog and the relay's tap (gcs.offboard.mavlink_relay), on loopback sockets and
files: frames split by their length fields, pymavlink reads the tlog back with the stamps
written, a full queue drops (counted) instead of blocking, a recorder switches flights, and
the relay and the signing proxy hand the tap every frame both ways (the signing proxy: the
verified, unsigned ones)."""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from common.mavlink_signing import timestamp_now  # noqa: E402
from gcs.logs.tlog import TlogRecorder, TlogWriter, split_frames  # noqa: E402
from gcs.offboard.mavlink_relay import (  # noqa: E402
    DOWNLINK_BATCH,
    MavlinkRelay,
    RelayError,
    relayable,
)
from gcs.offboard.signing_proxy import SigningProxy  # noqa: E402
from gcs.sim_launcher import free_udp_port  # noqa: E402

KEY = bytes(range(32))


def _mav(sysid: int = 1, key: bytes | None = None, v1: bool = False):
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    if v1:
        mav.WIRE_PROTOCOL_VERSION = "1.0"
        mav.protocol_marker = 0xFE
        mav.mavlink20 = lambda: False
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 0
        mav.signing.timestamp = timestamp_now()
    return mav


def _lpn(mav, i: int) -> bytes:
    return bytes(mavlink.MAVLink_local_position_ned_message(i, 0.5 * i, -1.0, -2.0, 0, 0, 0)
                 .pack(mav))


def read_all(path) -> list:
    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (m := conn.recv_match()) is not None:
        out.append(m)
    conn.close()
    return out


def test_split_frames_by_length_skipping_noise_and_a_cut_tail():
    a, b = _lpn(_mav(), 1), _lpn(_mav(key=KEY), 2)  # plain v2, signed v2 (+13 bytes)
    hb = bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(_mav()))
    assert len(b) == len(a) + 13
    data = b"\x00\x13" + a + b + hb + a[:10]
    assert list(split_frames(data)) == [a, b, hb]
    assert list(split_frames(b"")) == []


def test_pymavlink_reads_the_tlog_back_with_the_stamps_written(tmp_path):
    t = [1_700_000_000.0]
    w = TlogWriter(tmp_path / "a" / "f.tlog", clock=lambda: t[0]).start()
    mav = _mav()
    for i in range(2000):  # two frames per datagram, as MAVSDK and PX4 often pack them
        t[0] = 1_700_000_000.0 + (i + 1) * 0.01
        w.record(_lpn(mav, 2 * i) + _lpn(mav, 2 * i + 1))
    stats = w.close()
    assert stats.frames == 4000 and stats.dropped_datagrams == 0
    msgs = read_all(tmp_path / "a" / "f.tlog")
    assert [m.time_boot_ms for m in msgs] == list(range(4000))
    assert msgs[0]._timestamp == pytest.approx(1_700_000_000.01, abs=1e-6)
    assert msgs[-1]._timestamp == pytest.approx(1_700_000_020.0, abs=1e-6)
    assert msgs[7].x == pytest.approx(3.5)


def test_a_full_queue_drops_and_counts_instead_of_blocking(tmp_path):
    w = TlogWriter(tmp_path / "f.tlog", max_queue=10)  # no writer thread: nothing drains it
    mav = _mav()
    for i in range(15):
        w.record(_lpn(mav, i))
    assert w.stats.dropped_datagrams == 5
    w.close()


def test_the_recorder_writes_one_file_per_flight_and_nothing_between(tmp_path):
    rec, mav = TlogRecorder(), _mav()
    rec.record(_lpn(mav, 0))  # no flight: nowhere
    rec.begin(tmp_path / "one.tlog")
    for i in range(3):
        rec.record(_lpn(mav, i))
    rec.begin(tmp_path / "two.tlog")  # closes one
    rec.record(_lpn(mav, 9))
    assert rec.end().frames == 1 and rec.path is None
    rec.record(_lpn(mav, 10))
    assert [m.time_boot_ms for m in read_all(tmp_path / "one.tlog")] == [0, 1, 2]
    assert [m.time_boot_ms for m in read_all(tmp_path / "two.tlog")] == [9]


def test_only_udp_links_can_be_relayed():
    assert relayable("udpin://0.0.0.0:14540") and relayable("udpout://10.0.0.2:14550")
    for url in ("serial:///dev/ttyUSB0:57600", "tcp://1.2.3.4:5760", "udpin://x:70000"):
        assert not relayable(url)
    with pytest.raises(RelayError, match="--tlog needs a udpin"):
        MavlinkRelay("serial:///dev/ttyUSB0", option="--tlog")


class Tap:
    def __init__(self) -> None:
        self.got: list[bytes] = []
        self.lock = threading.Lock()

    def __call__(self, data: bytes) -> None:
        with self.lock:
            self.got.append(data)


def _drain(sock: socket.socket, seconds: float = 0.4) -> list[bytes]:
    out = []
    end = time.monotonic() + seconds
    sock.settimeout(0.1)
    while time.monotonic() < end:
        with contextlib.suppress(TimeoutError):
            out.append(sock.recvfrom(65535)[0])
    return out


@contextlib.contextmanager
def _relay_link(signed: bool):
    """(relay, tap, MAVSDK's socket, the vehicle's socket, the relay's vehicle-side port): a
    started plain relay or signing proxy on udpin, with sockets standing in for both ends."""
    port = free_udp_port()
    tap = Tap()
    url = f"udpin://127.0.0.1:{port}"
    relay = SigningProxy(url, KEY, tap=tap) if signed else MavlinkRelay(url, tap)
    relay.start()
    mavsdk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mavsdk.bind(("127.0.0.1", relay.mavsdk_port))
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    try:
        yield relay, tap, mavsdk, vehicle, port
    finally:
        relay.stop()
        mavsdk.close()
        vehicle.close()


@pytest.mark.parametrize("signed", [False, True])
def test_the_tap_sees_every_frame_both_ways(signed):
    with _relay_link(signed) as (relay, tap, mavsdk, vehicle, port):
        vmav = _mav(key=KEY if signed else None)
        down = [_lpn(vmav, i) for i in range(50)]
        for d in down:
            vehicle.sendto(d, ("127.0.0.1", port))
        got_mavsdk = _drain(mavsdk)
        gcs = _mav(sysid=245)
        up = [bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(gcs))
              for _ in range(20)]
        for u in up:
            mavsdk.sendto(u, ("127.0.0.1", relay._msock.getsockname()[1]))
        got_vehicle = _drain(vehicle)
    assert len(got_mavsdk) == 50 and len(got_vehicle) == 20
    assert tap.got == got_mavsdk + up  # MAVSDK's side of the link, in order
    if not signed:
        assert got_mavsdk == down and got_vehicle == up


@pytest.mark.parametrize("signed", [False, True])
def test_the_uplink_never_waits_behind_a_telemetry_backlog(signed):
    """A relay thread short of CPU finds hundreds of telemetry datagrams queued: MAVSDK's
    setpoint queued behind them goes out after at most DOWNLINK_BATCH of them, not after the
    whole backlog (it waited behind 256, 0.2-0.5 s on a loaded machine, and COM_OF_LOSS_T
    took the vehicle to Hold)."""
    with _relay_link(signed) as (relay, tap, mavsdk, vehicle, port):
        vmav = _mav(key=KEY if signed else None)
        first = _lpn(vmav, 0)  # teaches the relay the vehicle's address
        vehicle.sendto(first, ("127.0.0.1", port))
        assert len(_drain(mavsdk, 0.3)) == 1
        # 100 small datagrams: well inside a default 212992 B receive buffer (net.core.rmem_max)
        backlog = [_lpn(vmav, i) for i in range(1, 101)]
        gcs = _mav(sysid=245)
        setpoint = bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(gcs))
        tap.got.clear()
        with relay._lock:  # the relay thread stalls at its next datagram, as when starved
            for d in backlog:
                vehicle.sendto(d, ("127.0.0.1", port))
            mavsdk.sendto(setpoint, ("127.0.0.1", relay._msock.getsockname()[1]))
            time.sleep(0.2)  # everything is queued in the kernel before the thread goes on
        got_vehicle = _drain(vehicle, 1.0)
        _drain(mavsdk, 0.3)
    assert got_vehicle and len(tap.got) == len(backlog) + 1, len(tap.got)
    position = tap.got.index(setpoint)
    # the thread held one vehicle datagram when it stalled, then serves the uplink every
    # DOWNLINK_BATCH downlink datagrams
    assert position <= DOWNLINK_BATCH + 1, position
