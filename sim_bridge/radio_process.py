"""The radio emulator in a process of its own (its own interpreter and GIL, as a real radio is
a separate device): `RadioEmulatorProcess` in the parent, `_child_entry` in the child.

The parent starts `python -c "...; _child_entry(fd)"` with one end of a socket pair; the child
runs a `sim_bridge.radio.RadioEmulator` and answers the parent's requests (counters, link_down,
inject, the tap's attributes and methods) until told to stop, the pipe closes or the parent dies.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection

from sim_bridge.radio import RadioEmulator
from sim_bridge.radio_link import RadioLinkConfig
from sim_bridge.radio_pty import check_distinct_links
from sim_bridge.radio_tap_ref import tap_from_spec, tap_spec

log = logging.getLogger(__name__)

_START_TIMEOUT_S = 30.0
_REQUEST_TIMEOUT_S = 10.0
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """Ask Linux to SIGTERM this process when its parent dies (best effort elsewhere)."""
    with contextlib.suppress(Exception):
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def _child_entry(fd: int) -> None:
    """Entry of `python -c` in the child: the parent's end of the socket pair is `fd`."""
    conn = Connection(fd)
    try:
        _child_main(conn, *conn.recv())
    except (EOFError, OSError):
        pass
    finally:
        conn.close()


def _child_main(
    conn,
    config: RadioLinkConfig,
    link_a: str | None,
    link_b: str | None,
    spec: tuple | None,
    parent_pid: int,
) -> None:
    """Child process body: run a RadioEmulator and answer the parent's requests until told to
    stop, the pipe closes or the parent is gone."""
    _die_with_parent()
    try:
        tap = None
        if spec is not None:
            tap = tap_from_spec(spec)()
        emu = RadioEmulator(config, link_a, link_b, tap=tap).start()
    except BaseException as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}", type(exc).__name__))
        return
    try:
        conn.send(("ready", emu.path_a, emu.path_b))
        while os.getppid() == parent_pid:
            if not conn.poll(0.2):
                continue
            try:
                request = conn.recv()
            except (EOFError, OSError):
                break
            op = request[0]
            if op == "stop":
                conn.send(("ok", None))
                break
            try:
                conn.send(("ok", _child_request(emu, tap, request)))
            except BaseException as exc:  # the parent gets the error, the radio keeps running
                conn.send(("raise", exc))
    finally:
        emu.stop()


def _child_request(emu: RadioEmulator, tap: object, request: tuple) -> object:
    op, args = request[0], request[1:]
    if op == "counters":
        return emu.counters()
    if op == "error":
        err = emu.error
        return None if err is None else f"{type(err).__name__}: {err}"
    if op == "elapsed_s":
        return emu.elapsed_s
    if op == "link_down":
        return emu.link_down(*args)
    if op == "inject":
        return emu.inject(*args)
    if op == "tap_attr":
        value = getattr(tap, args[0])
        return ("method",) if callable(value) else ("value", value)
    if op == "tap_call":
        name, a, kw = args
        return getattr(tap, name)(*a, **kw)
    raise ValueError(f"unknown radio emulator request {op!r}")


class _TapProxy:
    """The parent's handle on the tap living in the emulator's process: attribute reads
    return the child's current value (a copy), methods run in the child."""

    def __init__(self, owner: RadioEmulatorProcess):
        self._owner = owner
        self._methods: set[str] = set()

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        if name not in self._methods:
            kind = self._owner._request("tap_attr", name)
            if kind[0] == "value":
                return kind[1]
            self._methods.add(name)

        def call(*args, **kwargs):
            return self._owner._request("tap_call", name, args, kwargs)

        return call


class RadioEmulatorProcess:
    """RadioEmulator's API with the emulator loop in a child process (its own interpreter and
    GIL, as a real radio is a separate device): path_a/path_b, counters(), link_down(),
    inject(), error, elapsed_s; context manager.

    tap: a picklable zero-argument factory (e.g. a class) building tap(side, data) in the
    child; its attributes and methods are reached through `tap` (values come back as copies,
    so results must be picklable). The child exits when stop() is called, when the parent's
    end of the pipe closes or when the parent dies.
    """

    def __init__(
        self,
        config: RadioLinkConfig | None = None,
        link_a: str | None = None,
        link_b: str | None = None,
        tap: Callable[[], Callable[[str, bytes], None]] | None = None,
    ):
        self.config = config or RadioLinkConfig()
        check_distinct_links(link_a, link_b)
        self._link_a, self._link_b = link_a, link_b
        self._tap_factory = tap
        self._proc = None
        self._conn = None
        self._paths = ("", "")
        self._req_lock = threading.Lock()
        self.tap = _TapProxy(self) if tap is not None else None

    def start(self) -> RadioEmulatorProcess:
        """Start the child, wait until its ptys (and symlinks) exist."""
        if self._proc is not None:
            raise RuntimeError("radio emulator already started")
        spec = None
        if self._tap_factory is not None:
            spec = tap_spec(self._tap_factory)
        parent_sock, child_sock = socket.socketpair()
        code = f"import sim_bridge.radio_process as r; r._child_entry({child_sock.fileno()})"
        proc = subprocess.Popen(
            [sys.executable, "-c", code], pass_fds=(child_sock.fileno(),), close_fds=True
        )
        child_sock.close()
        parent = Connection(parent_sock.detach())
        self._proc, self._conn = proc, parent
        args = (self.config, self._link_a, self._link_b, spec, os.getpid())
        try:
            parent.send(args)
            if not parent.poll(_START_TIMEOUT_S):
                raise TimeoutError(f"radio emulator process not up within {_START_TIMEOUT_S} s")
            reply = parent.recv()
        except BaseException:
            self._kill()
            raise
        if reply[0] == "error":
            self._kill()
            if reply[2] == "FileExistsError":
                raise FileExistsError(reply[1])
            raise RuntimeError(f"radio emulator process failed to start: {reply[1]}")
        self._paths = (reply[1], reply[2])
        log.info("radio emulator process %d up: a=%s b=%s", proc.pid, *self._paths)
        return self

    def stop(self) -> None:
        """Stop the child (it closes the ptys and removes its symlinks); kill it if it hangs."""
        proc, conn = self._proc, self._conn
        if proc is None:
            return
        with contextlib.suppress(Exception), self._req_lock:
            conn.send(("stop",))
            if conn.poll(2.0):
                conn.recv()
        with contextlib.suppress(Exception):
            proc.wait(timeout=3.0)
        self._kill()

    def _kill(self) -> None:
        proc, conn = self._proc, self._conn
        self._proc = self._conn = None
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=2.0)
            except Exception:
                proc.kill()
                proc.wait(timeout=2.0)
        if conn is not None:
            conn.close()

    def __enter__(self) -> RadioEmulatorProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def pid(self) -> int | None:
        """The child's process id while it runs."""
        return self._proc.pid if self._proc is not None else None

    @property
    def path_a(self) -> str:
        """Device path of the vehicle side (symlink if one was requested)."""
        return self._paths[0]

    @property
    def path_b(self) -> str:
        """Device path of the ground side (symlink if one was requested)."""
        return self._paths[1]

    def _request(self, *request: object) -> object:
        with self._req_lock:
            if self._conn is None:
                raise RuntimeError("radio emulator process is not running")
            self._conn.send(request)
            if not self._conn.poll(_REQUEST_TIMEOUT_S):
                raise TimeoutError(f"radio emulator process did not answer {request[0]!r}")
            status, value = self._conn.recv()
        if status == "raise":
            raise value
        return value

    @property
    def elapsed_s(self) -> float:
        """Model time [s] since the child's emulator started."""
        return self._request("elapsed_s")

    @property
    def error(self) -> RuntimeError | None:
        """The exception that stopped the child's link thread (as a RuntimeError), if any."""
        message = self._request("error")
        return None if message is None else RuntimeError(message)

    def link_down(self, duration_s: float, start_in_s: float = 0.0) -> tuple[float, float]:
        """As RadioEmulator.link_down, in the child."""
        return self._request("link_down", duration_s, start_in_s)

    def inject(self, side: str, data: bytes) -> None:
        """As RadioEmulator.inject, in the child."""
        if side not in ("a", "b"):
            raise ValueError(f"side must be 'a' or 'b', got {side!r}")
        self._request("inject", side, bytes(data))

    def counters(self) -> dict:
        """As RadioEmulator.counters, from the child (max_loop_gap_s is the child's loop)."""
        return self._request("counters")
