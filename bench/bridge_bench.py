"""MAVLink bridge figures: telemetry rates achieved vs requested, and the bridge's CPU use.

Starts ``python -m sim_bridge`` at real time on free loopback ports, listens on its offboard
API link (PX4 "Onboard" rates) and its GCS link ("Normal" rates), changes two API rates with
MAV_CMD_SET_MESSAGE_INTERVAL (LOCAL_POSITION_NED and ODOMETRY to 50 Hz), arms and hovers
the vehicle, then counts every message for ``duration_s`` seconds. A rate is (n - 1) / (time
from first to last arrival); messages with fewer than 10 arrivals in the window are reported
but not judged. CPU is the bridge process's user + system time over the same window, in
percent of one core.

    python -m bench.bridge_bench [--json] [--duration S]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from sim_bridge.mavlink import NORMAL_RATES_HZ, ONBOARD_RATES_HZ  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
CHANGED_RATES_HZ = {"LOCAL_POSITION_NED": 50.0, "ODOMETRY": 50.0}
TOLERANCE = 0.05
MIN_SAMPLES = 10


class _Listener:
    """A UDP port the bridge streams to; records arrival times per message type."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = int(self.sock.getsockname()[1])
        self.mav = mavlink.MAVLink(None, srcSystem=250, srcComponent=190)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.remote: tuple[str, int] | None = None
        self.arrivals: dict[str, list[float]] = defaultdict(list)
        self.acks: list[Any] = []
        self.sim_time_s: list[tuple[float, float]] = []

    def poll(self, record: bool) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                return
            self.remote = addr
            now = time.monotonic()
            for m in self.parser.parse_buffer(data) or []:
                name = m.get_type()
                if name == "COMMAND_ACK":
                    self.acks.append(m)
                if name == "ATTITUDE":
                    self.sim_time_s.append((now, m.time_boot_ms / 1000.0))
                if record:
                    self.arrivals[name].append(now)

    def send(self, msg: Any) -> None:
        if self.remote is not None:
            self.sock.sendto(msg.pack(self.mav), self.remote)

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(1, 1, command, 0, *p))


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _pump(listeners: list[_Listener], seconds: float, record: bool) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for lst in listeners:
            lst.poll(record)
        time.sleep(0.001)


def _rates(lst: _Listener, requested: dict[str, float]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, hz in requested.items():
        if hz <= 0:
            continue
        times = lst.arrivals.get(name, [])
        n = len(times)
        achieved = (n - 1) / (times[-1] - times[0]) if n >= 2 and times[-1] > times[0] else 0.0
        entry: dict[str, Any] = {
            "requested_hz": hz,
            "achieved_hz": round(achieved, 3),
            "samples": n,
            "error_pct": round(100.0 * (achieved - hz) / hz, 2),
        }
        entry["within_5pct"] = (
            abs(achieved - hz) <= TOLERANCE * hz if n >= MIN_SAMPLES else None
        )
        out[name] = entry
    return out


def run(duration_s: float = 20.0, settle_s: float = 6.0) -> dict[str, Any]:
    """Measure rates and CPU; returns the figures (see the module docstring)."""
    api, gcs = _Listener(), _Listener()
    fd, log_name = tempfile.mkstemp(prefix="bridge-bench-", suffix=".log")
    os.close(fd)
    log_path = Path(log_name)
    cmd = [sys.executable, "-m", "sim_bridge", "--api-port", str(api.port), "--gcs-port",
           str(gcs.port), "--log-level", "WARNING"]
    with open(log_path, "wb") as log:
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 10
        while (api.remote is None or gcs.remote is None) and time.monotonic() < deadline:
            _pump([api, gcs], 0.1, record=False)
        if api.remote is None or gcs.remote is None:
            raise RuntimeError(f"bridge did not stream: {log_path.read_text()[-500:]}")
        for name, hz in CHANGED_RATES_HZ.items():
            msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
            api.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
        api.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        _pump([api, gcs], 0.3, record=False)
        api.command(mavlink.MAV_CMD_NAV_TAKEOFF, *([float("nan")] * 7))
        _pump([api, gcs], settle_s, record=False)
        rejected = [a.command for a in api.acks if a.result != mavlink.MAV_RESULT_ACCEPTED]
        cpu0, t0 = _cpu_s(proc.pid), time.monotonic()
        api.sim_time_s.clear()
        _pump([api, gcs], duration_s, record=True)
        cpu1, t1 = _cpu_s(proc.pid), time.monotonic()
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        log_path.unlink(missing_ok=True)
    api_requested = dict(ONBOARD_RATES_HZ, **CHANGED_RATES_HZ)
    api_rates = _rates(api, api_requested)
    gcs_rates = _rates(gcs, NORMAL_RATES_HZ)
    judged = [e for r in (api_rates, gcs_rates) for e in r.values()
              if e["within_5pct"] is not None]
    sim = api.sim_time_s
    speed = (sim[-1][1] - sim[0][1]) / (sim[-1][0] - sim[0][0]) if len(sim) > 1 else 0.0
    return {
        "window_s": round(t1 - t0, 2),
        "bridge_cpu_pct_of_one_core": round(100.0 * (cpu1 - cpu0) / (t1 - t0), 2),
        "sim_speed_vs_wall": round(speed, 4),
        "rates_judged": len(judged),
        "rates_within_5pct": sum(1 for e in judged if e["within_5pct"]),
        "worst_rate_error_pct": max((abs(e["error_pct"]) for e in judged), default=0.0),
        "commands_not_accepted": rejected,
        "api_rates": api_rates,
        "gcs_rates": gcs_rates,
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m bench.bridge_bench``."""
    ap = argparse.ArgumentParser(prog="python -m bench.bridge_bench", description=__doc__)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--duration", type=float, default=20.0, help="measurement window [s]")
    args = ap.parse_args(argv)
    figures = run(duration_s=args.duration)
    if args.json:
        sys.stdout.write(json.dumps(figures) + "\n")
        return 0
    print(f"bridge CPU at real time: {figures['bridge_cpu_pct_of_one_core']} % of one core; "
          f"simulation speed {figures['sim_speed_vs_wall']} x wall clock")
    print(f"rates within 5 %: {figures['rates_within_5pct']} of {figures['rates_judged']} "
          f"(worst error {figures['worst_rate_error_pct']} %)")
    for link in ("api_rates", "gcs_rates"):
        print(link)
        for name, e in figures[link].items():
            print(f"  {name:24s} req {e['requested_hz']:7.2f} Hz  got {e['achieved_hz']:8.3f} Hz"
                  f"  ({e['error_pct']:+.2f} %, n={e['samples']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
