"""A UDP relay between MAVSDK and the vehicle link, in the GCS process, with frame taps.

MAVSDK hands out no raw frames, so whatever the ground station wants of the wire (the flight's
``.tlog``, MAVLink 2 signing) sits here, between MAVSDK and the vehicle:

    MAVSDK  <-udp, loopback->  MavlinkRelay (own thread)  <-udp->  vehicle

``MavlinkRelay`` forwards datagrams unchanged both ways; a *tap* (``tap(data)``, any callable
taking the bytes) sees every datagram MAVSDK sends and every datagram handed to MAVSDK, in
the relay's thread, and must not block (``gcs.logs.tlog.TlogWriter.record`` queues them for
its own writer thread). ``gcs.offboard.signing_proxy.SigningProxy`` is the same relay with the
two forwarding steps replaced by signing and verification; its tap sees the frames MAVSDK
exchanges (unsigned, verified), never a forged or replayed one.

Only datagrams from MAVSDK's own loopback port are taken from the local side (another local
process cannot inject into the link). URLs: ``udpin://H:P`` (the relay listens on H:P for the
vehicle; the vehicle's address is learnt from what it sends) and ``udpout://H:P`` (the relay
sends to H:P); MAVSDK is given ``udpin://127.0.0.1:<free port>``.
"""

from __future__ import annotations

import contextlib
import logging
import select
import socket
import threading
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

log = logging.getLogger("gcs.mavlink_relay")

RECEIVE_BUFFER_BYTES = 1 << 20
"""Socket receive buffer asked for each side (the kernel may cap it, net.core.rmem_max)."""

UPLINK_BATCH = 64
"""MAVSDK -> vehicle datagrams forwarded per round: all there are, in practice."""
DOWNLINK_BATCH = 8
"""Vehicle -> MAVSDK datagrams forwarded per round before the uplink is looked at again."""
MAX_ROUNDS = 64
"""Rounds per wake-up before the stop flag and the signing timestamp are looked at again."""

Tap = Callable[[bytes], None]
"""Receives one datagram's bytes (one or more MAVLink frames); must not block."""


class RelayError(ValueError):
    """The URL cannot be relayed; the message says why."""


@dataclass
class RelayStats:
    """Datagrams forwarded each way and datagrams refused since start."""

    to_vehicle: int = 0
    to_mavsdk: int = 0
    dropped_foreign_local: int = 0


def parse_udp_url(url: str, option: str = "the relay") -> tuple[str, str, int]:
    """``udpin://H:P`` / ``udpout://H:P`` -> (mode, host, port); RelayError otherwise.

    option names what needs the URL in the message (e.g. ``--signing-key``).
    """
    scheme, sep, rest = url.partition("://")
    host, colon, port_s = rest.rpartition(":")
    if not sep or scheme not in ("udpin", "udpout") or not colon or not host:
        raise RelayError(
            f"{option} needs a udpin://HOST:PORT or udpout://HOST:PORT link, got {url!r}")
    try:
        port = int(port_s)
    except ValueError:
        raise RelayError(f"{url!r}: port must be an integer") from None
    if not 1 <= port <= 65535:
        raise RelayError(f"{url!r}: port must be 1..65535")
    return scheme, host, port


def relayable(url: str) -> bool:
    """Whether ``url`` is a UDP link the relay can sit on (serial and TCP links are not)."""
    try:
        parse_udp_url(url)
    except RelayError:
        return False
    return True


def free_loopback_port() -> int:
    """A UDP port free on 127.0.0.1 now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class MavlinkRelay:
    """Relays MAVSDK <-> vehicle datagrams in a thread; ``tap`` sees both directions.

    vehicle_url: the link MAVSDK would have used (udpin/udpout). ``start()`` returns the URL
    to give MAVSDK; ``stop()`` ends the thread and closes the sockets. ``tap`` may be set or
    replaced while running (it is read once per datagram).
    """

    thread_name = "mavlink-relay"

    def __init__(self, vehicle_url: str, tap: Tap | None = None, option: str = "the relay"):
        self.mode, self.host, self.port = parse_udp_url(vehicle_url, option)
        self.tap = tap
        self.stats: Any = RelayStats()
        self._vsock: socket.socket | None = None
        self._msock: socket.socket | None = None
        self._vehicle: tuple[str, int] | None = None
        self.mavsdk_port = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    @property
    def mavsdk_url(self) -> str:
        """What MAVSDK connects to (valid after start())."""
        return f"udpin://127.0.0.1:{self.mavsdk_port}"

    def start(self) -> str:
        """Open both sockets and start the thread; returns ``mavsdk_url``."""
        vsock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        if self.mode == "udpin":
            vsock.bind((self.host, self.port))
        else:
            vsock.bind(("0.0.0.0" if self.host not in ("127.0.0.1", "localhost")
                        else "127.0.0.1", 0))
            self._vehicle = (self.host, self.port)
        msock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        msock.bind(("127.0.0.1", 0))
        for s in (vsock, msock):
            s.setblocking(False)
            with contextlib.suppress(OSError):  # absorb bursts while the thread waits for the GIL
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        self._vsock, self._msock = vsock, msock
        self.mavsdk_port = free_loopback_port()
        self._thread = threading.Thread(target=self._run, name=self.thread_name, daemon=True)
        self._thread.start()
        self._log_started()
        return self.mavsdk_url

    def _log_started(self) -> None:
        log.info("MAVLink relay: %s://%s:%d <-> MAVSDK %s", self.mode, self.host, self.port,
                 self.mavsdk_url)

    def stop(self) -> None:
        """Stop the thread and close the sockets; logs the counters."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        for s in (self._vsock, self._msock):
            if s is not None:
                s.close()
        log.info("%s counters: %s", self.thread_name, asdict(self.stats))

    def __enter__(self) -> MavlinkRelay:
        self.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def counters(self) -> dict[str, int]:
        """A copy of ``stats`` as a dict (thread-safe)."""
        with self._lock:
            return asdict(self.stats)

    # -- the thread
    def _before_batch(self) -> None:
        """Called once per select wake-up (the signing proxy advances its timestamp)."""

    def _run(self) -> None:
        assert self._vsock is not None and self._msock is not None
        while not self._stop.is_set():
            try:
                select.select([self._vsock, self._msock], [], [], 0.1)
            except (OSError, ValueError):
                return
            self._before_batch()
            # The uplink first, and again after every few downlink datagrams: setpoints and
            # commands are a few per tick, telemetry hundreds a second. Served in batches of
            # 256 downlink datagrams, a relay thread short of CPU held MAVSDK's setpoints
            # behind its telemetry backlog for 0.2-0.5 s while telemetry kept flowing, and the
            # vehicle's COM_OF_LOSS_T (0.5 s) took it to Hold (tests/test_signing_flight.py).
            for _ in range(MAX_ROUNDS):
                up = self._serve(self._msock, UPLINK_BATCH)
                down = self._serve(self._vsock, DOWNLINK_BATCH)
                if up < 0 or down < 0 or up + down == 0:
                    break

    def _serve(self, sock: socket.socket, limit: int) -> int:
        """Forward up to ``limit`` datagrams waiting on ``sock``; how many were forwarded.

        -1 when the socket reported an error instead: closed, or an ICMP refusal left by an
        earlier send to a peer that was not listening (ECONNREFUSED); the caller ends the round
        and the next ``select`` decides.
        """
        for n in range(limit):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return n
            except OSError:
                return -1
            with self._lock:
                if sock is self._vsock:
                    self._from_vehicle(data, addr)
                elif addr != ("127.0.0.1", self.mavsdk_port):
                    self.stats.dropped_foreign_local += 1
                else:
                    self._from_mavsdk(data, addr)
        return limit

    def _from_vehicle(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.mode == "udpin" and addr != self._vehicle:
            self._vehicle = addr
        self.to_mavsdk(data)

    def _from_mavsdk(self, data: bytes, addr: tuple[str, int]) -> None:
        self.to_vehicle(data)

    def to_mavsdk(self, buf: bytes) -> None:
        """Hand ``buf`` to MAVSDK (and the tap)."""
        self._send(self._msock, buf, ("127.0.0.1", self.mavsdk_port))
        self.stats.to_mavsdk += 1
        self._tap(buf)

    def to_vehicle(self, buf: bytes, tapped: bytes | None = None) -> None:
        """Send ``buf`` to the vehicle (once its address is known); the tap gets ``tapped``
        (what MAVSDK sent, before signing) or ``buf``."""
        if self._vehicle is None:
            return  # udpin: the vehicle has not been heard yet
        self._send(self._vsock, buf, self._vehicle)
        self.stats.to_vehicle += 1
        self._tap(buf if tapped is None else tapped)

    def _tap(self, buf: bytes) -> None:
        tap = self.tap
        if tap is not None:
            try:
                tap(buf)
            except Exception:  # a recorder's fault must never stop the link
                log.exception("relay tap failed; recording stopped")
                self.tap = None

    @staticmethod
    def _send(sock: socket.socket | None, buf: bytes, addr: tuple[str, int]) -> None:
        if sock is None:
            return
        try:
            sock.sendto(buf, addr)
        except OSError as exc:
            log.debug("relay: send to %s failed: %s", addr, exc)
