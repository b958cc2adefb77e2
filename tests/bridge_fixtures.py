"""Helpers for the MAVLink bridge tests: the bridge as a subprocess, MAVSDK and pymavlink peers.

Every bridge runs on free loopback ports picked here (never 14540/14550), so concurrent test
runs do not collide.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from gcs.offboard.mavsdk_lifetime import destroy_mavsdk
from gcs.sim_launcher import free_udp_port

REPO = Path(__file__).resolve().parents[1]
STARTUP_TIMEOUT_S = 60.0
"""How long running_bridge() waits for the child's first datagram [s, wall clock]: Python,
pymavlink and JSBSim load in 1-2 s on an idle core and ten times that on a loaded machine.
Start-up is not what the tests measure: their own timeouts (a HEARTBEAT within 5 s, MAVSDK
discovery within 10 s) start once the bridge is up."""


@dataclass
class BridgeProcess:
    """``python -m sim_bridge`` in a subprocess on free ports; its log goes to a temp file."""

    args: tuple[str, ...] = ()
    speed: float = 1.0
    instance: int = 0
    api_port: int = field(default_factory=free_udp_port)
    gcs_port: int = field(default_factory=free_udp_port)
    proc: subprocess.Popen | None = None
    log_path: Path | None = None

    def start(self) -> BridgeProcess:
        fd, name = tempfile.mkstemp(prefix="bridge-", suffix=".log")
        os.close(fd)
        self.log_path = Path(name)
        cmd = [
            sys.executable, "-m", "sim_bridge",
            "--api-port", str(self.api_port), "--gcs-port", str(self.gcs_port),
            "--speed", str(self.speed), "--instance", str(self.instance),
            "--log-level", "INFO", *self.args,
        ]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=self._log, stderr=subprocess.STDOUT)
        return self

    def wait_ready(self, timeout_s: float = STARTUP_TIMEOUT_S) -> BridgeProcess:
        """Block until the bridge's first datagram reaches the API port (held by a socket of
        ours meanwhile, then released for MAVSDK or a peer), as gcs.sim_launcher does; an
        AssertionError with the log's tail if the child exits or stays silent."""
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind(("127.0.0.1", self.api_port))
            sock.settimeout(0.2)
            end = time.monotonic() + timeout_s
            while time.monotonic() < end:
                try:
                    sock.recvfrom(65535)
                    return self
                except TimeoutError:
                    pass
                assert self.alive, f"bridge exited at start:\n{self.log_text()[-3000:]}"
        raise AssertionError(f"bridge silent for {timeout_s} s:\n{self.log_text()[-3000:]}")

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path else ""

    def stop(self) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode


@contextlib.contextmanager
def running_bridge(*args: str, speed: float = 1.0, instance: int = 0) -> Iterator[BridgeProcess]:
    """A started bridge, up (its first datagram arrived), stopped afterwards."""
    bridge = BridgeProcess(args=tuple(args), speed=speed, instance=instance).start()
    try:
        bridge.wait_ready()
        yield bridge
    finally:
        bridge.stop()
        if bridge.log_path is not None:
            bridge.log_path.unlink(missing_ok=True)


class MavPeer:
    """A pymavlink peer listening on a UDP port the bridge sends to (e.g. the GCS port)."""

    def __init__(self, port: int, sysid: int = 250, compid: int = 190,
                 mav_type: int = mavlink.MAV_TYPE_GCS):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.remote: tuple[str, int] | None = None
        self.mav_type = mav_type
        self.backlog: deque = deque()
        self._chunks: dict[int, list[str]] = {}
        self.last_sent_t = 0.0

    def close(self) -> None:
        self.sock.close()

    def send(self, msg) -> None:
        """Send one message to the bridge (after it has been heard from)."""
        assert self.remote is not None, "bridge not heard yet"
        self.last_sent_t = time.monotonic()
        self.sock.sendto(msg.pack(self.mav), self.remote)
        self.mav.seq = (self.mav.seq + 1) % 256

    def send_together(self, *msgs) -> None:
        """Send several messages in one datagram: the bridge reads them in one poll, at one
        time, so no scheduling gap can fall between them."""
        assert self.remote is not None, "bridge not heard yet"
        frames = b""
        for msg in msgs:
            frames += msg.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) % 256
        self.last_sent_t = time.monotonic()
        self.sock.sendto(frames, self.remote)

    def drain(self, limit_s: float = 2.0) -> int:
        """Read and drop whatever is queued in the socket now; the number of datagrams."""
        n, end = 0, time.monotonic() + limit_s
        self.sock.setblocking(False)
        try:
            while time.monotonic() < end:
                try:
                    self.sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                n += 1
        finally:
            self.sock.settimeout(0.05)
        return n

    def send_raw(self, data: bytes) -> None:
        assert self.remote is not None
        self.sock.sendto(data, self.remote)

    def heartbeat(self) -> None:
        self.send(mavlink.MAVLink_heartbeat_message(self.mav_type, mavlink.MAV_AUTOPILOT_INVALID,
                                                    0, 0, 0, 3))

    def recv(self, timeout_s: float = 1.0) -> list:
        """Messages received within ``timeout_s`` (returns early once something arrived).

        Every message also goes to ``backlog`` (the last few seconds), so a reply that came
        before the one being waited for can still be found with ``wait_for(since=...)``.
        STATUSTEXT chunks (MAVLink 2 id/chunk_seq) are joined into one message.
        """
        end = time.monotonic() + timeout_s
        out: list = []
        while time.monotonic() < end and not out:
            try:
                data, addr = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            self.remote = addr
            now = time.monotonic()
            for m in self.parser.parse_buffer(data) or []:
                if isinstance(m, mavlink.MAVLink_bad_data):
                    continue
                m = self._join_statustext(m)
                if m is None:
                    continue
                out.append(m)
                self.backlog.append((now, m))
        while self.backlog and self.backlog[0][0] < time.monotonic() - 5.0:
            self.backlog.popleft()
        return out

    def _join_statustext(self, m):
        if m.get_type() != "STATUSTEXT" or not getattr(m, "id", 0):
            return m
        parts = self._chunks.setdefault(m.id, [])
        parts.append(m.text)
        if len(m.text) == 50:
            return None
        del self._chunks[m.id]
        m.text = "".join(parts)
        return m

    def wait_for(self, msg_type: str, timeout_s: float = 5.0, predicate=None,
                 since: float | None = None):
        """First message of ``msg_type`` (satisfying ``predicate``) within the timeout, or None.

        With ``since`` (a time.monotonic() value), messages already received since then count.
        """
        def ok(m) -> bool:
            return m.get_type() == msg_type and (predicate is None or predicate(m))

        if since is not None:
            for t, m in list(self.backlog):
                if t >= since and ok(m):
                    return m
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for m in self.recv(min(0.2, max(0.01, end - time.monotonic()))):
                if ok(m):
                    return m
        return None

    def command(self, command: int, *params: float, target_system: int = 1,
                timeout_s: float = 3.0):
        """Send COMMAND_LONG and return its COMMAND_ACK (None on timeout)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(target_system, 1, command, 0, *p))
        return self.wait_for("COMMAND_ACK", timeout_s, lambda m: m.command == command,
                             since=self.last_sent_t)


@contextlib.asynccontextmanager
async def mavsdk_at(url: str, timeout_s: float = 10.0) -> AsyncIterator[tuple]:
    """(mavsdk, system, connection handle): MAVSDK 4.x's documented start, a ground-station
    ``Mavsdk`` with one connection to ``url`` and its first autopilot.

    Tests create plugins inline (``await ActionAsync(system).arm()``), whose wrappers an
    executor worker may still hold when the test is done; dropped there, a wrapper destroys
    its C plugin on the worker thread, which must not overlap ``Mavsdk.destroy``
    (gcs.offboard.mavsdk_lifetime: CI's pass 1 aborted so). So the MAVSDK calls of this
    block run on an executor of its own, shut down (every worker joined, every work item
    dropped) before the instance is destroyed."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    loop = asyncio.get_running_loop()
    executor = ThreadPoolExecutor(thread_name_prefix="mavsdk-test")
    loop.set_default_executor(executor)
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    sdk = Mavsdk(config)
    try:
        handle = await sdk.add_any_connection(url)
        system = await sdk.first_autopilot(timeout_s=timeout_s)
        assert system is not None, f"no autopilot discovered at {url} in {timeout_s} s"
        yield sdk, system, handle
    finally:
        # (a nested block set its own: the current default is shut down too)
        current = getattr(loop, "_default_executor", None) or executor
        for ex in {executor, current}:
            ex.shutdown(wait=True)
        loop.set_default_executor(ThreadPoolExecutor())
        destroy_mavsdk(sdk)


def mavsdk_system(port: int, timeout_s: float = 10.0):
    """:func:`mavsdk_at` a MAVSDK ground station on ``udpin`` ``port`` of loopback."""
    return mavsdk_at(f"udpin://127.0.0.1:{port}", timeout_s)


async def first_where(agen, predicate=lambda _v: True, timeout_s: float = 10.0):
    """First value of an async generator satisfying ``predicate`` (TimeoutError otherwise)."""
    import asyncio

    async def _scan():
        async for value in agen:
            if predicate(value):
                return value
        raise AssertionError("subscription ended")

    try:
        return await asyncio.wait_for(_scan(), timeout_s)
    finally:
        with contextlib.suppress(Exception):
            await agen.aclose()


class Sampler:
    """Collects (monotonic time, value) from an async generator in a background task."""

    def __init__(self, agen):
        import asyncio

        self.samples: list[tuple[float, object]] = []
        self._agen = agen
        self._task = asyncio.get_running_loop().create_task(self._run())

    async def _run(self) -> None:
        async for value in self._agen:
            self.samples.append((time.monotonic(), value))

    def since(self, t0: float) -> list:
        return [v for t, v in self.samples if t >= t0]

    @property
    def last(self):
        return self.samples[-1][1] if self.samples else None

    async def close(self) -> None:
        import asyncio

        self._task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await self._task
        with contextlib.suppress(Exception):
            await self._agen.aclose()


def truth_ned(gt, origin) -> tuple[float, float, float]:
    """A MAVSDK GroundTruth (HIL_STATE_QUATERNION) in the bridge's local NED frame [m]."""
    from contract.geodetic import geodetic_to_ned

    return geodetic_to_ned(origin, gt.latitude_deg, gt.longitude_deg, gt.absolute_altitude_m)
