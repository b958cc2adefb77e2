"""SiK-like radio emulator: two pseudo-terminals joined by `RadioLinkModel` in real time.

Side "a" is the vehicle's radio (give its device to `python -m sim_bridge --serial PATH:57600`),
side "b" the ground radio (MAVSDK `serial://PATH:57600`, pymavlink, QGroundControl). Each side
gets a raw-mode pty; optional stable symlinks point at the slave devices.

Back-pressure is physical: the emulator reads a host's bytes only while that host's modelled
UART FIFO has room, so a host that writes faster than the serial rate fills the kernel's pty
buffer and then blocks, as on a real serial port. Bytes for a side with no program attached
(the pty reports EIO) are discarded, as a radio's UART output is with nothing plugged in.

This module runs the emulator on a thread of the calling process (`RadioEmulator`) and packs
RADIO_STATUS (`RadioStatusEncoder`); `sim_bridge.radio_process.RadioEmulatorProcess` runs it in a
child process, `sim_bridge.radio_pty` holds one side's pty pair.
"""

from __future__ import annotations

import errno
import logging
import os
import select
import threading
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from sim_bridge.radio_link import SIDES, RadioLinkConfig, RadioLinkModel, RadioStatus
from sim_bridge.radio_pty import PtyPort, check_distinct_links

log = logging.getLogger(__name__)

SIK_SYSTEM_ID = 51  # '3'
SIK_COMPONENT_ID = 68  # 'D'
_POLL_S = 0.002
_READ_CHUNK = 4096
_MAX_PENDING_WRITE = 65536


class RadioStatusEncoder:
    """Packs RadioStatus reports as MAVLink 2 RADIO_STATUS frames from sysid 51 / compid 68."""

    def __init__(self) -> None:
        self._mav = mavlink2.MAVLink(None, srcSystem=SIK_SYSTEM_ID, srcComponent=SIK_COMPONENT_ID)

    def __call__(self, status: RadioStatus) -> bytes:
        msg = self._mav.radio_status_encode(
            status.rssi,
            status.remrssi,
            status.txbuf,
            status.noise,
            status.remnoise,
            status.rxerrors,
            status.fixed,
        )
        frame = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        return bytes(frame)


class RadioEmulator:
    """Runs a RadioLinkModel between two ptys on a background thread, in real time.

    Constructing does no I/O; `start()` opens the ptys (and symlinks), `stop()` closes them.
    Model time 0 is the moment `start()` returns, so link-down windows count from there.
    tap(side, data) sees every byte the radio at `side` clocks out to its host (on the link
    thread; keep it cheap), e.g. to decode what each host receives.
    """

    def __init__(
        self,
        config: RadioLinkConfig | None = None,
        link_a: str | None = None,
        link_b: str | None = None,
        tap: Callable[[str, bytes], None] | None = None,
    ):
        self.config = config or RadioLinkConfig()
        check_distinct_links(link_a, link_b)
        self._ports = {"a": PtyPort("a", link_a), "b": PtyPort("b", link_b)}
        self._model = RadioLinkModel(
            self.config, RadioStatusEncoder() if self.config.radio_status else None
        )
        self._tap = tap
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = 0.0
        self._error: BaseException | None = None
        self._max_loop_gap_s = 0.0  # longest time the link thread went unscheduled

    # --- lifecycle -----------------------------------------------------------------------------
    def start(self) -> RadioEmulator:
        """Open both ptys, create the symlinks and start the link thread."""
        if self._thread is not None:
            raise RuntimeError("radio emulator already started")
        try:
            for port in self._ports.values():
                port.open()
        except OSError:
            for port in self._ports.values():
                port.close()
            raise
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="radio-emulator", daemon=True)
        self._thread.start()
        log.info("radio emulator up: a=%s b=%s", self.path_a, self.path_b)
        return self

    def stop(self) -> None:
        """Stop the link thread and close the ptys (removes the symlinks this emulator made)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        for port in self._ports.values():
            port.close()

    def __enter__(self) -> RadioEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def path_a(self) -> str:
        """Device path of the vehicle side (symlink if one was requested)."""
        return self._ports["a"].path

    @property
    def path_b(self) -> str:
        """Device path of the ground side (symlink if one was requested)."""
        return self._ports["b"].path

    @property
    def elapsed_s(self) -> float:
        """Model time [s] since start()."""
        with self._lock:
            return self._model.now_s

    @property
    def error(self) -> BaseException | None:
        """The exception that stopped the link thread, if any."""
        return self._error

    def link_down(self, duration_s: float, start_in_s: float = 0.0) -> tuple[float, float]:
        """Take the air link down for ``duration_s`` seconds, starting ``start_in_s`` from now
        (a runtime "link down" schedule entry). Returns the window in model time [s]."""
        if not duration_s > 0.0 or start_in_s < 0.0:
            raise ValueError(
                f"link_down needs duration_s > 0 and start_in_s >= 0, got "
                f"{duration_s}, {start_in_s}"
            )
        with self._lock:
            t0 = self._model.now_s + start_in_s
            self._model.add_down_window(t0, t0 + duration_s)
            self.config = self._model.config
        return t0, t0 + duration_s

    def inject(self, side: str, data: bytes) -> None:
        """Put ``data`` on the serial line into the host at ``side`` now, as line noise would:
        between (or inside) whatever frames are on their way to that host."""
        if side not in self._ports:
            raise ValueError(f"side must be 'a' or 'b', got {side!r}")
        with self._lock:
            self._ports[side].pending += data

    def counters(self) -> dict:
        """Model counters plus pty-level figures, JSON-friendly."""
        with self._lock:
            out = self._model.counters()
        out["ports"] = {
            side: {
                "path": p.path,
                "device": p.slave_name,
                "host_present": p.host_present,
                "bytes_discarded_no_host": p.bytes_discarded_no_host,
                "bytes_discarded_host_slow": p.bytes_discarded_host_slow,
            }
            for side, p in self._ports.items()
        }
        out["max_loop_gap_s"] = self._max_loop_gap_s
        return out

    # --- loop ------------------------------------------------------------------------------------
    def _run(self) -> None:
        last = time.monotonic()
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                self._max_loop_gap_s = max(self._max_loop_gap_s, now - last)
                last = now
                readable = [
                    p.master
                    for p in self._ports.values()
                    if p.host_present and self._model.uart_space(p.side) > 0
                ]
                writable = [p.master for p in self._ports.values() if p.pending and p.host_present]
                if readable or writable:
                    select.select(readable, writable, [], _POLL_S)
                else:
                    time.sleep(_POLL_S)
                with self._lock:
                    for port in self._ports.values():
                        self._pump_in(port)
                    self._model.advance(time.monotonic() - self._t0)
                    for side in SIDES:
                        port = self._ports[side]
                        data = self._model.read(side)
                        if data and self._tap is not None:
                            self._tap(side, data)
                        self._pump_out(port, data)
        except BaseException as exc:  # the thread must not die silently
            self._error = exc
            log.exception("radio emulator loop failed")

    def _pump_in(self, port: PtyPort) -> None:
        space = self._model.uart_space(port.side)
        if space <= 0:
            return
        try:
            data = os.read(port.master, min(space, _READ_CHUNK))
        except BlockingIOError:
            port.host_present = True
            return
        except OSError as exc:
            if exc.errno == errno.EIO:
                port.host_present = False
                return
            raise
        port.host_present = True
        if data:
            self._model.write(port.side, data)

    def _pump_out(self, port: PtyPort, data: bytes) -> None:
        if not port.host_present:
            port.bytes_discarded_no_host += len(data) + len(port.pending)
            port.pending.clear()
            return
        port.pending += data
        if not port.pending:
            return
        try:
            n = os.write(port.master, port.pending)
            del port.pending[:n]
        except BlockingIOError:
            pass
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            port.host_present = False
        if len(port.pending) > _MAX_PENDING_WRITE:
            extra = len(port.pending) - _MAX_PENDING_WRITE
            del port.pending[:extra]
            port.bytes_discarded_host_slow += extra
