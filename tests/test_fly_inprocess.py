"""The mission runner flying the in-process simulator (SimVehicle, lockstep clock).

Real runner, real sequencer, real SimCore (JSBSim) + Autopilot; only the transport differs
from a MAVLink flight. Times are simulated seconds.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gcs.mission.io import load_mission
from gcs.mission.model import Mission
from gcs.offboard.record import read_record
from gcs.offboard.runner import MissionRunner, RunnerConfig
from gcs.offboard.sim_vehicle import SimVehicle
from sim_bridge.world import EstimateOffset, EstimationModel, World
from tests.flight_kit import EXAMPLE, LEAVES_FENCE, Script, example_at, short_line


async def fly(mission, *, tmp_path, script=None, world=None, **cfg):
    vehicle = SimVehicle(world=world, seed=1)
    rec = tmp_path / "rec.csv"
    runner = MissionRunner(vehicle, mission, RunnerConfig(record_path=rec, **cfg), on_tick=script)
    if script is not None:
        script.runner, script.vehicle = runner, vehicle
    try:
        summary = await runner.run()
    finally:
        await vehicle.close()
    rows = read_record(rec) if rec.exists() else []
    return summary, rows, vehicle, runner


def col(rows, name, phase=None):
    """One column as floats (NaN where empty), rows of `phase` only if given."""
    return np.array(
        [
            float(r[name]) if r[name] != "" else np.nan
            for r in rows
            if phase is None or r["phase"] == phase
        ]
    )


async def test_example_mission_end_to_end_at_half_a_metre_per_second(tmp_path):
    summary, rows, vehicle, _ = await fly(example_at(0.5), tmp_path=tmp_path)
    assert summary.outcome == "completed", summary.reason
    assert [s.index for s in summary.segments] == [0, 1, 2, 3, 4]
    assert [s.kind for s in summary.segments] == ["line", "hover", "circle", "hover", "line"]
    for hover in (summary.segments[1], summary.segments[3]):
        assert abs(hover.duration_s - 3.0) < 0.5
    assert summary.truth_cross_track_rms_m < 0.10
    assert summary.landed and summary.disarmed
    assert vehicle.autopilot.armed is False
    # the record holds every follow tick at 50 Hz with truth beside the estimate
    t = col(rows, "t_s", "follow")
    assert np.median(np.diff(t)) == pytest.approx(0.02, abs=1e-6)
    assert not np.isnan(col(rows, "truth_cross_track_m", "follow")).any()


async def test_pause_holds_on_the_path_then_resume_completes(tmp_path):
    marks = {}

    def pause(st):
        marks["pause"] = st.t_s
        script.runner.pause(ramp_s=1.0)

    def resume(st):
        marks["resume"] = st.t_s
        script.runner.resume(ramp_s=1.0)

    script = Script([(4.0, pause), (11.0, resume)])
    summary, rows, _, _ = await fly(short_line(), tmp_path=tmp_path, script=script)
    assert summary.outcome == "completed", summary.reason
    # from 2 s after the pause (1 s ramp + braking) for 5 s: within 0.2 m of where it stopped
    t = col(rows, "t_s")
    n, e, d = (col(rows, k) for k in ("truth_n_m", "truth_e_m", "truth_d_m"))
    win = (t >= marks["pause"] + 2.0) & (t <= marks["pause"] + 7.0)
    pts = np.stack([n[win], e[win], d[win]], axis=1)
    assert win.sum() > 240
    assert np.max(np.linalg.norm(pts - pts[0], axis=1)) < 0.2
    assert np.max(np.abs(e[win])) < 0.2 and np.max(np.abs(d[win] + 1.5)) < 0.2  # on the path
    eta = col(rows, "eta_trav_m_s")
    assert np.all(np.abs(eta[win]) < 1e-9)
    assert n[-1] > 7.5  # and after resume it went on to the end


async def test_reverse_flies_back_along_the_path(tmp_path):
    marks = {}

    def rev(st):
        marks["x"] = st.pos_ned_m[0]
        marks["t"] = st.t_s
        script.runner.reverse(ramp_s=1.0)

    def stop(st):
        script.runner.hold()

    script = Script([(8.0, rev), (16.0, stop)])
    summary, rows, vehicle, _ = await fly(short_line(), tmp_path=tmp_path, script=script)
    assert summary.outcome == "aborted" and "hold" in summary.reason
    t, n, e = col(rows, "t_s"), col(rows, "truth_n_m"), col(rows, "truth_e_m")
    after = t > marks["t"] + 3.0
    assert n[after][-1] < marks["x"] - 2.0  # flew back more than 2 m
    assert np.all(np.diff(n[after]) < 0.01)  # monotonically back
    assert np.max(np.abs(e[after])) < 0.1  # along the line
    assert vehicle.autopilot.mode.name == "HOLD"


async def test_killing_the_guidance_task_gets_hold_from_the_watchdog(tmp_path):
    marks = {}

    def kill(st):
        marks["t"] = st.t_s
        marks["p"] = script.vehicle.core.truth.pos_ned_m.copy()
        script.runner.guidance_task.cancel()

    script = Script([(5.0, kill)])
    summary, _, vehicle, runner = await fly(short_line(), tmp_path=tmp_path, script=script)
    assert summary.outcome == "failsafe"
    assert "watchdog commanded Hold" in summary.reason
    trip = [
        t for t, kind, detail in summary.events if kind == "watchdog" and "Hold commanded" in detail
    ]
    assert trip and trip[0] - marks["t"] < 1.0
    assert vehicle.emergency_holds == 1
    assert vehicle.autopilot.mode.name == "HOLD"
    # the vehicle stops instead of flying on with the last velocity (0.5 m/s): 4 s after the
    # kill it has settled within 0.35 m of where it was killed (flying on would be 2 m)
    vehicle.sim_clock.advance(marks["t"] + 4.0 - vehicle.clock.now())
    assert np.linalg.norm(vehicle.core.truth.pos_ned_m - marks["p"]) < 0.35
    assert np.linalg.norm(vehicle.core.truth.vel_ned_m_s) < 0.05


async def test_pilot_takeover_stops_streaming_and_is_reported(tmp_path):
    marks = {}

    def pilot(st):
        marks["t"] = st.t_s
        marks["sent"] = script.vehicle.setpoints_sent
        script.vehicle.autopilot.rtl(st.t_s)  # a pilot (or QGC) switching to Return

    script = Script([(3.0, pilot)])
    summary, _, vehicle, _ = await fly(
        short_line(), tmp_path=tmp_path, script=script, wait_disarm=False
    )
    assert summary.outcome == "pilot-takeover"
    assert "RETURN_TO_LAUNCH" in summary.reason and "not fighting" in summary.reason
    # detected within a heartbeat period; nothing sent afterwards; the pilot's mode stands
    assert vehicle.setpoints_sent - marks["sent"] <= 1.0 * 50 + 1
    assert vehicle.autopilot.mode.name == "RTL"


async def test_stale_telemetry_brakes_then_holds(tmp_path):
    def outage(st):
        script.vehicle.telemetry_outages.append((st.t_s, st.t_s + 5.0))

    script = Script([(3.0, outage)])
    summary, rows, vehicle, _ = await fly(short_line(), tmp_path=tmp_path, script=script)
    assert summary.outcome == "failsafe" and "no position estimate" in summary.reason
    stales = [r["stale"] for r in rows]
    assert "brake" in stales
    brake = [r for r in rows if r["stale"] == "brake"]
    assert all(float(r["sp_vn_m_s"]) == 0.0 for r in brake)
    assert len(brake) == pytest.approx(0.5 * 50, abs=2)
    assert vehicle.autopilot.mode.name == "HOLD"


async def test_geofence_leaving_mission_is_refused_before_takeoff(tmp_path):
    raw = LEAVES_FENCE
    # Through the mission file: validation names the segment.
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(raw))
    summary, _, vehicle, _ = await fly(path, tmp_path=tmp_path)
    assert summary.outcome == "refused"
    assert "segments[1]" in summary.reason and "geofence" in summary.reason
    assert vehicle.core is None or not vehicle.autopilot.armed
    # A Mission object that skipped validation: the runner's own preflight still refuses it.
    unchecked = Mission.model_validate(raw)
    summary, _, vehicle, _ = await fly(unchecked, tmp_path=tmp_path)
    assert summary.outcome == "refused"
    assert "segment 1 (circle) leaves the limits: geofence radius by" in summary.reason
    assert vehicle.core is None or vehicle.autopilot.armed is False
    assert vehicle.core is None or vehicle.core.t_s < 1.0


async def test_estimate_reset_is_detected_and_the_flight_goes_on(tmp_path):
    # 12 s into the flight the estimate jumps 1 m east (a loop closure) for good.
    world = World(estimation=EstimationModel(offsets=(EstimateOffset(12.0, None, (0, 1.0, 0)),)))
    summary, rows, _, _ = await fly(short_line(), tmp_path=tmp_path, world=world)
    assert summary.outcome == "completed", summary.reason
    assert summary.estimate_resets == 1
    ev = [d for _, k, d in summary.events if k == "estimate-reset"]
    assert ev and "reset_counter 0 -> 1" in ev[0]
    # after the jump the vehicle flies the path in its (shifted) estimate: truth 1 m west
    e_truth = col(rows, "truth_e_m")
    assert e_truth[-1] == pytest.approx(-1.0, abs=0.15)


async def test_trajectory_controller_flies_the_same_mission(tmp_path):
    summary, rows, _, _ = await fly(short_line(), tmp_path=tmp_path, controller="trajectory")
    assert summary.outcome == "completed", summary.reason
    assert set(r["sp_kind"] for r in rows if r["phase"] == "follow") == {"position"}
    assert summary.truth_cross_track_rms_m < 0.10


async def test_mission_from_file_and_bad_file(tmp_path):
    summary, _, _, _ = await fly(tmp_path / "missing.json", tmp_path=tmp_path)
    assert summary.outcome == "refused" and "missing.json" in summary.reason
    assert load_mission(EXAMPLE).name  # the example itself is valid
