"""Signed against unsigned flight, and what a hostile local process gets through.

Flies the example mission (line-hover-circle-hover-line at 0.5 m/s) twice with the mission
runner on real MAVSDK against ``python -m sim_bridge`` at 3 x real time:

- unsigned: MAVSDK straight to the simulator (the reference);
- signed: simulator with ``--signing-key``, MAVSDK through ``gcs.offboard.signing_proxy``,
  while another socket fires, every 0.1 s, unsigned and wrongly-signed commands (force disarm,
  flight termination, Hold, Land) at each simulator port and unsigned/forged heartbeats at the
  proxy. After landing, 200 vehicle frames the proxy had verified (captured as an eavesdropper
  on the link would) are replayed to the proxy.

Reports each flight's outcome, truth cross-track RMS/max, loop rate and p99 latency, and per
class the frames sent and dropped.

    python -m bench.signing_bench [--json]

About 2 x 40 s of real time.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import socket
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from common.mavlink_signing import create_key_file, timestamp_now  # noqa: E402
from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock
from gcs.offboard.runner import MissionRunner, RunnerConfig
from gcs.offboard.runner_config import timing_at_sim_speed
from gcs.offboard.signing_proxy import start_signing_link
from gcs.sim_launcher import SimProcess

ROOT = Path(__file__).resolve().parents[1]
SPEED = 3.0
REPLAYS = 200


def _mission() -> Any:
    from gcs.mission.model import Mission

    raw = json.loads((ROOT / "examples" / "line-hover-circle-hover-line.json").read_text())
    raw["defaults"]["speed"] = 0.5
    for seg in raw["segments"]:
        if seg["type"] != "hover" and "speed" in seg:
            seg["speed"] = 0.5
    return Mission.model_validate(raw)


def _config(tmp: Path) -> RunnerConfig:
    return RunnerConfig(**timing_at_sim_speed(SPEED, stall_s=1.0),
                        record_path=tmp / "rec.csv", connect_timeout_s=10.0)


def udp_ports_of(pid: int) -> list[int]:
    """Local UDP ports of process ``pid`` (what an attacker on the host finds with ss -ulp)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    ports = []
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        cols = line.split()
        if cols[9] in inodes:
            ports.append(int(cols[1].split(":")[1], 16))
    return ports


class Attacker(threading.Thread):
    """Every 0.1 s: unsigned and wrongly-signed commands to each simulator port, unsigned and
    forged heartbeats to the proxy's vehicle-side port."""

    COMMANDS = (
        (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0, 21196)),  # force disarm
        (mavlink.MAV_CMD_DO_FLIGHTTERMINATION, (1,)),
        (mavlink.MAV_CMD_DO_SET_MODE, (1, 4, 3)),  # Hold
        (mavlink.MAV_CMD_NAV_LAND, ()),
    )

    def __init__(self, sim_ports: list[int], proxy_port: int):
        super().__init__(daemon=True)
        self.sim_ports = sim_ports
        self.proxy_port = proxy_port
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.plain = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.forger = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.forger.signing.secret_key = bytes(32 * [0x5A])
        self.forger.signing.sign_outgoing = True
        self.forger.signing.link_id = 3
        self.forger.signing.timestamp = timestamp_now()
        self.vehicle_forger = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.vehicle_forger.signing.secret_key = bytes(32 * [0x5A])
        self.vehicle_forger.signing.sign_outgoing = True
        self.vehicle_forger.signing.timestamp = timestamp_now()
        self.sent_to_sim = 0
        self.sent_to_proxy = 0
        self.stop_flag = threading.Event()

    def run(self) -> None:
        while not self.stop_flag.wait(0.1):
            for command, params in self.COMMANDS:
                p = list(params) + [0.0] * (7 - len(params))
                for mav in (self.plain, self.forger):
                    buf = mavlink.MAVLink_command_long_message(1, 1, command, 0, *p).pack(mav)
                    mav.seq = (mav.seq + 1) % 256
                    for port in self.sim_ports:
                        self.sock.sendto(buf, ("127.0.0.1", port))
                        self.sent_to_sim += 1
            for mav in (self.plain, self.vehicle_forger):
                hb = mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_HEXAROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 4, 3).pack(mav)
                self.sock.sendto(hb, ("127.0.0.1", self.proxy_port))
                self.sent_to_proxy += 1

    def finish(self) -> None:
        self.stop_flag.set()
        self.join(2.0)
        self.sock.close()


def _sim_rejected(log: str) -> int:
    total = 0
    for link in ("api", "gcs"):
        found = re.findall(rf"link {link} counters: (\{{.*\}})", log)
        total += json.loads(found[-1])["signing_rejected"] if found else 0
    return total


def _flight_figures(summary: Any) -> dict[str, Any]:
    return {"outcome": summary.outcome, "reason": summary.reason,
            "truth_cross_track_rms_m": summary.truth_cross_track_rms_m,
            "truth_cross_track_max_m": summary.truth_cross_track_max_m,
            "achieved_rate_hz": summary.achieved_rate_hz,
            "loop_latency_p99_s": summary.loop_latency_p99_s}


async def fly(signed: bool) -> dict[str, Any]:
    """One flight; with ``signed`` the proxy, the attacker and the replay probe."""
    tmp = Path(tempfile.mkdtemp(prefix="signing-bench-"))
    key_file = tmp / "link.key"
    create_key_file(key_file)
    sim = SimProcess(speed=SPEED, extra_args=("--signing-key", str(key_file)) if signed else ())
    sim.start()
    proxy = attacker = None
    captured: list[bytes] = []
    try:
        url = sim.url
        if signed:
            url, proxy = start_signing_link(sim.url, key_file)
            inner = proxy._from_vehicle
            sim_ports = udp_ports_of(sim.proc.pid)

            def tap(data: bytes, addr: tuple[str, int]) -> None:
                if len(captured) < REPLAYS and addr[1] in sim_ports:  # the vehicle's frames
                    captured.append(data)
                inner(data, addr)

            proxy._from_vehicle = tap
            attacker = Attacker(sim_ports, sim.api_port)
            attacker.start()
        vehicle = MavsdkVehicle(url, clock=RealClock(speed=SPEED))
        summary = await MissionRunner(vehicle, _mission(), _config(tmp)).run()
        await vehicle.close()
        out = _flight_figures(summary)
        if signed:
            attacker.finish()
            before = proxy.counters()["dropped_replayed"]
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                for data in captured:
                    s.sendto(data, ("127.0.0.1", sim.api_port))
                    await asyncio.sleep(0.002)
            await asyncio.sleep(0.5)
            c = proxy.counters()
            out["hostile"] = {
                "to_vehicle_unsigned_and_forged_sent": attacker.sent_to_sim,
                "to_gcs_unsigned_and_forged_sent": attacker.sent_to_proxy,
                "to_gcs_dropped_unsigned": c["dropped_unsigned"],
                "to_gcs_dropped_forged": c["dropped_bad_signature"],
                "replayed_sent": len(captured),
                "replayed_dropped": c["dropped_replayed"] - before,
            }
            out["proxy"] = c
    finally:
        if attacker is not None and attacker.is_alive():
            attacker.finish()
        if proxy is not None:
            proxy.stop()
        sim.stop()
    if signed:
        out["hostile"]["to_vehicle_dropped"] = _sim_rejected(sim.log_text())
    return out


async def _both() -> dict[str, Any]:
    return {"speed": SPEED, "unsigned": await fly(False), "signed": await fly(True)}


def run() -> dict[str, Any]:
    """Both flights, unsigned first (bench.run_all calls this)."""
    return asyncio.run(_both())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.signing_bench", description=__doc__)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    res = run()
    if args.json:
        print(json.dumps(res, default=float))
        return 0
    for name in ("unsigned", "signed"):
        f = res[name]
        print(f"{name:8s}: {f['outcome']}, truth cross-track RMS "
              f"{f['truth_cross_track_rms_m']:.4f} m (max {f['truth_cross_track_max_m']:.3f}), "
              f"loop {f['achieved_rate_hz']:.1f} Hz, p99 latency "
              f"{1e3 * f['loop_latency_p99_s']:.1f} ms")
    h = res["signed"]["hostile"]
    print(f"hostile: vehicle dropped {h['to_vehicle_dropped']} of "
          f"{h['to_vehicle_unsigned_and_forged_sent']}; GCS dropped "
          f"{h['to_gcs_dropped_unsigned'] + h['to_gcs_dropped_forged']} of "
          f"{h['to_gcs_unsigned_and_forged_sent']}; replays dropped {h['replayed_dropped']} "
          f"of {h['replayed_sent']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
