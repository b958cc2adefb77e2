"""Real MAVSDK flights against the MAVLink simulator subprocess (python -m sim_bridge).

Each test starts its own simulator on free loopback ports at SPEED x real time; the runner's
clock runs at the same speed, so every time below is in simulated seconds.
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from contract.modes import FlightMode  # noqa: E402
from gcs.mission.model import Mission  # noqa: E402
from gcs.offboard.mavsdk_vehicle import (
    MavsdkVehicle,  # noqa: E402
    RealClock,  # noqa: E402
)
from gcs.offboard.record import read_record  # noqa: E402
from gcs.offboard.runner import MissionRunner  # noqa: E402
from gcs.sim_launcher import SimProcess, free_udp_port  # noqa: E402
from tests.flight_kit import (  # noqa: E402
    EXAMPLE,
    LEAVES_FENCE,
    ROOT,
    Script,
    example_at,
    short_line,
)
from tests.flight_kit import speed_scaled_config as config  # noqa: E402

pytestmark = [pytest.mark.mavlink, pytest.mark.slow]

# simulated seconds per wall-clock second (the watchdog test runs at 1): the 50 Hz ground loop
# then needs 100 Hz of wall clock, the ceiling docs/testing.md sets for wire flights
SPEED = 2.0
HOLD_CUSTOM_MODE = (4 << 16) | (3 << 24)
RTL_CUSTOM_MODE = (4 << 16) | (5 << 24)




class Pilot:
    """A second ground station (pymavlink) on the simulator's GCS port: sees heartbeats,
    sends mode changes."""

    def __init__(self, port: int):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
        self.modes: list[tuple[float, int]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            msg = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if msg is not None and msg.get_srcComponent() == 1:
                self.modes.append((time.monotonic(), int(msg.custom_mode)))

    def wait_heartbeat(self, timeout_s: float = 10.0) -> None:
        t_end = time.monotonic() + timeout_s
        while not self.modes:
            assert time.monotonic() < t_end, "no heartbeat on the GCS port"
            time.sleep(0.05)

    def set_mode(self, main: int, sub: int) -> None:
        self.conn.mav.command_long_send(1, 1, 176, 0, 1, main, sub, 0, 0, 0, 0)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.conn.close()


async def fly(mission, tmp_path, script=None, sim=None, **cfg):
    sim = sim or SimProcess(speed=SPEED)
    if sim.proc is None:
        sim.start()
    vehicle = MavsdkVehicle(sim.url, clock=RealClock(speed=sim.speed))
    relaxed = cfg.pop("relaxed", True)
    runner = MissionRunner(
        vehicle, mission, config(tmp_path, sim.speed, relaxed, **cfg), on_tick=script
    )
    if script is not None:
        script.runner, script.vehicle = runner, vehicle
    try:
        summary = await runner.run()
        rec = tmp_path / "rec.csv"
        rows = read_record(rec) if rec.exists() else []
        return summary, rows, vehicle, runner
    except BaseException:
        await vehicle.close()
        sim.stop()
        raise


def col(rows, name):
    return np.array([float(r[name]) if r[name] != "" else np.nan for r in rows])


async def test_example_mission_end_to_end_over_mavsdk(tmp_path):
    sim = SimProcess(speed=SPEED)
    try:
        summary, rows, vehicle, _ = await fly(example_at(0.5), tmp_path, sim=sim)
        await vehicle.close()
    finally:
        sim.stop()
    assert summary.outcome == "completed", (summary.reason, sim.log_text()[-2000:])
    assert [s.index for s in summary.segments] == [0, 1, 2, 3, 4]
    assert [s.kind for s in summary.segments] == ["line", "hover", "circle", "hover", "line"]
    for hover in (summary.segments[1], summary.segments[3]):
        assert abs(hover.duration_s - 3.0) < 0.5, hover
    assert summary.truth_cross_track_rms_m is not None
    assert summary.truth_cross_track_rms_m < 0.10
    assert summary.landed and summary.disarmed
    assert not np.isnan(
        col([r for r in rows if r["phase"] == "follow"], "truth_cross_track_m")
    ).all()


async def test_pause_holds_then_reverse_flies_back_over_mavsdk(tmp_path):
    marks = {}

    def pause(st):
        marks["pause"] = st.t_s
        script.runner.pause(ramp_s=1.0)

    def reverse(st):
        marks["reverse"] = st.t_s
        marks["x"] = st.pos_ned_m[0]
        script.runner.reverse(ramp_s=1.0)
        script.runner.resume(ramp_s=1.0)

    def stop(st):
        script.runner.hold()

    script = Script([(5.0, pause), (13.0, reverse), (21.0, stop)])
    sim = SimProcess(speed=SPEED)
    try:
        summary, rows, vehicle, _ = await fly(short_line(), tmp_path, script=script, sim=sim)
        await vehicle.close()
    finally:
        sim.stop()
    assert summary.outcome == "aborted", summary.reason
    t = col(rows, "t_s")
    pts = np.stack([col(rows, k) for k in ("truth_n_m", "truth_e_m", "truth_d_m")], axis=1)
    win = (t >= marks["pause"] + 2.0) & (t <= marks["pause"] + 7.0) & ~np.isnan(pts[:, 0])
    # the 5 s hold is covered by samples (the runner skips ticks that fall behind, so a
    # count of rows would measure the machine's load, not the hold)
    tw = t[win]
    assert win.sum() >= 20 and tw[-1] - tw[0] >= 4.5 and np.max(np.diff(tw)) < 1.0, (
        win.sum(), tw[-1] - tw[0], np.max(np.diff(tw)))
    held = pts[win]
    assert np.max(np.linalg.norm(held - held[0], axis=1)) < 0.2
    back = (t > marks["reverse"] + 3.0) & ~np.isnan(pts[:, 0])
    assert pts[back][-1, 0] < marks["x"] - 1.5  # flew back along the line
    assert np.max(np.abs(pts[back][:, 1])) < 0.15


@pytest.mark.realtime  # "within a second" of the wall clock, with the default watchdog
async def test_killed_guidance_task_gets_hold_within_a_second(tmp_path):
    marks = {}

    def kill(st):
        marks["t"] = st.t_s
        marks["p"] = np.array(script.vehicle.snapshot().truth_pos_ned_m)
        script.runner.guidance_task.cancel()

    script = Script([(4.0, kill)])
    sim = SimProcess(speed=1.0)  # real time: "within 1 s" with the default watchdog
    try:
        summary, _, vehicle, _ = await fly(
            short_line(), tmp_path, script=script, sim=sim, relaxed=False
        )
        held = None
        clock = vehicle.clock
        t_end = clock.now() + 8.0
        while clock.now() < t_end:
            if vehicle.snapshot().flight_mode == FlightMode.HOLD:
                held = clock.now()
                break
            await clock.sleep(0.1)
        await clock.sleep(marks["t"] + 4.0 - clock.now())
        p1 = np.array(vehicle.snapshot().truth_pos_ned_m)
        await clock.sleep(1.0)
        p2 = np.array(vehicle.snapshot().truth_pos_ned_m)
        await vehicle.close()
    finally:
        sim.stop()
    assert summary.outcome == "failsafe" and "watchdog commanded Hold" in summary.reason
    commanded = [t for t, k, d in summary.events if k == "watchdog" and "Hold commanded" in d]
    assert commanded and commanded[0] - marks["t"] < 1.0
    assert held is not None, "telemetry never showed HOLD"
    assert vehicle.emergency_holds == 1
    # not flying on at 0.5 m/s: settled near where it was killed, and still
    assert np.linalg.norm(p1 - marks["p"]) < 0.35
    assert np.linalg.norm(p2 - p1) < 0.05


async def test_pilot_mode_change_stops_streaming_and_is_reported(tmp_path):
    sim = SimProcess(speed=SPEED)
    sim.start()
    pilot = Pilot(sim.gcs_port)
    marks = {}

    def take_over(st):
        marks["t"] = st.t_s
        pilot.set_mode(4, 5)  # Return, from the other ground station

    script = Script([(3.0, take_over)])
    try:
        await asyncio.get_running_loop().run_in_executor(None, pilot.wait_heartbeat)
        summary, _, vehicle, _ = await fly(
            short_line(), tmp_path, script=script, sim=sim, wait_disarm=False
        )
        t_report = vehicle.clock.now()
        await asyncio.sleep(2.5)  # wall: two more heartbeats
        await vehicle.close()
    finally:
        pilot.close()
        sim.stop()
    assert summary.outcome == "pilot-takeover"
    assert "RETURN_TO_LAUNCH" in summary.reason and "not fighting" in summary.reason
    assert t_report - marks["t"] < 2.5 * SPEED  # reported within ~two heartbeats
    # the pilot's mode stands: from the first RTL heartbeat on, the GCS never takes the vehicle
    # back to Offboard. RTL may land and disarm inside the 2.5 s window (a short line at 2x);
    # the autopilot then switches itself to Hold, as PX4's Commander does on disarm after
    # Land/RTL (sim_bridge.autopilot.arming._after_disarm), so Hold after RTL is not the GCS.
    modes = [m for _, m in pilot.modes]
    assert RTL_CUSTOM_MODE in modes, modes
    after = modes[modes.index(RTL_CUSTOM_MODE):]
    assert set(after) <= {RTL_CUSTOM_MODE, HOLD_CUSTOM_MODE}, after


async def test_geofence_leaving_mission_is_refused_before_takeoff(tmp_path):
    unchecked = Mission.model_validate(LEAVES_FENCE)
    sim = SimProcess(speed=SPEED)
    try:
        summary, _, vehicle, _ = await fly(unchecked, tmp_path, sim=sim)
        await vehicle.connect(10.0)
        await vehicle.clock.sleep(2.0 * SPEED)
        armed = vehicle.snapshot().armed
        await vehicle.close()
    finally:
        sim.stop()
    assert summary.outcome == "refused"
    assert "segment 1 (circle) leaves the limits: geofence radius" in summary.reason
    assert armed is False


def test_cli_refuses_a_fence_leaving_mission_naming_the_segment(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(LEAVES_FENCE))
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli.main", "fly", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert proc.returncode == 2, proc.stderr  # bad input: checked before any connection
    out = json.loads(proc.stdout)
    assert out["ok"] is False
    assert any(p["loc"] == "segments[1]" and "geofence" in p["msg"] for p in out["problems"])


def test_cli_connect_to_nothing_fails_within_timeout(tmp_path):
    url = f"udpin://127.0.0.1:{free_udp_port()}"
    t0 = time.monotonic()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "gcs.cli.main",
            "fly",
            str(EXAMPLE),
            "--connect",
            url,
            "--connect-timeout",
            "1",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    elapsed = time.monotonic() - t0
    assert proc.returncode == 1, proc.stderr  # the flight could not happen (0/1/2 convention)
    out = json.loads(proc.stdout)
    assert out["outcome"] == "refused"
    assert out["reason"] == f"connect: no autopilot at {url}: nothing answered within 1 s"
    assert elapsed < 15.0
