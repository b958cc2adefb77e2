"""MAVLink telemetry logs (``.tlog``), written from the GCS's relay without blocking it.

The format is pymavlink's (``mavutil.mavlogfile``, what MAVProxy and QGroundControl write and
``mavlogdump.py``/MAVExplorer read): for every MAVLink frame, a big-endian uint64 of
microseconds since the Unix epoch (the time the frame passed the GCS), then the frame's bytes
as on the wire (v1 or v2, with its checksum; a signature if it had one).

``TlogWriter.record(datagram)`` is called from the relay's thread for every datagram either
way (gcs.offboard.mavlink_relay): it stamps the time and puts the bytes on a bounded queue,
never waiting; a writer thread splits datagrams into frames and writes them, flushing when
the queue runs empty (so a crash keeps what was flown up to the last idle moment).
``TlogRecorder`` is a tap that records into one flight's writer at a time (the web server
keeps one link across flights).
"""

from __future__ import annotations

import logging
import queue
import struct
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

log = logging.getLogger("gcs.logs.tlog")

STAMP = struct.Struct(">Q")
MAVLINK_V1_STX, MAVLINK_V2_STX = 0xFE, 0x55 + 0xA8  # 0xFE, 0xFD
V1_OVERHEAD, V2_OVERHEAD, SIGNATURE_LEN = 8, 12, 13
MAX_QUEUE = 50_000
"""Datagrams waiting for the writer at most (minutes of a 57600-baud link, seconds of a burst
on loopback); beyond it datagrams are dropped and counted."""


def split_frames(data: bytes) -> Iterator[bytes]:
    """The MAVLink v1/v2 frames in one datagram, by their length fields (no checksum check:
    the tlog keeps what was on the wire). Bytes before a start marker are skipped; a frame cut
    short at the end is dropped."""
    i, n = 0, len(data)
    while i < n:
        stx = data[i]
        if stx == MAVLINK_V2_STX and i + 3 <= n:
            size = V2_OVERHEAD + data[i + 1] + (SIGNATURE_LEN if data[i + 2] & 0x01 else 0)
        elif stx == MAVLINK_V1_STX and i + 2 <= n:
            size = V1_OVERHEAD + data[i + 1]
        else:
            i += 1
            continue
        if i + size > n:
            return
        yield data[i:i + size]
        i += size


@dataclass
class TlogStats:
    """What a writer did: frames and bytes written, datagrams dropped (queue full)."""

    frames: int = 0
    bytes: int = 0
    dropped_datagrams: int = 0


class TlogWriter:
    """Writes one ``.tlog`` at ``path`` (parent directories created) from a writer thread.

    clock: seconds since the epoch (time.time). ``record`` is safe from any thread and never
    blocks; ``close()`` writes what is queued, closes the file and returns the stats.
    """

    def __init__(self, path: Path | str, clock: Callable[[], float] = time.time,
                 max_queue: int = MAX_QUEUE):
        self.path = Path(path)
        self.stats = TlogStats()
        self._clock = clock
        self._queue: queue.Queue[tuple[int, bytes] | None] = queue.Queue(max_queue)
        self._thread: threading.Thread | None = None
        self._closed = False

    def start(self) -> TlogWriter:
        """Create the file and start the writer thread; returns self."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = self.path.open("wb")
        self._thread = threading.Thread(target=self._run, args=(fh,), name="tlog-writer",
                                        daemon=True)
        self._thread.start()
        return self

    def record(self, data: bytes) -> None:
        """Queue one datagram, stamped now (the relay's tap)."""
        if self._closed:
            return
        try:
            self._queue.put_nowait((round(self._clock() * 1e6), bytes(data)))
        except queue.Full:
            self.stats.dropped_datagrams += 1

    def close(self, timeout_s: float = 5.0) -> TlogStats:
        """Write what is queued, close the file; returns the stats (idempotent)."""
        if not self._closed:
            self._closed = True
            if self._thread is not None:
                self._queue.put(None)
                self._thread.join(timeout_s)
            if self.stats.dropped_datagrams:
                log.warning("%s: %d datagrams dropped (writer behind)", self.path,
                            self.stats.dropped_datagrams)
        return self.stats

    def counters(self) -> dict[str, int]:
        """The stats as a dict."""
        return asdict(self.stats)

    def _run(self, fh) -> None:
        try:
            while True:
                try:
                    item = self._queue.get(timeout=0.5)
                except queue.Empty:
                    fh.flush()
                    continue
                if item is None:
                    break
                t_us, data = item
                stamp = STAMP.pack(t_us)
                for frame in split_frames(data):
                    fh.write(stamp)
                    fh.write(frame)
                    self.stats.frames += 1
                    self.stats.bytes += len(stamp) + len(frame)
                if self._queue.empty():
                    fh.flush()
        except OSError:
            log.exception("%s: tlog write failed; recording stopped", self.path)
            self._closed = True
        finally:
            fh.close()


class TlogRecorder:
    """A relay tap that records into the current flight's writer, or nowhere between flights.

    ``begin(path)`` starts a new ``.tlog`` (closing one still open), ``end()`` closes it and
    returns its stats; ``record`` is the tap.
    """

    def __init__(self) -> None:
        self._writer: TlogWriter | None = None
        self._lock = threading.Lock()

    @property
    def path(self) -> Path | None:
        """The .tlog being written (None between flights)."""
        w = self._writer
        return w.path if w is not None else None

    def begin(self, path: Path | str) -> None:
        """Record from now on into a new file at ``path``."""
        writer = TlogWriter(path).start()
        with self._lock:
            old, self._writer = self._writer, writer
        if old is not None:
            old.close()

    def end(self) -> TlogStats | None:
        """Stop recording; the closed writer's stats (None when none was open)."""
        with self._lock:
            old, self._writer = self._writer, None
        return old.close() if old is not None else None

    def record(self, data: bytes) -> None:
        """The tap: one datagram into the open writer, if any."""
        w = self._writer
        if w is not None:
            w.record(data)
