"""Flights over the pty radio emulator for the radio bench (real time, real MAVSDK).

`measure_mavsdk()`: MAVSDK holds the simulated vehicle in offboard over the radio with the
default budget applied; bytes/s by message each host receives. `mission_flight()`: the
line-hover-circle-hover-line example flown by the mission runner on MavsdkVehicle over the
radio. `heartbeat_flight()`: 1 Hz heartbeats both ways, delivery and the longest ground gap.
`sweep_over_radio(flight, ...)` runs any of them once per loss rate over a fresh emulator;
`cross_track_sweeps()` the example mission per loss rate and per setpoint rate.
"""

from __future__ import annotations

import asyncio
import json
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from bench.radio_kit import ReceivedTap, SerialSimulator
from gcs.offboard.link_budget import DEFAULT_SHARE, link_budget
from gcs.offboard.mavsdk_lifetime import destroy_mavsdk, destroy_plugins
from sim_bridge.radio_link import RadioLinkConfig
from sim_bridge.radio_process import RadioEmulatorProcess


async def _offboard_hover(
    path_ground: str, budget, seconds: float, setpoint_rate_hz: float, tap: ReceivedTap
) -> dict[str, Any]:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.offboard import OffboardAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.offboard import VelocityNedYaw

    from gcs.offboard.link_budget_mavsdk import apply_stream_plan

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    handle = await mavsdk.add_any_connection(f"serial://{path_ground}:57600")
    plugins: list = []  # destroyed here before the instance (gcs.offboard.mavsdk_lifetime)
    try:
        t0 = time.monotonic()
        system = await mavsdk.first_autopilot(timeout_s=30)
        if system is None:
            raise RuntimeError("no autopilot discovered over the radio")
        discovered_s = time.monotonic() - t0
        results = await apply_stream_plan(system, budget.downlink)
        telemetry, action, offboard = (TelemetryAsync(system), ActionAsync(system),
                                       OffboardAsync(system))
        plugins += [telemetry, action, offboard]
        health_updates = telemetry.subscribe_health()
        async for health in health_updates:
            if health.is_armable:
                break
        await health_updates.aclose()
        await action.arm()
        armed_s = time.monotonic() - t0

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
        destroy_plugins(*plugins)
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
    with RadioEmulatorProcess(config, tap=ReceivedTap) as emu, SerialSimulator(emu.path_a):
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
    path_ground: str, mission: Path, rate_hz: float, share: float, tap: ReceivedTap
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
    tap: ReceivedTap,
    speed_m_s: float = 0.5,
    rate_hz: float = 10.0,
    share: float = DEFAULT_SHARE,
) -> dict[str, Any]:
    """The line-hover-circle-hover-line example at speed_m_s, flown by the mission runner on
    MavsdkVehicle over `emu` to the simulator, with the budget (plus ground truth) applied;
    returns the flight summary figures and the link use during path following."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp, SerialSimulator(emu.path_a):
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


def heartbeat_flight(emu: RadioEmulatorProcess, config: RadioLinkConfig, tap: ReceivedTap) -> dict:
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
        with RadioEmulatorProcess(config, tap=ReceivedTap) as emu:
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
