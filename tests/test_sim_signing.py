"""MAVLink 2 signing in the simulator, as PX4 (PR 25284): with a key every message it sends is
signed, and it handles only frames signed with the key and newer than the last of their stream,
or PX4's unsigned accept list; SETUP_SIGNING provisions a key (stored 0600). Driven by a
pymavlink peer (pymavlink's own signing) against a real ``python -m sim_bridge`` process.
"""

from __future__ import annotations

import json
import re
import stat
import time

import pytest
from bridge_fixtures import MavPeer, running_bridge

from common.mavlink_signing import create_key_file, is_signed_frame, load_key_file, timestamp_now
from sim_bridge.mavlink import mavlink

pytestmark = pytest.mark.mavlink
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


def _sign(peer: MavPeer, key: bytes | None, link_id: int = 7) -> None:
    """pymavlink signing on the peer's sender and parser (None: off)."""
    for mav in (peer.mav, peer.parser):
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = key is not None
        mav.signing.link_id = link_id
        mav.signing.timestamp = timestamp_now()


def _armed(peer: MavPeer) -> bool:
    hb = peer.wait_for("HEARTBEAT", 2.5, lambda m: m.get_srcSystem() == 1)
    assert hb is not None, "no (verifiable) heartbeat"
    return bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def _arm_raw(peer: MavPeer, value: float) -> bytes:
    buf = mavlink.MAVLink_command_long_message(1, 1, ARM, 0, value, 0, 0, 0, 0, 0, 0).pack(
        peer.mav)
    peer.mav.seq = (peer.mav.seq + 1) % 256
    peer.send_raw(buf)
    peer.last_sent_t = time.monotonic()
    return bytes(buf)


def _first_datagram(peer: MavPeer) -> bytes:
    peer.sock.settimeout(5.0)
    try:
        raw, peer.remote = peer.sock.recvfrom(65535)
    finally:
        peer.sock.settimeout(0.05)
    return raw


def _counters(log: str, link: str) -> dict:
    m = re.findall(rf"link {link} counters: (\{{.*\}})", log)
    assert m, log[-2000:]
    return json.loads(m[-1])


def test_signed_vehicle_refuses_unsigned_forged_and_replayed_commands(tmp_path):
    key_file = tmp_path / "vehicle.key"
    key = create_key_file(key_file)
    with running_bridge("--signing-key", str(key_file)) as bridge:
        peer = MavPeer(bridge.gcs_port)
        try:
            raw = _first_datagram(peer)
            assert is_signed_frame(raw), "the vehicle must sign what it sends"
            _sign(peer, key)
            assert peer.wait_for("HEARTBEAT", 5) is not None
            assert peer.parser.signing.goodsig_count > 0
            # unsigned, then signed with the wrong key: ignored (no ACK, still disarmed)
            _sign(peer, None)
            peer.parser.signing.secret_key = key
            _arm_raw(peer, 1)
            _sign(peer, bytes(32 * [7]), link_id=7)
            peer.parser.signing.secret_key = key
            _arm_raw(peer, 1)
            # a forged frame with a far-future timestamp must not poison the stream
            peer.mav.signing.timestamp = timestamp_now() + 10**9
            _arm_raw(peer, 1)
            assert peer.wait_for("COMMAND_ACK", 1.5, since=peer.last_sent_t) is None
            assert not _armed(peer)
            # signed with the key: obeyed (the control)
            _sign(peer, key)
            ack = peer.command(ARM, 1)
            assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
            assert _armed(peer)
            # a captured signed DISARM, then ARM again, then the DISARM replayed: refused
            disarm = _arm_raw(peer, 0)
            assert peer.wait_for("COMMAND_ACK", 2, since=peer.last_sent_t).result == 0
            assert not _armed(peer)
            assert peer.command(ARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
            peer.send_raw(disarm)
            peer.last_sent_t = time.monotonic()
            assert peer.wait_for("COMMAND_ACK", 1.5, since=peer.last_sent_t) is None
            assert _armed(peer), "a replayed DISARM acted"
            # PX4's accept list: RADIO_STATUS passes unsigned
            _sign(peer, None)
            peer.parser.signing.secret_key = key
            peer.send(mavlink.MAVLink_radio_status_message(200, 190, 100, 50, 40, 0, 0))
            time.sleep(0.3)
            _sign(peer, key)
            assert peer.command(ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED
        finally:
            peer.close()
        bridge.stop()
        c = _counters(bridge.log_text(), "gcs")
    assert c["signing_rejected"] == 4, c  # unsigned, wrong key, future-forged, replayed


def test_setup_signing_provisions_a_key_then_only_signed_commands_act(tmp_path):
    key_file = tmp_path / "provisioned.key"
    with running_bridge("--signing-key", str(key_file)) as bridge:
        peer = MavPeer(bridge.gcs_port)
        try:
            raw = _first_datagram(peer)
            assert not is_signed_frame(raw), "no key yet: nothing is signed"
            assert peer.wait_for("HEARTBEAT", 5) is not None
            key = bytes(range(1, 33))
            peer.send(mavlink.MAVLink_setup_signing_message(1, 1, key, timestamp_now()))
            _sign(peer, key)
            assert peer.wait_for("HEARTBEAT", 3) is not None
            assert peer.parser.signing.goodsig_count > 0, "heartbeats not signed with the key"
            _sign(peer, None)
            peer.parser.signing.secret_key = key
            _arm_raw(peer, 1)
            assert peer.wait_for("COMMAND_ACK", 1.5, since=peer.last_sent_t) is None
            # a new key sent unsigned is refused: the old key still holds
            peer.send(mavlink.MAVLink_setup_signing_message(1, 1, bytes(32 * [9]), 1))
            time.sleep(0.3)
            _sign(peer, key)
            assert peer.wait_for("HEARTBEAT", 3) is not None
            assert peer.command(ARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
            assert peer.command(ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED
        finally:
            peer.close()
    assert load_key_file(key_file)[0] == key
    assert stat.S_IMODE(key_file.stat().st_mode) == 0o600


async def _until(predicate, timeout_s: float, step_s: float = 0.05) -> bool:
    """Poll ``predicate`` every step_s until it holds or timeout_s [s] passed."""
    import asyncio

    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / step_s) + 1):
        if predicate() or time.monotonic() > deadline:
            break
        await asyncio.sleep(step_s)
    return bool(predicate())


async def test_gcs_serve_sim_with_a_signing_key_flies_the_embedded_simulator_signed(tmp_path):
    """`gcs serve --sim --signing-key FILE` (serve_cmd.signed_sim_flight): the embedded
    simulator gets the key (MAV_SIGN_CFG 1: it handles only signed commands) and the web
    app's MAVSDK reaches it through a SigningProxy, so its heartbeat verifies and its arm is
    accepted; nothing is dropped; the key appears in no counter or URL."""
    import asyncio

    from gcs.cli.serve_cmd import signed_sim_flight
    from gcs.web.settings import WebSettings

    key_file = tmp_path / "link.key"
    key = create_key_file(key_file)
    flight = signed_sim_flight(key_file)(WebSettings(sim=True))
    assert flight.sim is not None and flight.sim.signed
    await flight.start()
    try:
        assert flight.sim.running, flight.sim.exit_reason()
        assert flight.url and flight.url != flight.sim._proc.url  # MAVSDK talks to the proxy
        vehicle = flight.vehicle
        t0 = time.monotonic()
        assert await _until(lambda: flight.connected_once, 20.0), flight.connect_error
        armed_at = None
        while armed_at is None and time.monotonic() - t0 < 40.0:  # preflight: EKF, GPS
            try:
                await vehicle.arm()
                armed_at = time.monotonic()
            except Exception:  # VehicleError while the simulator's preflight is not ready
                await asyncio.sleep(0.5)
        assert armed_at is not None, "a signed arm was never accepted"
        assert await _until(lambda: vehicle.snapshot().armed, 3.0)
        await vehicle.disarm()
        c = flight.sim.signing_counters()
        assert c["to_vehicle"] > 10 and c["to_mavsdk"] > 50, c
        assert c["dropped_unsigned"] == c["dropped_bad_signature"] == c["dropped_replayed"] == 0
        assert key.hex() not in json.dumps(c) + flight.url
    finally:
        await flight.stop()
    assert not flight.sim.running


def test_gcs_serve_sim_signing_key_cli_arms_the_signed_embedded_simulator(tmp_path):
    """`gcs serve --sim --signing-key FILE` end to end: the server starts, its link to the
    signed simulator comes up, and an arm from the web API is believed (200: telemetry shows
    armed), which a MAV_SIGN_CFG 1 vehicle only does for a signed command. The key is in no
    output and no API answer."""
    import os
    import queue
    import signal
    import subprocess
    import sys
    import threading
    from urllib.parse import urlsplit

    import httpx

    key_file = tmp_path / "link.key"
    key = create_key_file(key_file)
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli.main", "serve", "--sim", "--signing-key", str(key_file),
         "--port", "0", "--missions", str(tmp_path / "missions")],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout or ()],
                     daemon=True).start()
    try:
        printed, url = [], None
        deadline = time.monotonic() + 30.0
        while url is None and time.monotonic() < deadline and proc.poll() is None:
            try:
                printed.append(lines.get(timeout=0.5))
            except queue.Empty:
                continue
            m = re.search(r"(http://\S+#token=\S+)", printed[-1])
            url = m.group(1) if m else None
        assert url is not None, printed
        assert "signed MAVLink link" in "".join(printed)
        parts = urlsplit(url)
        http = httpx.Client(base_url=f"{parts.scheme}://{parts.netloc}", timeout=10.0,
                            headers={"Authorization": "Bearer "
                                     + parts.fragment.removeprefix("token=")})
        state: dict = {}
        deadline = time.monotonic() + 40.0
        while time.monotonic() < deadline:
            state = http.get("/api/vehicle/state").json()
            if state["link"]["state"] == "ok":
                break
            time.sleep(0.5)
        assert state["link"]["state"] == "ok", state
        r = None
        while time.monotonic() < deadline + 30.0:  # the simulator's preflight (EKF, GPS)
            r = http.post("/api/vehicle/arm")
            if r.status_code == 200:
                break
            time.sleep(1.0)
        assert r is not None and r.status_code == 200, r.text if r is not None else None
        assert key.hex() not in json.dumps(http.get("/api/vehicle/state").json())
        assert key.hex() not in "".join(printed)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
