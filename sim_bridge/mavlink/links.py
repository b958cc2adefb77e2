"""MAVLink links: one channel each (sequence numbers, parser, stream schedule, counters, peer).

``UdpLink`` binds loopback by default and sends from one fixed local socket to one partner:
the configured address (``--api-host/--api-port``, ``--gcs-host/--gcs-port``), always.
Datagrams from other addresses are still parsed (PX4 does, which is what signing is for) but
nothing is ever sent to them (counted in ``foreign_datagrams``). With ``partner_any`` the link
follows PX4's ``mavlink_receiver.cpp`` rule instead: the configured address until the first
datagram (from any address while the configured host is loopback, else only after 3 s), then
that source for good. PX4's rule lets whoever speaks first on the host take the link (a
stray heartbeat sent before the ground station's first message redirects all telemetry), so
it is opt-in, for clients that send from a port other than the one they listen on.
``SerialLink`` serves a serial device (radio
modem) with a byte budget of 80 % of the baud rate. Every received message counts against a
flood limit per link.
"""

from __future__ import annotations

import abc
import contextlib
import logging
import socket
import time
from dataclasses import dataclass, field
from typing import Any

from sim_bridge.autopilot import Severity
from sim_bridge.mavlink.dialect import COMP_ID, mavlink
from sim_bridge.mavlink.streams import StreamSchedule

log = logging.getLogger("sim_bridge.mavlink")

MAX_DATAGRAMS_PER_POLL = 256
FLOOD_LIMIT_PER_S = 2000
"""Messages per second and link beyond which further messages are dropped (counted)."""


@dataclass
class LinkStats:
    """Counters of one link (all since start)."""

    rx_bytes: int = 0
    rx_datagrams: int = 0
    rx_messages: int = 0
    bad_frames: int = 0
    unknown_messages: int = 0
    wrong_target: int = 0
    foreign_datagrams: int = 0
    signing_rejected: int = 0
    flood_dropped: int = 0
    handler_errors: int = 0
    bad_setpoints: int = 0
    commands: int = 0
    tx_messages: int = 0
    tx_bytes: int = 0
    tx_dropped: int = 0
    sent_by_name: dict[str, int] = field(default_factory=dict)


class Link(abc.ABC):
    """One MAVLink channel: its own sequence numbers, parser, stream schedule and peer.

    name: "api" | "gcs" | "serial"; sysid: the vehicle's system id; rates_hz: the stream
    profile (``streams.NORMAL_RATES_HZ`` or ``ONBOARD_RATES_HZ``).
    """

    def __init__(self, name: str, sysid: int, rates_hz: dict[str, float]):
        self.name = name
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=COMP_ID)
        self.parser = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=COMP_ID)
        self.parser.robust_parsing = True
        self.streams = StreamSchedule(rates_hz)
        self.stats = LinkStats()
        self._flood_window_s = 0.0
        self._flood_count = 0

    # -- traffic
    def accept_message(self, now_s: float) -> bool:
        """Count a received message against the flood limit; False to drop it."""
        if now_s - self._flood_window_s >= 1.0:
            self._flood_window_s = now_s
            self._flood_count = 0
        self._flood_count += 1
        if self._flood_count > FLOOD_LIMIT_PER_S:
            self.stats.flood_dropped += 1
            return False
        return True

    def parse(self, data: bytes) -> list[Any]:
        """Messages in one chunk of bytes; bad frames come back as MAVLink_bad_data."""
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:  # pymavlink may raise on pathological input even when robust
            self.stats.bad_frames += 1
            self.reset_parser()
            return []
        return msgs

    def reset_parser(self) -> None:
        """Drop any partial frame (UDP: a datagram never continues into the next one)."""
        p = self.parser
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = mavlink.HEADER_LEN_V1 + 2
        p.have_prefix_error = False

    def send(self, msg: Any) -> bool:
        """Pack and transmit one message; False if the link could not take it."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        if not self.write(buf):
            self.stats.tx_dropped += 1
            return False
        self.stats.tx_messages += 1
        self.stats.tx_bytes += len(buf)
        name = msg.get_type()
        self.stats.sent_by_name[name] = self.stats.sent_by_name.get(name, 0) + 1
        return True

    @abc.abstractmethod
    def write(self, buf: bytes) -> bool:
        """Transport hook."""

    @abc.abstractmethod
    def fileno(self) -> int:
        """Descriptor for select()."""

    @abc.abstractmethod
    def read(self) -> list[bytes]:
        """Available input chunks (datagrams or serial bytes)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release the transport."""

    @property
    def datagram(self) -> bool:
        """True if each read chunk is a complete datagram."""
        return False

    def has_budget(self, nbytes: int) -> bool:
        """Whether optional traffic of ``nbytes`` fits the link's bandwidth now."""
        return True


PARTNER_LOCK_DELAY_S = 3.0
"""PX4: a partner off loopback is taken only once the link has run this long [s]."""
UDP_DATA_RATE_B_S = 4_000_000
"""PX4 SITL starts its UDP links with ``-r 4000000`` [bytes/s]."""


class UdpLink(Link):
    """UDP from one fixed local socket to one partner (PX4's rule, see the module docstring).

    remote: the configured partner (host, port); bind: local (host, port), loopback by
    default; partner_any: PX4's first-heard rule instead of the configured partner only;
    clock: seconds, for the 3 s rule.
    """

    def __init__(self, name: str, sysid: int, rates_hz: dict[str, float],
                 remote: tuple[str, int], bind: tuple[str, int] = ("127.0.0.1", 0),
                 clock: Any = time.monotonic, partner_any: bool = False):
        super().__init__(name, sysid, rates_hz)
        self.streams.set_data_rate(UDP_DATA_RATE_B_S)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        with contextlib.suppress(OSError):  # room for bursts (parameter and mission floods)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(bind)
        self.default_remote = remote
        self.remote = remote
        self.peer_heard = False
        self.partner_any = partner_any
        self.partner_locked = False
        self._clock = clock
        self._started_s = clock()
        self.last_source: tuple[str, int] | None = None

    @property
    def local_port(self) -> int:
        """The local UDP port the link sends from."""
        return int(self.sock.getsockname()[1])

    @property
    def datagram(self) -> bool:
        return True

    def fileno(self) -> int:
        return self.sock.fileno()

    def write(self, buf: bytes) -> bool:
        try:
            self.sock.sendto(buf, self.remote)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError as exc:  # e.g. ECONNREFUSED echoed from an earlier ICMP
            log.debug("%s: send to %s failed: %s", self.name, self.remote, exc)
            return False
        return True

    def read(self) -> list[bytes]:
        out = []
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                log.debug("%s: recv error %s", self.name, exc)
                break
            self._note_source(addr)
            self.last_source = addr
            out.append(data)
        return out

    def _note_source(self, addr: tuple[str, int]) -> None:
        """The partner rule (see the module docstring); counts datagrams from others."""
        if not self.partner_any:
            if addr == self.remote or (_is_loopback(addr[0]) and addr[1] == self.remote[1]
                                       and _is_loopback(self.remote[0])):
                self.peer_heard = True
            else:
                self.stats.foreign_datagrams += 1
            return
        if self.partner_locked:
            if addr != self.remote:
                self.stats.foreign_datagrams += 1
            else:
                self.peer_heard = True
            return
        configured_loopback = _is_loopback(self.remote[0])
        if configured_loopback or self._clock() - self._started_s > PARTNER_LOCK_DELAY_S:
            if addr != self.remote:
                log.info("%s: partner is %s:%d", self.name, addr[0], addr[1])
            self.remote = addr
            self.partner_locked = True
            self.peer_heard = True
        else:
            self.stats.foreign_datagrams += 1

    def close(self) -> None:
        self.sock.close()


def _is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8 and "localhost" (PX4 compares with 127.0.0.1)."""
    return host == "localhost" or host.startswith("127.")


class SerialLink(Link):
    """A serial device (radio modem) with a byte budget of 80 % of the baud rate."""

    def __init__(self, name: str, sysid: int, rates_hz: dict[str, float], device: str,
                 baud: int):
        super().__init__(name, sysid, rates_hz)
        import serial  # pyserial; imported here so UDP-only runs do not need a tty layer

        self.port = serial.Serial(device, baudrate=baud, timeout=0, write_timeout=0)
        self.streams.set_data_rate(baud / 20.0)  # PX4 with MAV_x_RATE 0: half the line
        self.bytes_per_s = 0.8 * baud / 10.0
        self._tokens = self.bytes_per_s * 0.1
        self._token_t = time.monotonic()

    def fileno(self) -> int:
        return self.port.fileno()

    def _refill(self) -> None:
        now = time.monotonic()
        self._tokens = min(self.bytes_per_s * 0.25, self._tokens + (now - self._token_t)
                           * self.bytes_per_s)
        self._token_t = now

    def has_budget(self, nbytes: int) -> bool:
        self._refill()
        return self._tokens >= nbytes

    def write(self, buf: bytes) -> bool:
        self._refill()
        try:
            n = self.port.write(buf)
        except Exception as exc:  # serial.SerialTimeoutException / OSError
            log.debug("%s: write failed: %s", self.name, exc)
            return False
        self._tokens -= len(buf)
        return n == len(buf)

    def read(self) -> list[bytes]:
        try:
            n = self.port.in_waiting
            data = self.port.read(n or 1)
        except Exception as exc:
            log.warning("%s: read failed: %s", self.name, exc)
            return []
        return [data] if data else []

    def close(self) -> None:
        self.port.close()


class Outbox:
    """Messages to every link: broadcasts and STATUSTEXT (split into 50-byte chunks).

    links: the endpoint's link list (shared, not copied).
    """

    def __init__(self, links: list[Link]):
        self.links = links
        self._statustext_id = 0

    def broadcast(self, msg: Any) -> None:
        """Send ``msg`` on every link, in link order."""
        for link in self.links:
            link.send(msg)

    def statustext(self, severity: Severity, text: str) -> None:
        """One STATUSTEXT on every link; a text over 50 bytes goes as numbered chunks."""
        log.info("STATUSTEXT [%s] %s", severity.name, text)
        data = text.encode("utf-8", "replace")
        chunks = [data[i:i + 50] for i in range(0, max(len(data), 1), 50)]
        if len(chunks) > 1 and len(chunks[-1]) == 50:
            chunks.append(b"")  # MAVLink: a text of whole chunks ends with an empty one
        msg_id = 0
        if len(chunks) > 1:
            self._statustext_id = self._statustext_id % 65535 + 1
            msg_id = self._statustext_id
        for i, chunk in enumerate(chunks):
            msg = mavlink.MAVLink_statustext_message(int(severity), chunk, msg_id, i)
            for link in self.links:
                link.send(msg)
