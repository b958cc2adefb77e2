"""A MAVLink 2 signing link for MAVSDK, which does not sign (MAVSDK issue 1060).

``SigningProxy`` sits in the GCS process, in its own thread, between MAVSDK and the vehicle
link (UDP both sides):

    MAVSDK  <-udp, loopback->  SigningProxy  <-udp, signed->  vehicle

- Out (MAVSDK -> vehicle): every frame MAVSDK sends is re-packed by pymavlink with its own
  system/component id and sequence number and signed with the key (link id ``link_id``,
  timestamp 10 us since 2015-01-01, at least the wall clock and strictly increasing). Only
  datagrams from MAVSDK's own port are taken, so another local process cannot have its frames
  signed; messages pymavlink's dialect does not know cannot be re-packed and are dropped.
- In (vehicle -> MAVSDK): only frames signed with the key, newer than the last of their stream
  (no replays; a new stream at most 60 s behind), reach MAVSDK, plus RADIO_STATUS unsigned
  (PX4's accept list: the radio modem injects it); they reach MAVSDK re-packed without the
  signature (same ids and sequence; MAVSDK has no key, the proxy checked it). Unsigned, forged
  and replayed frames are dropped and counted (``stats``). The vehicle's address is learnt
  (udpin) from verified frames only, so a forged datagram cannot redirect the link.

It is ``gcs.offboard.mavlink_relay.MavlinkRelay`` (sockets, thread, MAVSDK-port check) with
the two forwarding steps replaced; a ``tap`` (the flight's .tlog, docs/logs.md) sees the frames
MAVSDK sends, before signing, and the verified frames it gets, without their signature.

The key is never logged (``common.mavlink_signing.key_id`` names it). URLs: ``udpin://H:P``
(the proxy listens on H:P for the vehicle, as MAVSDK would) and ``udpout://H:P`` (the proxy
sends to the vehicle at H:P); MAVSDK is given ``udpin://127.0.0.1:<free port>``.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from common.mavlink_signing import (  # noqa: E402
    advance_timestamp,
    install_signing,
    key_id,
    load_key_file,
)
from gcs.offboard.mavlink_relay import MavlinkRelay, RelayError, Tap  # noqa: E402
from gcs.offboard.mavlink_relay import parse_udp_url as _parse_relay_url  # noqa: E402

log = logging.getLogger("gcs.signing_proxy")

UNSIGNED_ACCEPT_LIST = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS})
"""Unsigned frames a ground station still takes from the link (the radio's own reports)."""


class SigningProxyError(RelayError):
    """The URL cannot be proxied or the key cannot be used; the message says which."""


@dataclass
class ProxyStats:
    """Counters since start: frames forwarded each way and frames dropped, by reason."""

    to_vehicle: int = 0
    to_mavsdk: int = 0
    dropped_unsigned: int = 0
    dropped_bad_signature: int = 0
    dropped_replayed: int = 0
    dropped_unknown_outgoing: int = 0
    dropped_foreign_local: int = 0
    bad_frames: int = 0


def parse_udp_url(url: str) -> tuple[str, str, int]:
    """``udpin://H:P`` / ``udpout://H:P`` -> (mode, host, port); SigningProxyError otherwise."""
    try:
        return _parse_relay_url(url, "--signing-key")
    except RelayError as exc:
        raise SigningProxyError(str(exc)) from None


class SigningProxy(MavlinkRelay):
    """Signs MAVSDK's frames to the vehicle, verifies the vehicle's frames to MAVSDK.

    vehicle_url: the link MAVSDK would have used; key: 32 bytes; link_id: this GCS link's
    signing link id (0..255); tap: sees the frames MAVSDK sends and the verified frames it
    gets (gcs.offboard.mavlink_relay). ``start()`` returns the URL to give MAVSDK; ``stop()``
    ends it.
    """

    thread_name = "signing-proxy"

    def __init__(self, vehicle_url: str, key: bytes, link_id: int = 1, tap: Tap | None = None):
        parse_udp_url(vehicle_url)
        super().__init__(vehicle_url, tap, "--signing-key")
        if len(key) != 32:
            raise SigningProxyError("a signing key is 32 bytes")
        self._key = key
        self.link_id = link_id
        self.stats = ProxyStats()
        self._signer = mavlink.MAVLink(None)
        self._verifier = mavlink.MAVLink(None)
        self._verifier.robust_parsing = True
        install_signing(self._signer, self._verifier, key, link_id,
                        lambda _mav, msg_id: msg_id in UNSIGNED_ACCEPT_LIST)
        self._local = mavlink.MAVLink(None)
        self._unsigner = mavlink.MAVLink(None)
        self._local.robust_parsing = True

    def _log_started(self) -> None:
        log.info("signing link: %s://%s:%d <-> MAVSDK %s (key %s, link id %d)", self.mode,
                 self.host, self.port, self.mavsdk_url, key_id(self._key), self.link_id)

    def __enter__(self) -> SigningProxy:
        self.start()
        return self

    def _before_batch(self) -> None:
        advance_timestamp(self._signer)

    def _reset(self, parser: Any) -> None:
        parser.buf = bytearray()
        parser.buf_index = 0
        parser.expected_length = mavlink.HEADER_LEN_V1 + 2
        parser.have_prefix_error = False

    def _from_vehicle(self, data: bytes, addr: tuple[str, int]) -> None:
        v = self._verifier
        self._reset(v)
        replayed0 = getattr(v, "replayed_count", 0)
        try:
            msgs = v.parse_buffer(data) or []
        except Exception:
            self.stats.bad_frames += 1
            return
        for msg in msgs:
            if isinstance(msg, mavlink.MAVLink_bad_data):
                if msg.reason != "Invalid signature":
                    self.stats.bad_frames += 1
                elif getattr(v, "replayed_count", 0) > replayed0:
                    self.stats.dropped_replayed += 1
                    replayed0 = v.replayed_count
                elif msg.data and len(msg.data) > 2 and msg.data[2] & 0x01:
                    self.stats.dropped_bad_signature += 1
                else:
                    self.stats.dropped_unsigned += 1
                continue
            if isinstance(msg, mavlink.MAVLink_unknown):  # pymavlink cannot verify these
                self.stats.bad_frames += 1
                continue
            if not msg.get_signed() and msg.get_msgId() not in UNSIGNED_ACCEPT_LIST:
                self.stats.dropped_unsigned += 1
                continue
            if msg.get_signed() and self.mode == "udpin" and addr != self._vehicle:
                self._vehicle = addr  # learnt from a verified frame only
            u = self._unsigner  # MAVSDK drops signed frames: hand it the verified message plain
            u.srcSystem, u.srcComponent, u.seq = (msg.get_srcSystem(), msg.get_srcComponent(),
                                                  msg.get_seq())
            self.to_mavsdk(bytes(msg.pack(u)))

    def _from_mavsdk(self, data: bytes, addr: tuple[str, int]) -> None:
        p = self._local
        self._reset(p)
        try:
            msgs = p.parse_buffer(data) or []
        except Exception:
            self.stats.bad_frames += 1
            return
        for msg in msgs:
            if isinstance(msg, mavlink.MAVLink_bad_data):
                self.stats.bad_frames += 1
                continue
            if isinstance(msg, mavlink.MAVLink_unknown):
                self.stats.dropped_unknown_outgoing += 1
                continue
            raw = bytes(msg.get_msgbuf())  # what MAVSDK sent, for the tap
            s = self._signer
            s.srcSystem, s.srcComponent, s.seq = (msg.get_srcSystem(), msg.get_srcComponent(),
                                                  msg.get_seq())
            self.to_vehicle(bytes(msg.pack(s)), tapped=raw)


def start_signing_link(url: str, key_file: Path | str | None,
                       tap: Tap | None = None) -> tuple[str, MavlinkRelay | None]:
    """(URL for MAVSDK, relay or None) for the vehicle link ``url``.

    With ``key_file`` a started SigningProxy; else with ``tap`` (a flight's tlog recorder) a
    started plain MavlinkRelay; else no relay and ``url`` itself. The tap sees every frame
    both ways (gcs.offboard.mavlink_relay).
    """
    if key_file is None:
        if tap is None:
            return url, None
        relay = MavlinkRelay(url, tap, "--tlog")
        return relay.start(), relay
    try:
        key, _ts = load_key_file(key_file)
    except ValueError as exc:
        raise SigningProxyError(str(exc)) from None
    proxy = SigningProxy(url, key, tap=tap)
    return proxy.start(), proxy


def signing_link_problem(url: str | None, key_file: Path | str | None) -> str | None:
    """Why ``--signing-key key_file`` cannot sign ``url`` (None: it can, or no key asked for).

    url None means "no MAVLink link" (in-process flights).
    """
    if key_file is None:
        return None
    if url is None:
        return "--signing-key needs a MAVLink link (not --in-process)"
    try:
        parse_udp_url(url)
        load_key_file(key_file)
    except ValueError as exc:
        return str(exc)
    return None


def add_signing_argument(parser: Any) -> None:
    """The ``--signing-key FILE`` option of ``gcs fly``, ``gcs serve`` and ``gcs params``."""
    parser.add_argument(
        "--signing-key", type=Path, default=None, metavar="FILE",
        help="sign the MAVLink link with this key (32 bytes, mode 0600; create one with "
             "`gcs link keygen FILE`); with --sim the simulator gets the same key")
