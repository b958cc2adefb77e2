"""gcs.offboard.signing_proxy on loopback sockets: a pymavlink "vehicle" with the key on one
side, a plain socket standing in for MAVSDK on the other. Replayed, old, unsigned and forged
frames never reach MAVSDK (each counted by reason); MAVSDK's frames leave signed; frames from
any local port but MAVSDK's are not signed for anyone; key files are 0600 and checked."""

from __future__ import annotations

import contextlib
import os
import socket
import stat
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from common.mavlink_signing import (  # noqa: E402
    SigningKeyError,
    create_key_file,
    is_signed_frame,
    load_key_file,
    timestamp_now,
)
from gcs.offboard.signing_proxy import SigningProxy, signing_link_problem  # noqa: E402
from gcs.sim_launcher import free_udp_port  # noqa: E402

KEY = bytes(range(32))


def _signed_mav(key: bytes | None, sysid: int = 1, compid: int = 1, link_id: int = 0,
                timestamp: int | None = None):
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = timestamp_now() if timestamp is None else timestamp
    return mav


def _hb(mav) -> bytes:
    buf = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return bytes(buf)


@pytest.fixture
def proxied():
    port = free_udp_port()
    proxy = SigningProxy(f"udpin://127.0.0.1:{port}", KEY)
    proxy.start()
    mavsdk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mavsdk.bind(("127.0.0.1", proxy.mavsdk_port))
    mavsdk.settimeout(0.3)
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    vehicle.settimeout(0.3)
    try:
        yield proxy, vehicle, mavsdk, ("127.0.0.1", port)
    finally:
        proxy.stop()
        mavsdk.close()
        vehicle.close()


def _drain(sock: socket.socket, seconds: float = 0.4) -> list[bytes]:
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        with contextlib.suppress(TimeoutError):
            out.append(sock.recvfrom(65535)[0])
    return out


def test_only_fresh_verified_frames_reach_mavsdk(proxied):
    proxy, vehicle, mavsdk, proxy_addr = proxied
    good = _signed_mav(KEY)
    first = _hb(good)
    vehicle.sendto(first, proxy_addr)
    vehicle.sendto(_hb(good), proxy_addr)
    got = _drain(mavsdk)
    assert len(got) == 2 and not any(is_signed_frame(b) for b in got)  # plain to MAVSDK
    vehicle.sendto(first, proxy_addr)  # replayed: same stream, older timestamp
    old = _signed_mav(KEY, compid=2, timestamp=timestamp_now() - 6_100_000)  # 61 s ago
    vehicle.sendto(_hb(old), proxy_addr)
    vehicle.sendto(_hb(_signed_mav(None)), proxy_addr)  # unsigned
    vehicle.sendto(_hb(_signed_mav(bytes(32 * [1]))), proxy_addr)  # wrong key
    radio = mavlink.MAVLink_radio_status_message(200, 190, 100, 50, 40, 0, 0).pack(
        _signed_mav(None, sysid=51, compid=68))
    vehicle.sendto(bytes(radio), proxy_addr)  # PX4's accept list: passes unsigned
    got = _drain(mavsdk)
    assert len(got) == 1 and got[0][7:10] == bytes([109, 0, 0]), got  # RADIO_STATUS only
    c = proxy.counters()
    assert (c["dropped_replayed"], c["dropped_unsigned"], c["dropped_bad_signature"]) == \
        (2, 1, 1), c
    assert c["to_mavsdk"] == 3


def test_mavsdk_frames_leave_signed_and_strangers_are_not_signed(proxied):
    proxy, vehicle, mavsdk, proxy_addr = proxied
    vehicle.sendto(_hb(_signed_mav(KEY)), proxy_addr)  # the vehicle is learnt from this
    _drain(mavsdk)
    gcs = _signed_mav(None, sysid=245, compid=190)
    cmd = mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(gcs)
    mavsdk.sendto(bytes(cmd), ("127.0.0.1", proxy._msock.getsockname()[1]))
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind(("127.0.0.1", 0))
    stranger.sendto(bytes(cmd), ("127.0.0.1", proxy._msock.getsockname()[1]))
    stranger.close()
    got = _drain(vehicle)
    assert len(got) == 1 and is_signed_frame(got[0])
    checker = _signed_mav(KEY)
    checker.robust_parsing = True
    msgs = checker.parse_buffer(got[0])
    assert msgs and msgs[0].get_type() == "COMMAND_LONG" and msgs[0].get_signed()
    assert (msgs[0].get_srcSystem(), msgs[0].get_srcComponent()) == (245, 190)
    assert proxy.counters()["dropped_foreign_local"] == 1


def test_key_files_are_0600_checked_and_never_overwritten(tmp_path):
    path = tmp_path / "k.key"
    key = create_key_file(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and len(key) == 32
    assert load_key_file(path) == (key, 0)
    with pytest.raises(SigningKeyError, match="exists"):
        create_key_file(path)
    path.chmod(0o644)
    with pytest.raises(SigningKeyError, match="chmod 600"):
        load_key_file(path)
    short = tmp_path / "short.key"
    short.write_bytes(b"x" * 5)
    short.chmod(0o600)
    assert "32 bytes" in signing_link_problem("udpin://127.0.0.1:14540", short)
    path.chmod(0o600)
    assert "udpin" in signing_link_problem("serial:///dev/ttyUSB0:57600", path)
    assert signing_link_problem(None, path) is not None
    assert signing_link_problem("udpout://127.0.0.1:14540", path) is None
