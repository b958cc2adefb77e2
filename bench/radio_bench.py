"""Telemetry radio figures: bytes/s up and down by message at the default link budget.

`measure_mavsdk()` is the real thing: the MAVLink simulator on `--serial` at one end of the pty
radio emulator (5 % loss, 100 ms latency by default), MAVSDK on `serial://` at the other,
the budget applied with SET_MESSAGE_INTERVAL, the vehicle armed and flown in offboard with
10 Hz velocity setpoints; the bytes each host receives are decoded per message.

`model_traffic()` drives the pure SiK link model (`sim_bridge.radio_link`) in model time with the
traffic the budget plans: the vehicle streams every downlink message at its planned rate, the
ground sends its heartbeat and the setpoint stream. It decodes what arrives at each far end and
reports bytes/s per message, totals and the share of the 57600-baud capacity they use, next to
the planned figures. Frames are filled with non-zero fields, so MAVLink 2 payload trimming
cannot make them smaller than planned: measured = planned is the no-loss check.

`mission_flight()` flies the line-hover-circle-hover-line example at 0.5 m/s with the mission
runner on MavsdkVehicle over the radio; `cross_track_sweeps()` repeats it per loss rate
(0-30 %) and per setpoint rate (5, 10, 20 Hz). `sweep_over_radio(flight, ...)` runs any flight
function once per loss rate over a fresh emulator; `heartbeat_flight` is the cheap one
(heartbeat delivery and the longest gap the ground sees).

    python -m bench.radio_bench [--json] [--duration S] [--loss P] [--mavsdk S]
                                [--heartbeats] [--no-missions]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from gcs.offboard.link_budget import DEFAULT_SHARE, LinkPlan, link_budget
from gcs.offboard.mavsdk_lifetime import destroy_mavsdk
from sim_bridge.radio import RadioEmulatorProcess, RadioStatusEncoder
from sim_bridge.radio_link import RadioLinkConfig, RadioLinkModel

# every byte non-zero, so MAVLink 2 cannot trim a trailing zero byte off the payload
_FILL = {
    "float": 1.5,
    "double": 1.5,
    "uint8": 0x71,
    "int8": 0x71,
    "uint16": 0x7171,
    "int16": 0x7171,
    "uint32": 0x71717171,
    "int32": 0x71717171,
    "uint64": 0x7171717171717171,
    "int64": 0x7171717171717171,
}


def _message_factory(name: str, sysid: int) -> Callable[[], bytes]:
    """A packer producing one frame of `name` with every field non-zero."""
    cls = getattr(mavlink2, f"MAVLink_{name.lower()}_message")
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1 if sysid == 1 else 190)
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    args = []
    for field, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        base = ftype.replace("_t", "").replace("_mavlink_version", "")
        n = lengths[field]
        value = _FILL.get(base, 0x71)
        if base == "char":
            args.append(b"x" * max(n, 1))
        elif n:
            args.append([value] * n)
        else:
            args.append(value)

    def pack() -> bytes:
        frame = bytes(cls(*args).pack(mav))
        mav.seq = (mav.seq + 1) % 256
        return frame

    return pack


def _schedule(plan: LinkPlan, skip: Iterable[str]) -> list[tuple[str, float]]:
    return [(s.message, s.rate_hz) for s in plan.streams if s.rate_hz > 0 and s.message not in skip]


def _measure(received: bytes, duration_s: float) -> dict[str, dict[str, float]]:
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


def model_traffic(
    duration_s: float = 60.0,
    loss: float = 0.0,
    latency_ms: float = 100.0,
    baud: int = 57600,
    share: float = DEFAULT_SHARE,
    setpoint_rate_hz: float = 10.0,
    resend_floor_hz: float = 20.0,
    seed: int = 0,
) -> dict[str, Any]:
    """Planned vs measured bytes/s per message in both directions over the link model (in
    model time, deterministic).

    resend_floor_hz 20 is MAVSDK's offboard re-send rate: the uplink carries 20 Hz of
    setpoints even when the controller runs at 10 Hz.
    """
    budget = link_budget(
        baud=baud, share=share, setpoint_rate_hz=setpoint_rate_hz, resend_floor_hz=resend_floor_hz
    )
    config = RadioLinkConfig(baud=baud, loss=loss, latency_s=latency_ms / 1000.0, seed=seed)
    model = RadioLinkModel(config, RadioStatusEncoder())
    streams = {
        "a": [
            (_message_factory(m, 1), hz) for m, hz in _schedule(budget.downlink, {"RADIO_STATUS"})
        ],
        "b": [
            (_message_factory(m, 255), hz) for m, hz in _schedule(budget.uplink, {"RADIO_STATUS"})
        ],
    }
    owed = {side: [0.0] * len(s) for side, s in streams.items()}
    received = {"a": bytearray(), "b": bytearray()}
    refused = {"a": 0, "b": 0}
    dt = 0.01
    steps = round(duration_s / dt)
    for k in range(steps):
        for side, side_streams in streams.items():
            for i, (pack, hz) in enumerate(side_streams):
                owed[side][i] += hz * dt
                while owed[side][i] >= 1.0 - 1e-9:
                    owed[side][i] -= 1.0
                    frame = pack()
                    if model.write(side, frame) < len(frame):
                        refused[side] += 1
        model.advance((k + 1) * dt)
        for side in received:
            received[side] += model.read(side)
    model.advance(duration_s + 1.0)  # drain: what is on the wire at the end still counts
    for side in received:
        received[side] += model.read(side)
    counters = model.counters()
    capacity = config.serial_bytes_s
    result: dict[str, Any] = {
        "config": {
            "duration_s": duration_s,
            "baud": baud,
            "share": share,
            "loss": loss,
            "latency_ms": latency_ms,
            "setpoint_rate_hz": setpoint_rate_hz,
            "resend_floor_hz": resend_floor_hz,
            "seed": seed,
        },
        "capacity_bytes_s": capacity,
    }
    for direction, plan, far in (
        ("downlink", budget.downlink, "b"),
        ("uplink", budget.uplink, "a"),
    ):
        measured = _measure(bytes(received[far]), duration_s)
        total = sum(v["bytes_s"] for v in measured.values())
        result[direction] = {
            "planned_bytes_s": {s.message: s.bytes_s for s in plan.streams},
            "planned_total_bytes_s": plan.streams_bytes_s,
            "measured_bytes_s": {name: v["bytes_s"] for name, v in measured.items()},
            "measured_rate_hz": {name: v["rate_hz"] for name, v in measured.items()},
            "measured_total_bytes_s": total,
            "measured_share": total / capacity,
            "under_share": total <= share * capacity,
            "frames_refused_by_full_uart": refused["a" if far == "b" else "b"],
        }
    result["link"] = {k: counters[k] for k in ("a_to_b", "b_to_a", "radio_status")}
    return result


def _by_message(data: bytes, seconds: float) -> dict[str, Any]:
    measured = _measure(data, seconds)
    total = sum(v["bytes_s"] for v in measured.values())
    return {
        "bytes_s": {name: round(v["bytes_s"], 1) for name, v in measured.items()},
        "rate_hz": {name: round(v["rate_hz"], 2) for name, v in measured.items()},
        "total_bytes_s": total,
    }


class _Simulator:
    """`python -m sim_bridge --serial DEV:57600` as a child process (UDP API port unused)."""

    def __init__(self, device: str):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            api_port = s.getsockname()[1]
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sim_bridge", "--serial", f"{device}:57600"]
            + ["--no-gcs-port", "--api-port", str(api_port), "--log-level", "WARNING"],
            stdout=subprocess.DEVNULL,
        )

    def __enter__(self) -> _Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class _Tap:
    """Keeps what each host received, with named marks (byte offsets and monotonic times).

    Built inside the emulator's process (RadioEmulatorProcess(config, tap=_Tap)) and used
    through `emu.tap`, so the bytes are counted where the emulator clocks them out."""

    def __init__(self) -> None:
        self.received = {"a": bytearray(), "b": bytearray()}
        self.marks: dict[str, tuple[int, int, float]] = {}

    def __call__(self, side: str, data: bytes) -> None:
        self.received[side] += data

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
            d = _by_message(bytes(data), elapsed)
            d["share_of_capacity"] = d["total_bytes_s"] / capacity_bytes_s
            d["under_share"] = d["total_bytes_s"] <= share * capacity_bytes_s
            out[direction] = d
        return out


async def _offboard_hover(
    path_ground: str, budget, seconds: float, setpoint_rate_hz: float, tap: _Tap
) -> dict[str, Any]:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.offboard import OffboardAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.offboard import VelocityNedYaw

    from gcs.offboard.link_budget_mavsdk import apply_stream_plan

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    handle = await mavsdk.add_any_connection(f"serial://{path_ground}:57600")
    try:
        t0 = time.monotonic()
        system = await mavsdk.first_autopilot(timeout_s=30)
        if system is None:
            raise RuntimeError("no autopilot discovered over the radio")
        discovered_s = time.monotonic() - t0
        results = await apply_stream_plan(system, budget.downlink)
        health_updates = TelemetryAsync(system).subscribe_health()
        async for health in health_updates:
            if health.is_armable:
                break
        await health_updates.aclose()
        await ActionAsync(system).arm()
        armed_s = time.monotonic() - t0
        offboard = OffboardAsync(system)

        async def setpoints(duration: float, down_m_s: float) -> None:
            t_end = time.monotonic() + duration
            while time.monotonic() < t_end:
                await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, down_m_s, 0.0))
                await asyncio.sleep(1.0 / setpoint_rate_hz)

        await setpoints(1.5, 0.0)  # PX4 enters offboard only after ~1 s of setpoints
        await offboard.start()
        await setpoints(2.0, -0.3)
        tap.mark("start")
        await setpoints(seconds, -0.1)
        tap.mark("end")
        await offboard.stop()
        return {
            "discovered_s": discovered_s,
            "armed_s": armed_s,
            "intervals_accepted": sum(r.accepted for r in results),
            "intervals_requested": len(results),
        }
    finally:
        await mavsdk.remove_connection(handle)
        destroy_mavsdk(mavsdk)  # never leave it to the GC: its destructor aborts mid-test


def measure_mavsdk(
    seconds: float = 20.0,
    loss: float = 0.05,
    latency_ms: float = 100.0,
    setpoint_rate_hz: float = 10.0,
    share: float = DEFAULT_SHARE,
    seed: int = 0,
) -> dict[str, Any]:
    """Bytes/s by message each host receives while MAVSDK holds the simulated vehicle in
    offboard over the pty radio, with the default budget applied."""
    budget = link_budget(share=share, setpoint_rate_hz=setpoint_rate_hz, resend_floor_hz=20.0)
    config = RadioLinkConfig(loss=loss, latency_s=latency_ms / 1000.0, seed=seed)
    with RadioEmulatorProcess(config, tap=_Tap) as emu, _Simulator(emu.path_a):
        tap = emu.tap
        flight = asyncio.run(_offboard_hover(emu.path_b, budget, seconds, setpoint_rate_hz, tap))
        counters = emu.counters()
        window = tap.window(config.serial_bytes_s, share)
    return {
        "config": {
            "seconds": seconds,
            "loss": loss,
            "latency_ms": latency_ms,
            "setpoint_rate_hz": setpoint_rate_hz,
            "share": share,
            "seed": seed,
        },
        "flight": flight,
        **window,
        "planned_downlink_bytes_s": budget.downlink.streams_bytes_s,
        "planned_uplink_bytes_s": budget.uplink.streams_bytes_s,
        "air_loss_measured": counters["a_to_b"]["air_loss_fraction"],
        "max_loop_gap_s": counters["max_loop_gap_s"],
    }


# --- missions over the radio --------------------------------------------------------------------
MISSION = Path(__file__).resolve().parents[1] / "examples" / "line-hover-circle-hover-line.json"


def mission_at_speed(speed_m_s: float, directory: Path) -> Path:
    """The example mission with every traversal speed set to speed_m_s [m/s]."""
    mission = json.loads(MISSION.read_text())
    mission["defaults"]["speed"] = speed_m_s
    for segment in mission["segments"]:
        if "speed" in segment:
            segment["speed"] = speed_m_s
    out = directory / f"mission-{speed_m_s:g}.json"
    out.write_text(json.dumps(mission))
    return out


async def _fly_mission(
    path_ground: str, mission: Path, rate_hz: float, share: float, tap: _Tap
) -> dict[str, Any]:
    from gcs.offboard.link_budget import DEFAULT_DOWNLINK, SIM_TRUTH_REQUEST
    from gcs.offboard.link_budget_mavsdk import apply_stream_plan
    from gcs.offboard.mavsdk_vehicle import MavsdkVehicle
    from gcs.offboard.runner import MissionRunner, RunnerConfig, RunnerPhase

    budget = link_budget(
        share=share,
        setpoint_rate_hz=rate_hz,
        resend_floor_hz=20.0,
        downlink_requests=(*DEFAULT_DOWNLINK, SIM_TRUTH_REQUEST),
    )
    vehicle = MavsdkVehicle(f"serial://{path_ground}:57600", telemetry_rate_hz=None)
    try:
        await vehicle.connect(timeout_s=30)
        results = await apply_stream_plan(vehicle.system, budget.downlink)

        def on_tick(status) -> None:
            if status.phase == RunnerPhase.FOLLOW and "start" not in tap.marks:
                tap.mark("start")
            if status.phase in (RunnerPhase.FINISH, RunnerPhase.LANDING) and (
                "start" in tap.marks and "end" not in tap.marks
            ):
                tap.mark("end")

        config = RunnerConfig(rate_hz=rate_hz, connect_timeout_s=30)
        summary = (await MissionRunner(vehicle, mission, config, on_tick=on_tick).run()).to_dict()
    finally:
        await vehicle.close()
    if "start" in tap.marks and "end" not in tap.marks:
        tap.mark("end")
    keys = (
        "outcome",
        "reason",
        "duration_s",
        "achieved_rate_hz",
        "cross_track_rms_m",
        "cross_track_max_m",
        "truth_cross_track_rms_m",
        "truth_cross_track_max_m",
        "telemetry_latency_p50_s",
        "telemetry_latency_p99_s",
    )
    figures = {k: summary.get(k) for k in keys}
    figures["intervals_accepted"] = sum(r.accepted for r in results)
    figures["intervals_requested"] = len(results)
    figures["events"] = [e for e in summary.get("events", []) if e.get("kind") != "guard"]
    return figures


def mission_flight(
    emu: RadioEmulatorProcess,
    config: RadioLinkConfig,
    tap: _Tap,
    speed_m_s: float = 0.5,
    rate_hz: float = 10.0,
    share: float = DEFAULT_SHARE,
) -> dict[str, Any]:
    """The line-hover-circle-hover-line example at speed_m_s, flown by the mission runner on
    MavsdkVehicle over `emu` to the simulator, with the budget (plus ground truth) applied;
    returns the flight summary figures and the link use during path following."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp, _Simulator(emu.path_a):
        mission = mission_at_speed(speed_m_s, Path(tmp))
        figures = asyncio.run(_fly_mission(emu.path_b, mission, rate_hz, share, tap))
    if "start" in tap.marks:
        window = tap.window(config.serial_bytes_s, share)
        figures["downlink_bytes_s"] = window["downlink"]["total_bytes_s"]
        figures["uplink_bytes_s"] = window["uplink"]["total_bytes_s"]
        figures["downlink_by_message"] = window["downlink"]["bytes_s"]
        figures["uplink_by_message"] = window["uplink"]["bytes_s"]
    figures["speed_m_s"] = speed_m_s
    figures["rate_hz"] = rate_hz
    return figures


# --- sweeps over a real pty emulator ------------------------------------------------------------
Flight = Callable[..., dict[str, Any]]


def heartbeat_flight(emu: RadioEmulatorProcess, config: RadioLinkConfig, tap: _Tap) -> dict:
    """Both ends send 1 Hz heartbeats for 10 s; reports heartbeat delivery and the longest gap
    the ground saw (a GCS declares the link lost after 3.5 s without one)."""
    seconds = 10.0
    fds = {
        side: os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        for side, path in (("a", emu.path_a), ("b", emu.path_b))
    }
    macs = {"a": mavlink2.MAVLink(None, 1, 1), "b": mavlink2.MAVLink(None, 255, 190)}
    parsers = {"a": mavlink2.MAVLink(None), "b": mavlink2.MAVLink(None)}
    for p in parsers.values():
        p.robust_parsing = True
    sent = {"a": 0, "b": 0}
    beats: dict[str, list[float]] = {"a": [], "b": []}
    t0 = time.monotonic()
    next_hb = t0
    try:
        while time.monotonic() - t0 < seconds:
            now = time.monotonic()
            if now >= next_hb:
                for side, mav in macs.items():
                    os.write(fds[side], bytes(mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav)))
                    mav.seq = (mav.seq + 1) % 256
                    sent[side] += 1
                next_hb += 1.0
            for side, fd in fds.items():
                try:
                    data = os.read(fd, 4096)
                except BlockingIOError:
                    continue
                for msg in parsers[side].parse_buffer(data) or []:
                    if msg.get_type() == "HEARTBEAT":
                        beats[side].append(time.monotonic() - t0)
            time.sleep(0.005)
    finally:
        for fd in fds.values():
            os.close(fd)
    gaps = [b - a for a, b in zip([0.0, *beats["b"]], [*beats["b"], seconds], strict=True)]
    return {
        "heartbeats_delivered_down": len(beats["b"]) / max(sent["a"], 1),
        "heartbeats_delivered_up": len(beats["a"]) / max(sent["b"], 1),
        "longest_ground_gap_s": max(gaps),
    }


def sweep_over_radio(
    flight: Flight,
    loss_rates: Iterable[float] = (0.0, 0.05, 0.1, 0.2, 0.3),
    latency_ms: float = 100.0,
    seed: int = 0,
    **flight_kwargs: Any,
) -> list[dict[str, Any]]:
    """Run `flight(emu, config, tap, **flight_kwargs)` once per loss rate over a fresh pty
    emulator; one row per run: the flight's figures plus the measured air loss."""
    rows = []
    for loss in loss_rates:
        config = RadioLinkConfig(loss=loss, latency_s=latency_ms / 1000.0, seed=seed)
        with RadioEmulatorProcess(config, tap=_Tap) as emu:
            try:
                figures = flight(emu, config, emu.tap, **flight_kwargs)
            except Exception as exc:  # one failed run must not hide the others
                figures = {"outcome": "error", "reason": f"{type(exc).__name__}: {exc}"}
            counters = emu.counters()
        rows.append(
            {
                "loss": loss,
                **figures,
                "air_loss_measured": counters["a_to_b"]["air_loss_fraction"],
                "max_loop_gap_s": counters["max_loop_gap_s"],
            }
        )
    return rows


def cross_track_sweeps(
    loss_rates: Iterable[float] = (0.0, 0.05, 0.1, 0.2, 0.3),
    setpoint_rates_hz: Iterable[float] = (5.0, 10.0, 20.0),
    speed_m_s: float = 0.5,
) -> dict[str, list[dict[str, Any]]]:
    """Cross-track RMS of the example mission over the radio vs loss rate (10 Hz) and vs
    setpoint rate (5 % loss). Real time: about 80 s per flight."""
    by_loss = sweep_over_radio(mission_flight, loss_rates, speed_m_s=speed_m_s, rate_hz=10.0)
    by_rate = [
        sweep_over_radio(mission_flight, (0.05,), speed_m_s=speed_m_s, rate_hz=hz)[0]
        for hz in setpoint_rates_hz
    ]
    return {"by_loss": by_loss, "by_setpoint_rate": by_rate}


def run(
    model_s: float = 60.0, mavsdk_s: float = 20.0, loss: float = 0.05, missions: bool = True
) -> dict[str, Any]:
    """The figures: budgeted traffic through the link model (no loss and `loss`); MAVSDK in
    offboard over the pty radio for mavsdk_s seconds (0 skips it); with missions the
    cross-track sweeps (8 real-time flights, about 11 minutes)."""
    out: dict[str, Any] = {
        "model": model_traffic(duration_s=model_s, loss=0.0),
        "model_lossy": model_traffic(duration_s=model_s, loss=loss),
    }
    if mavsdk_s > 0:
        out["mavsdk"] = measure_mavsdk(seconds=mavsdk_s, loss=loss)
    if missions:
        out["cross_track"] = cross_track_sweeps()
    return out


def _print_direction(name: str, d: dict, planned: dict | None = None) -> None:
    print(
        f"  {name}: {d['total_bytes_s']:.0f} B/s"
        + (f" ({d['share_of_capacity']:.1%} of capacity)" if "share_of_capacity" in d else "")
    )
    for msg, bps in d["bytes_s"].items():
        p = planned.get(msg) if planned else None
        shown = f"  planned {p:7.1f}" if p is not None else ""
        print(f"    {msg:<32}{bps:8.1f} B/s{shown}")


def main(argv: list[str] | None = None) -> int:
    """CLI entry: a table, or one JSON object with --json."""
    parser = argparse.ArgumentParser(prog="python -m bench.radio_bench", description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--duration", type=float, default=60.0, help="model time [s]")
    parser.add_argument("--loss", type=float, default=0.05, help="random air-packet loss")
    parser.add_argument(
        "--mavsdk",
        type=float,
        default=20.0,
        metavar="S",
        help="seconds of MAVSDK offboard over the pty radio (0: skip)",
    )
    parser.add_argument("--heartbeats", action="store_true", help="heartbeat sweep over ptys")
    parser.add_argument(
        "--no-missions", action="store_true", help="skip the cross-track sweeps (~11 min)"
    )
    args = parser.parse_args(argv)
    result = run(
        model_s=args.duration, mavsdk_s=args.mavsdk, loss=args.loss, missions=not args.no_missions
    )
    if args.heartbeats:
        result["heartbeat_sweep"] = sweep_over_radio(heartbeat_flight)
    if args.json:
        from gcs.cli.output import emit_json

        emit_json(result)
        return 0
    for key in ("model", "model_lossy"):
        r = result[key]
        print(f"link model, loss {r['config']['loss']:.0%}:")
        for direction in ("downlink", "uplink"):
            d = r[direction]
            shown = {
                "total_bytes_s": d["measured_total_bytes_s"],
                "bytes_s": d["measured_bytes_s"],
                "share_of_capacity": d["measured_share"],
            }
            _print_direction(direction, shown, d["planned_bytes_s"])
    if "mavsdk" in result:
        m = result["mavsdk"]
        print(
            f"MAVSDK <-> simulator over the pty radio, loss {m['config']['loss']:.0%}, "
            f"{m['window_s']:.1f} s window (discovered {m['flight']['discovered_s']:.2f} s, "
            f"armed {m['flight']['armed_s']:.2f} s):"
        )
        _print_direction("downlink", m["downlink"])
        _print_direction("uplink", m["uplink"])
    for row in result.get("heartbeat_sweep", []):
        print(
            f"loss {row['loss']:.2f}: heartbeats down {row['heartbeats_delivered_down']:.0%} "
            f"up {row['heartbeats_delivered_up']:.0%}, "
            f"longest gap {row['longest_ground_gap_s']:.1f} s"
        )
    sweeps = result.get("cross_track", {})
    for name, rows in sweeps.items():
        print(f"cross-track {name.replace('_', ' ')}:")
        for row in rows:
            rms = row.get("truth_cross_track_rms_m")
            print(
                f"  loss {row['loss']:.2f} rate {row.get('rate_hz', 0):g} Hz: {row['outcome']}, "
                f"truth RMS {rms if rms is None else round(rms, 3)} m, "
                f"down {row.get('downlink_bytes_s', 0):.0f} B/s up "
                f"{row.get('uplink_bytes_s', 0):.0f} B/s, emulator gap "
                f"{row['max_loop_gap_s']:.2f} s"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
