"""The vehicle's flight logs over MAVLink, as PX4's ``MavlinkLogHandler`` serves them.

PX4 ``src/modules/mavlink/mavlink_log_handler.cpp`` (the LogListHelper version), per link:
- LOG_REQUEST_LIST(start, end): the log directory is scanned once into a list (kept until
  LOG_REQUEST_END or LOG_ERASE; a request with ``end - start`` beyond the list's count
  rescans). Ids are 0-based in list order (here: oldest first, by path
  ``<YYYY-MM-DD>/<HH_MM_SS>.ulg``); the range is clamped to the list; one LOG_ENTRY per id
  with ``size`` [bytes] and ``time_utc`` [s since the epoch, the file's mtime] as scanned,
  ``num_logs`` = the count and ``last_log_num`` = the last id of the range. With no logs one
  LOG_ENTRY(id 0, num_logs 0, last_log_num 0, size 0) says so.
- LOG_REQUEST_DATA(id, ofs, count): ignored without a list or for an unknown id; else LOG_DATA
  of at most 90 bytes each from ``ofs``, ``count`` bytes or up to the listed size, the last
  one shorter (a request at or past the end gets one LOG_DATA with count 0). A new request
  replaces the one being sent.
- LOG_REQUEST_END: forget the list. LOG_ERASE: forget it and delete every log (except the one
  being written: the simulator keeps logging the flight in progress).
- Rate: PX4 sends while the link's transmit buffer has room; here at most
  ``MESSAGES_PER_SERVICE`` messages per link per endpoint iteration (a few hundred kB/s on
  UDP) and only within a serial link's bandwidth (``Link.has_budget``).

The room also runs the ``sim_bridge.ulog.FlightLogger`` that writes those logs (one ULog per
arm..disarm, ``tick`` after the physics), so ``python -m sim_bridge --log-dir DIR`` serves the
simulator's own flights.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from contract.frames import yaw_of
from contract.geodetic import GeodeticOrigin, ned_to_geodetic
from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link
from sim_bridge.ulog import FlightLogger

log = logging.getLogger("sim_bridge.mavlink")

Handler = Callable[[Link, Any, float], None]

LOG_DATA_LEN = 90
"""Bytes of log in one LOG_DATA (MAVLINK_MSG_LOG_DATA_FIELD_DATA_LEN)."""
MESSAGES_PER_SERVICE = 24
LOG_FRAME_BYTES = 12 + 97
"""A LOG_DATA frame on the wire (MAVLink 2 header + checksum + payload) [bytes]."""
ARMING_STATE_STANDBY, ARMING_STATE_ARMED = 1, 2


@dataclass
class LogEntry:
    """One listed log: file, size [bytes] and time [s since the epoch] as scanned."""

    path: Path
    size: int
    time_utc: int


@dataclass
class _Session:
    """PX4's LogListHelper: one link's list and transfer in progress."""

    entries: list[LogEntry]
    status: str = "idle"  # idle | listing | sending
    next_entry: int = 0
    last_entry: int = 0
    index: int | None = None
    offset: int = 0
    remaining: int = 0
    fh: BinaryIO | None = field(default=None, repr=False)

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()
            self.fh = None


class LogHandler:
    """LOG_* requests over the ULog files in ``log_dir`` (a temp directory when None), and the
    flight logger writing them. ``tick(now)`` after the physics, ``service(link)`` per link."""

    def __init__(self, core: Any, autopilot: Any, origin: GeodeticOrigin,
                 log_dir: Path | str | None = None):
        self.core = core
        self.autopilot = autopilot
        self.origin = origin
        self._log_dir = Path(log_dir) if log_dir is not None else None
        self._logger: FlightLogger | None = None
        self._sessions: dict[str, _Session] = {}

    @property
    def log_dir(self) -> Path:
        """The log directory (a new temp directory is made on first use when none was
        given)."""
        if self._log_dir is None:
            self._log_dir = Path(tempfile.mkdtemp(prefix="sim_bridge-logs-"))
        return self._log_dir

    @property
    def flight_logger(self) -> FlightLogger:
        """The ULog writer (made on first use)."""
        if self._logger is None:
            self._logger = FlightLogger(self.log_dir)
            log.info("flight logs in %s", self.log_dir)
        return self._logger

    def handlers(self) -> dict[int, Handler]:
        """The messages this room takes."""
        m = mavlink
        return {
            m.MAVLINK_MSG_ID_LOG_REQUEST_LIST: self._on_request_list,
            m.MAVLINK_MSG_ID_LOG_REQUEST_DATA: self._on_request_data,
            m.MAVLINK_MSG_ID_LOG_REQUEST_END: self._on_request_end,
            m.MAVLINK_MSG_ID_LOG_ERASE: self._on_erase,
        }

    # -- the logs
    def scan(self) -> list[LogEntry]:
        """The ULog files in the log directory, oldest first (by path)."""
        out: list[LogEntry] = []
        if self._log_dir is None:
            return out
        for p in sorted(self._log_dir.glob("*/*.ulg")):
            try:
                st = p.stat()
            except OSError:
                continue
            out.append(LogEntry(p, int(st.st_size), int(st.st_mtime)))
        return out

    def tick(self, now: float) -> None:
        """Let the flight logger open, sample or close the flight's ULog."""
        armed = bool(self.autopilot.armed)
        if self._logger is None and not armed:
            return
        self.flight_logger.tick(float(self.core.t_s), bool(self.autopilot.armed), self._sample)

    def close(self) -> None:
        """Close the flight log being written and any file being sent."""
        if self._logger is not None:
            self._logger.close()
        for s in self._sessions.values():
            s.close()
        self._sessions.clear()

    def _sample(self) -> dict[str, tuple[Any, ...]]:
        est = self.core.estimate
        p, v, q = est.pos_ned_m, est.vel_ned_m_s, est.q_wxyz
        qt = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        lat, lon, alt = ned_to_geodetic(self.origin, float(p[0]), float(p[1]), float(p[2]))
        armed = bool(self.autopilot.armed)
        return {
            "vehicle_local_position": (float(p[0]), float(p[1]), float(p[2]), float(v[0]),
                                       float(v[1]), float(v[2]), yaw_of(qt)),
            "vehicle_attitude": qt,
            "vehicle_global_position": (lat, lon, alt),
            "vehicle_status": (ARMING_STATE_ARMED if armed else ARMING_STATE_STANDBY,),
        }

    # -- the protocol
    def _on_request_list(self, link: Link, msg: Any, now: float) -> None:
        s = self._sessions.get(link.name)
        if s is not None:
            s.status = "idle"
            if msg.end - msg.start > len(s.entries):  # a new request: rescan
                s.close()
                s = None
        if s is None:
            s = _Session(self.scan())
            self._sessions[link.name] = s
        count = len(s.entries)
        if count:
            s.next_entry = msg.start if msg.start < count else count - 1
            s.last_entry = msg.end if msg.end < count else count - 1
        s.status = "listing"

    def _on_request_data(self, link: Link, msg: Any, now: float) -> None:
        s = self._sessions.get(link.name)
        if s is None or msg.id >= len(s.entries):
            return
        s.status = "idle"
        if s.index != msg.id:
            s.close()
            s.index = msg.id
            try:
                s.fh = s.entries[msg.id].path.open("rb")
            except OSError as exc:
                log.warning("log %d: cannot open %s: %s", msg.id, s.entries[msg.id].path, exc)
        size = s.entries[msg.id].size
        s.offset = msg.ofs
        s.remaining = min(max(0, size - msg.ofs), msg.count)
        s.status = "sending"

    def _on_request_end(self, link: Link, msg: Any, now: float) -> None:
        s = self._sessions.pop(link.name, None)
        if s is not None:
            s.close()

    def _on_erase(self, link: Link, msg: Any, now: float) -> None:
        self._on_request_end(link, msg, now)
        fl = self._logger
        writing = fl.path if fl is not None and fl.recording else None
        for e in self.scan():
            if e.path != writing:
                try:
                    e.path.unlink()
                except OSError as exc:
                    log.warning("LOG_ERASE: cannot delete %s: %s", e.path, exc)

    def service(self, link: Link) -> None:
        """Send what the link's request asks for, a bounded amount per call."""
        s = self._sessions.get(link.name)
        if s is None:
            return
        for _ in range(MESSAGES_PER_SERVICE):
            if s.status == "idle" or not link.has_budget(LOG_FRAME_BYTES):
                return
            if s.status == "listing":
                self._send_entry(link, s)
            else:
                self._send_data(link, s)

    def _send_entry(self, link: Link, s: _Session) -> None:
        count = len(s.entries)
        e = s.entries[s.next_entry] if s.next_entry < count else None
        link.send(mavlink.MAVLink_log_entry_message(
            s.next_entry, count, s.last_entry, e.time_utc if e else 0, e.size if e else 0))
        if s.next_entry >= s.last_entry:
            s.status = "idle"
        else:
            s.next_entry += 1

    def _send_data(self, link: Link, s: _Session) -> None:
        n = min(s.remaining, LOG_DATA_LEN)
        data = b""
        if s.fh is not None and n > 0:
            try:
                s.fh.seek(s.offset)
                data = s.fh.read(n)
            except OSError:
                data = b""
        assert s.index is not None
        link.send(mavlink.MAVLink_log_data_message(
            s.index, s.offset, len(data), data.ljust(LOG_DATA_LEN, b"\0")))
        s.offset += len(data)
        s.remaining -= len(data)
        if len(data) < LOG_DATA_LEN or s.remaining == 0:
            s.status = "idle"
