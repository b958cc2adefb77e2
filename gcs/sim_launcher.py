"""The simulator as a child process: ``python -m sim_bridge`` on free loopback UDP ports.

One launcher for everything that flies the MAVLink simulator as a separate program (``gcs fly
--sim``, scenarios over MAVLink, ``gcs serve --sim``): the ground station talks to it over
MAVLink exactly as to PX4 SITL, and this module only starts a process, so flying a real
vehicle never loads a simulator module (it must never import ``sim_bridge``).

What :class:`SimProcess` does:

- **Ports**: the API port (where the simulator sends its onboard-API MAVLink and MAVSDK
  listens, ``udpin://127.0.0.1:<api_port>``) and the ground-station port (QGroundControl's,
  or a test's pilot) are free loopback UDP ports picked at construction unless given;
  ``gcs_port=None`` runs without a ground-station link.
- **Start**: own session and process group (a Ctrl-C in the terminal reaches only the ground
  station, which then stops the child itself), stdin closed, stdout and stderr into a log
  file in a private temporary directory (``log_text()``), ``PYTHONUNBUFFERED=1``. On Linux
  the child gets SIGTERM if the thread that started it dies, even by SIGKILL
  (``PR_SET_PDEATHSIG``), so no simulator outlives its ground station.
- **Readiness**: ``start()`` (``await start_async()`` in a coroutine) returns once the
  first MAVLink datagram arrived on the API port (held by a socket of ours until then, then
  released for MAVSDK), or raises :class:`SimLaunchError` with the log's tail when the child
  exits or stays silent.
- **Stop**: SIGTERM to the child's process group, SIGKILL after a grace period;
  ``cleanup()`` also removes the temporary directory (done at garbage collection too).
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import json
import logging
import os
import random
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

SIM_MODULE = "sim_bridge"
LOOPBACK = "127.0.0.1"
READY_TIMEOUT_S = 30.0
"""How long start() waits for the first datagram [s, wall clock] (JSBSim loads in ~1-2 s)."""
STOP_GRACE_S = 5.0
"""How long stop() waits after SIGTERM before SIGKILL [s]."""
PR_SET_PDEATHSIG = 1


class SimLaunchError(RuntimeError):
    """The simulator did not start (exited, or sent nothing); the message has its log tail."""


PICK_PORTS = (20000, 32768)
"""Where free_udp_port picks [first, end): below Linux's default ephemeral range
(net.ipv4.ip_local_port_range 32768-60999), which every unbound socket's sendto/connect
draws from, so no such socket can take a picked port before its owner binds it."""
_picked: set[int] = set()
_pick_rng = random.SystemRandom()  # os.urandom: a test's random.seed() cannot align processes


def _ephemeral_range() -> tuple[int, int]:
    try:
        first, last = Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()
        return int(first), int(last) + 1
    except (OSError, ValueError):
        return 32768, 61000


def free_udp_port(host: str = LOOPBACK) -> int:
    """A UDP port on ``host`` that nothing is bound to right now.

    Picked at random in ``PICK_PORTS`` (outside the kernel's ephemeral range, and never the
    same one twice in this process), checked by binding it; the kernel's choice (port 0)
    where that range overlaps the ephemeral one or no pick binds. Parallel test workers and
    the sockets they open meanwhile therefore do not race for one port between the pick and
    the bind (the simulator child binds the API/GCS port a second or two later)."""
    lo, hi = PICK_PORTS
    e_lo, e_hi = _ephemeral_range()
    if hi <= e_lo or lo >= e_hi:
        for _ in range(64):
            port = _pick_rng.randrange(lo, hi)
            if port in _picked:
                continue
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                try:
                    s.bind((host, port))
                except OSError:
                    continue
            _picked.add(port)
            return port
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _die_with_parent_hook() -> Callable[[], None] | None:
    """A preexec hook (Linux) asking for SIGTERM when the starting thread dies, or None.

    prctl is looked up here, in the parent, so the forked child only makes the call."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None

    def hook() -> None:
        prctl(PR_SET_PDEATHSIG, signal.SIGTERM)

    return hook


class SimProcess:
    """One ``python -m sim_bridge`` child.

    speed: simulated seconds per wall-clock second; world: a world file, or the parsed world
    (written to the temporary directory); seed: the simulation's random seed; vehicle: the
    airframe name (None: the simulator's default); extra_args: more ``sim_bridge`` options;
    api_port / gcs_port: UDP ports (0: a free one; gcs_port None: no ground-station link);
    log_level: the simulator's logging level.
    """

    def __init__(
        self,
        speed: float = 1.0,
        world: Path | str | dict[str, Any] | None = None,
        extra_args: Sequence[str] = (),
        seed: int = 0,
        *,
        vehicle: str | None = None,
        api_port: int = 0,
        gcs_port: int | None = 0,
        log_level: str = "INFO",
    ) -> None:
        self.speed = float(speed)
        self.world = world
        self.extra_args = tuple(extra_args)
        self.seed = int(seed)
        self.vehicle = vehicle
        self.api_port = api_port or free_udp_port()
        self.gcs_port = gcs_port if gcs_port is None else (gcs_port or free_udp_port())
        self.log_level = log_level
        self.proc: subprocess.Popen[bytes] | None = None
        self._dir: Path | None = None  # created when first needed (no I/O here)
        self._finalizer: weakref.finalize | None = None
        self._log: Any = None
        self._ready_sock: socket.socket | None = None

    def _workdir(self) -> Path:
        """The private temporary directory (log, world file), removed by cleanup()."""
        if self._dir is None:
            self._dir = Path(tempfile.mkdtemp(prefix="gcs-sim-"))
            self._finalizer = weakref.finalize(self, shutil.rmtree, self._dir, True)
        return self._dir

    @property
    def log_path(self) -> Path | None:
        """Where the child's output goes (None before anything was written)."""
        return self._dir / "sim_bridge.log" if self._dir is not None else None

    # -- what runs
    @property
    def url(self) -> str:
        """The MAVSDK URL that reaches this simulator."""
        return f"udpin://{LOOPBACK}:{self.api_port}"

    def _world_arg(self) -> str | None:
        if self.world is None:
            return None
        if isinstance(self.world, dict):
            path = self._workdir() / "world.json"
            path.write_text(json.dumps(self.world), encoding="utf-8")
            return str(path)
        return str(self.world)

    def command(self) -> list[str]:
        """The argv that starts the simulator (the world file is written if given as data)."""
        argv = [sys.executable, "-m", SIM_MODULE, "--api-port", str(self.api_port)]
        if self.gcs_port is None:
            argv.append("--no-gcs-port")
        else:
            argv += ["--gcs-port", str(self.gcs_port)]
        argv += ["--speed", repr(self.speed), "--seed", str(self.seed),
                 "--log-level", self.log_level]
        if self.vehicle is not None:
            argv += ["--vehicle", self.vehicle]
        world = self._world_arg()
        if world is not None:
            argv += ["--world", world]
        return argv + list(self.extra_args)

    # -- lifecycle
    def spawn(self) -> None:
        """Start the child without waiting (holds the API port until :meth:`wait_ready`)."""
        if self.alive():
            return
        self._ready_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._ready_sock.bind((LOOPBACK, self.api_port))
        except OSError as exc:
            self._close_ready_sock()
            raise SimLaunchError(f"API port {self.api_port} is taken: {exc}") from None
        cmd = self.command()
        self._log = open(self._workdir() / "sim_bridge.log", "wb")  # noqa: SIM115 - stop()
        try:
            self.proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT,
                env=dict(os.environ, PYTHONUNBUFFERED="1"),
                start_new_session=True,
                preexec_fn=_die_with_parent_hook(),
            )
        except BaseException:
            self._close_ready_sock()
            self._log.close()
            raise
        log.info("simulator started (pid %d): %s", self.proc.pid, " ".join(cmd))

    def wait_ready(self, timeout_s: float = READY_TIMEOUT_S) -> None:
        """Block until the first datagram reaches the API port, then release the port.

        Raises SimLaunchError (after stopping the child) if it exits or stays silent for
        ``timeout_s`` seconds."""
        sock = self._ready_sock
        if sock is None:
            return
        deadline = time.monotonic() + timeout_s
        try:
            while True:
                if not self.alive():
                    self.stop()
                    raise SimLaunchError(f"{self.exit_reason()}\n{self.log_text()[-3000:]}")
                left = deadline - time.monotonic()
                if left <= 0.0:
                    self.stop()
                    raise SimLaunchError(
                        f"the simulator sent nothing to port {self.api_port} within "
                        f"{timeout_s:g} s\n{self.log_text()[-3000:]}")
                readable, _, _ = select.select([sock], [], [], min(left, 0.1))
                if readable:
                    return
        finally:
            self._close_ready_sock()

    def start(self, ready_timeout_s: float = READY_TIMEOUT_S) -> str:
        """Spawn the child and wait until it is sending; returns :attr:`url`. Blocks: in a
        coroutine use :meth:`start_async`."""
        self.spawn()
        self.wait_ready(ready_timeout_s)
        return self.url

    async def start_async(self, ready_timeout_s: float = READY_TIMEOUT_S) -> str:
        """:meth:`start` for an event loop: spawns on the loop's thread (the thread the
        child's die-with-parent signal is tied to) and waits for readiness in a worker
        thread, so other flights on the loop keep their deadlines."""
        self.spawn()
        await asyncio.to_thread(self.wait_ready, ready_timeout_s)
        return self.url

    def _close_ready_sock(self) -> None:
        sock, self._ready_sock = self._ready_sock, None
        if sock is not None:
            sock.close()

    @property
    def pid(self) -> int | None:
        """The child's process id once started."""
        return self.proc.pid if self.proc is not None else None

    def alive(self) -> bool:
        """Whether the child runs."""
        return self.proc is not None and self.proc.poll() is None

    def exit_reason(self) -> str:
        """Why the child is not running: exit status and its last log lines."""
        if self.proc is None:
            return "not started"
        if self.proc.poll() is None:
            return "running"
        tail = " | ".join(self.log_text().strip().splitlines()[-3:])
        return f"simulator exited with status {self.proc.returncode}" + (
            f": {tail}" if tail else "")

    def log_text(self) -> str:
        """The child's output so far (stdout and stderr)."""
        if self.log_path is None:
            return ""
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def stop(self, grace_s: float = STOP_GRACE_S) -> int | None:
        """SIGTERM to the child's group, SIGKILL after ``grace_s`` [s]; returns the exit
        status (None if never started). The log stays readable until :meth:`cleanup`."""
        self._close_ready_sock()
        proc = self.proc
        if proc is None:
            return None
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                log.warning("simulator did not stop within %.1f s: killing it", grace_s)
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5.0)
        if self._log is not None:
            self._log.close()
            self._log = None
        log.info("simulator stopped (status %s)", proc.returncode)
        return proc.returncode

    def cleanup(self) -> None:
        """Stop the child and remove its temporary directory (log, world file)."""
        self.stop()
        if self._finalizer is not None:
            self._finalizer()

    def __enter__(self) -> SimProcess:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.cleanup()
