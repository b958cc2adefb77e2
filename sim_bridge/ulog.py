"""ULog files of the simulator's flights, as PX4's logger writes them (one per arm..disarm).

The format is PX4's ULog (docs.px4.io "ULog File Format"; PX4 ``src/modules/logger/messages.h``):
a 16-byte header (magic ``ULog`` 0x01 0x12 0x35, version 1, uint64 start timestamp [us]),
then messages of ``uint16 msg_size, uint8 msg_type`` + payload, little-endian: the flag bits
``B`` first (no compat/incompat flags, no appended data), information ``I`` (sys_name,
ver_hw, time_ref_utc: the UTC offset of local time [s], 0), formats ``F``
(``name:type field;...``), then per topic an add-logged ``A`` (multi id 0) and its data ``D``
(timestamp first), and logged strings ``L``.
Timestamps are the vehicle's boot clock (simulation time, microseconds), as PX4's hrt time.

Topics, PX4's field names and frames (local NED m, m/s; quaternion w, x, y, z body FRD ->
NED; degrees and metres AMSL for the global position):
``vehicle_local_position`` (x, y, z, vx, vy, vz, heading [rad]), ``vehicle_attitude`` (q),
``vehicle_global_position`` (lat, lon [deg], alt [m]), ``vehicle_status`` (arming_state:
1 standby, 2 armed, PX4's ARMING_STATE values).

``FlightLogger`` watches the vehicle: a new file at arming, samples at ``rate_hz`` of
simulation time, closed at disarming, under ``<log_dir>/<YYYY-MM-DD>/<HH_MM_SS>.ulg`` (UTC, the
directory layout of PX4 SITL's ``log/``).
"""

from __future__ import annotations

import datetime as dt
import logging
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

log = logging.getLogger("sim_bridge.ulog")

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
HEADER = struct.Struct("<7sBQ")
MSG_HEADER = struct.Struct("<HB")


@dataclass(frozen=True)
class Topic:
    """One logged topic: PX4 name, fields as (ULog type, name) after the timestamp, and the
    struct format of those fields (little-endian, packed)."""

    name: str
    fields: tuple[tuple[str, str], ...]
    pack: str

    def format_text(self) -> str:
        """The ``F`` message body: ``name:uint64_t timestamp;type field;...``."""
        body = "".join(f"{t} {n};" for t, n in (("uint64_t", "timestamp"), *self.fields))
        return f"{self.name}:{body}"


LOCAL_POSITION = Topic("vehicle_local_position", (
    ("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"), ("float", "vy"),
    ("float", "vz"), ("float", "heading")), "<Q7f")
ATTITUDE = Topic("vehicle_attitude", (("float[4]", "q"),), "<Q4f")
GLOBAL_POSITION = Topic("vehicle_global_position", (
    ("double", "lat"), ("double", "lon"), ("float", "alt")), "<Q2df")
STATUS = Topic("vehicle_status", (("uint8_t", "arming_state"),), "<QB")
TOPICS = (LOCAL_POSITION, ATTITUDE, GLOBAL_POSITION, STATUS)


def _msg(msg_type: bytes, payload: bytes) -> bytes:
    return MSG_HEADER.pack(len(payload), msg_type[0]) + payload


def _info(key_type: str, key: str, value: bytes) -> bytes:
    k = f"{key_type} {key}".encode()
    return _msg(b"I", bytes([len(k)]) + k + value)


def _info_str(key: str, value: str) -> bytes:
    v = value.encode()
    return _info(f"char[{len(v)}]", key, v)


class UlogWriter:
    """Writes one ULog file: ``UlogWriter(fh, t0_us, topics, info)``, then ``write(topic,
    t_us, *values)`` and ``log_text(level, t_us, text)``; the caller closes ``fh``.

    info: string information messages (key -> value), e.g. sys_name.
    """

    def __init__(self, fh: BinaryIO, t0_us: int, topics: tuple[Topic, ...] = TOPICS,
                 info: dict[str, str] | None = None):
        self._fh = fh
        self._ids = {t.name: i for i, t in enumerate(topics)}
        self._topics = {t.name: t for t in topics}
        self._packers = {t.name: struct.Struct(t.pack) for t in topics}
        out = [HEADER.pack(MAGIC, VERSION, t0_us),
               _msg(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))]
        for key, value in (info or {}).items():
            out.append(_info_str(key, value))
        out.append(_info("int32_t", "time_ref_utc", struct.pack("<i", 0)))
        for t in topics:
            out.append(_msg(b"F", t.format_text().encode()))
        for t in topics:
            out.append(_msg(b"A", struct.pack("<BH", 0, self._ids[t.name]) + t.name.encode()))
        fh.write(b"".join(out))

    def write(self, topic: str, t_us: int, *values: Any) -> None:
        """One ``D`` sample of ``topic`` at t_us [us boot time] with its fields in order."""
        data = self._packers[topic].pack(int(t_us), *values)
        self._fh.write(_msg(b"D", struct.pack("<H", self._ids[topic]) + data))

    def log_text(self, level: int, t_us: int, text: str) -> None:
        """A logged string (``L``); level 0 (emergency) .. 7 (debug), as ASCII like PX4."""
        self._fh.write(_msg(b"L", struct.pack("<BQ", ord("0") + level, int(t_us))
                            + text.encode()))


SampleFn = Callable[[], dict[str, tuple[Any, ...]]]
"""Returns the values of every topic now: {topic name: field values in order}."""


class FlightLogger:
    """One ULog per arm..disarm in ``log_dir``.

    ``tick(t_s, armed, sample)`` after every physics chunk: t_s simulation time [s], armed
    the vehicle's state, sample a SampleFn (called only when a sample is due). rate_hz:
    samples per simulated second. utc: the wall clock for file names (UTC).
    """

    def __init__(self, log_dir: Path | str, rate_hz: float = 50.0, sys_name: str = "PX4",
                 ver_hw: str = "SITL", utc: Callable[[], dt.datetime] | None = None):
        self.log_dir = Path(log_dir)
        self.period_s = 1.0 / rate_hz
        self.info = {"sys_name": sys_name, "ver_hw": ver_hw}
        self._utc = utc or (lambda: dt.datetime.now(dt.UTC))
        self._fh: BinaryIO | None = None
        self._writer: UlogWriter | None = None
        self._next_s = 0.0
        self.path: Path | None = None
        self.files_written = 0

    @property
    def recording(self) -> bool:
        """Whether a flight is being logged."""
        return self._writer is not None

    def tick(self, t_s: float, armed: bool, sample: SampleFn) -> None:
        """Open at arming, sample while armed, close at disarming."""
        if armed and self._writer is None:
            self._open(t_s)
        if self._writer is None:
            return
        if not armed:
            self._sample(t_s, sample)
            self._writer.log_text(6, int(t_s * 1e6), "Disarmed")
            self.close()
            return
        if t_s >= self._next_s:
            self._sample(t_s, sample)
            self._next_s = t_s + self.period_s

    def close(self) -> None:
        """Close the open file (a flight still armed at shutdown keeps what was logged)."""
        if self._fh is not None:
            self._fh.close()
            log.info("flight log written: %s (%d bytes)", self.path,
                     self.path.stat().st_size if self.path else 0)
            self.files_written += 1
        self._fh = None
        self._writer = None

    def _open(self, t_s: float) -> None:
        now = self._utc()
        folder = self.log_dir / now.strftime("%Y-%m-%d")
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{now.strftime('%H_%M_%S')}.ulg"
        n = 1
        while path.exists():  # two flights within a second
            path = folder / f"{now.strftime('%H_%M_%S')}_{n}.ulg"
            n += 1
        try:
            fh = path.open("xb")
        except OSError as exc:
            log.error("cannot write the flight log %s: %s", path, exc)
            return
        self._fh, self.path = fh, path
        t_us = int(t_s * 1e6)
        self._writer = UlogWriter(fh, t_us, TOPICS, self.info)
        self._writer.log_text(6, t_us, "Armed")
        self._next_s = t_s

    def _sample(self, t_s: float, sample: SampleFn) -> None:
        assert self._writer is not None
        t_us = int(t_s * 1e6)
        for name, values in sample().items():
            self._writer.write(name, t_us, *values)
