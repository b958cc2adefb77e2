"""What the radio benches share: the MAVLink simulator on one radio device, a tap that keeps
what each host received, and per-message rates of a byte stream.

`SerialSimulator(device)` runs `python -m sim_bridge --serial DEVICE:57600` as a child process;
`ReceivedTap` is built inside the emulator's process (`RadioEmulatorProcess(config,
tap=ReceivedTap)`) and counts the bytes where the emulator clocks them out; `measure_frames` /
`by_message` decode a byte stream into frames/s and bytes/s per MAVLink message.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections import defaultdict
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from gcs.sim_launcher import free_udp_port


def measure_frames(received: bytes, duration_s: float) -> dict[str, dict[str, float]]:
    """Frames/s and bytes/s per message in `received` over duration_s [s] (plus BAD_DATA)."""
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    per: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    bad = 0
    for msg in parser.parse_buffer(received) or []:
        if msg.get_type() == "BAD_DATA":
            bad += 1
            continue
        entry = per[msg.get_type()]
        entry[0] += 1
        entry[1] += len(msg.get_msgbuf())
    out = {
        name: {"rate_hz": n / duration_s, "bytes_s": b / duration_s}
        for name, (n, b) in sorted(per.items())
    }
    out["BAD_DATA"] = {"rate_hz": bad / duration_s, "bytes_s": 0.0}
    return out


def by_message(data: bytes, seconds: float) -> dict[str, Any]:
    """measure_frames rounded for reports, with the total bytes/s."""
    measured = measure_frames(data, seconds)
    total = sum(v["bytes_s"] for v in measured.values())
    return {
        "bytes_s": {name: round(v["bytes_s"], 1) for name, v in measured.items()},
        "rate_hz": {name: round(v["rate_hz"], 2) for name, v in measured.items()},
        "total_bytes_s": total,
    }


class SerialSimulator:
    """`python -m sim_bridge --serial DEV:57600` as a child process (UDP API port unused)."""

    def __init__(self, device: str):
        api_port = free_udp_port()  # unused, but it must not collide
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sim_bridge", "--serial", f"{device}:57600"]
            + ["--no-gcs-port", "--api-port", str(api_port), "--log-level", "WARNING"],
            stdout=subprocess.DEVNULL,
        )

    def __enter__(self) -> SerialSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class ReceivedTap:
    """Keeps what each host received, with named marks (byte offsets and monotonic times).

    Built inside the emulator's process (RadioEmulatorProcess(config, tap=ReceivedTap)) and used
    through `emu.tap`, so the bytes are counted where the emulator clocks them out."""

    def __init__(self) -> None:
        self.received = {"a": bytearray(), "b": bytearray()}
        self.marks: dict[str, tuple[int, int, float]] = {}
        # when each host was handed an autopilot (component 1) HEARTBEAT: tells a link that
        # lost them from a host that did not read them in time
        self.heartbeat_t: dict[str, list[float]] = {"a": [], "b": []}
        self._parsers = {side: mavlink2.MAVLink(None) for side in ("a", "b")}
        for parser in self._parsers.values():
            parser.robust_parsing = True

    def __call__(self, side: str, data: bytes) -> None:
        self.received[side] += data
        t = time.monotonic()
        for msg in self._parsers[side].parse_buffer(bytes(data)) or []:
            if msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.heartbeat_t[side].append(t)

    def max_heartbeat_gap_s(self, side: str) -> float:
        """Longest time [s] between two autopilot HEARTBEATs handed to host `side`."""
        t = self.heartbeat_t[side]
        return max((b - a for a, b in zip(t, t[1:], strict=False)), default=0.0)

    def mark(self, name: str) -> None:
        self.marks[name] = (len(self.received["a"]), len(self.received["b"]), time.monotonic())

    def window(self, capacity_bytes_s: float, share: float) -> dict[str, Any]:
        """Per-message bytes/s between the 'start' and 'end' marks, both directions."""
        (a0, b0, t0), (a1, b1, t1) = self.marks["start"], self.marks["end"]
        elapsed = t1 - t0
        out: dict[str, Any] = {"window_s": elapsed}
        for direction, data in (
            ("downlink", self.received["b"][b0:b1]),
            ("uplink", self.received["a"][a0:a1]),
        ):
            d = by_message(bytes(data), elapsed)
            d["share_of_capacity"] = d["total_bytes_s"] / capacity_bytes_s
            d["under_share"] = d["total_bytes_s"] <= share * capacity_bytes_s
            out[direction] = d
        return out
