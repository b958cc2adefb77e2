"""`gcs fly --travel-planner`: the coefficient planner from the command line, in-process and
over MAVLink (the range readings through MAVSDK: DISTANCE_SENSOR by the telemetry plugin,
OBSTACLE_DISTANCE by MavlinkDirect, gcs.offboard.range_mavsdk).

The scenario is scenarios/coefficient-planner/box-never-leaves.json: a warehouse aisle, a
1 m box appears on the path at 14 m north (face at 13.5 m) and never leaves; the planner
stops short of it, waits 10 s, reverses along the path to the hover at 8 m and lands.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "coefficient-planner" / "box-never-leaves.json"
BOX_FACE_N_M = 13.5
# The planner's stop: 1.02-1.06 m from the vehicle's centre to the face measured in
# test_travel_planner_flight (the same >0.9 m bound as there).
MIN_GAP_M = 0.9


def _inputs(tmp_path: Path) -> tuple[Path, Path, Path]:
    doc = json.loads(SCENARIO.read_text())
    out = []
    for key in ("mission", "world", "travel_planner"):
        p = tmp_path / f"{key}.json"
        p.write_text(json.dumps(doc[key]))
        out.append(p)
    return out[0], out[1], out[2]


def _check_flight(summary: dict, record: Path) -> None:
    assert summary["outcome"] == "aborted", summary["reason"]
    assert summary["reason"] == "travel planner requested land"
    assert any(e["kind"] == "travel-planner" and e["detail"] == "land"
               for e in summary["events"]), summary["events"]
    rows = list(csv.DictReader(record.open()))
    north = [float(r["truth_n_m"]) for r in rows if r["truth_n_m"]]
    peak = max(north)
    assert peak < BOX_FACE_N_M - MIN_GAP_M, f"came within {BOX_FACE_N_M - peak:.2f} m"
    after = north[north.index(peak):]
    assert min(after) < 9.0, "did not reverse to the hover at 8 m"
    assert any(float(r["eta_trav_m_s"]) < 0.0 for r in rows if r["eta_trav_m_s"])
    assert summary["landed"] and summary["disarmed"]


def test_fly_in_process_stops_reverses_and_lands(tmp_path, capsys):
    mission, world, planner = _inputs(tmp_path)
    record = tmp_path / "flight.csv"
    rc = main(["fly", str(mission), "--in-process", "--world", str(world),
               "--vehicle", "typhoon_h480", "--travel-planner", str(planner),
               "--record", str(record), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert rc == 1  # the mission did not complete: the planner landed it
    _check_flight(summary, record)


def test_bad_planner_settings_are_located_bad_input(tmp_path, capsys):
    mission, _, _ = _inputs(tmp_path)
    bad = tmp_path / "planner.json"
    bad.write_text(json.dumps({"decel": 1.0}))
    rc = main(["fly", str(mission), "--in-process", "--travel-planner", str(bad), "--json"])
    (problem,) = json.loads(capsys.readouterr().out)["problems"]
    assert rc == 2 and problem["loc"] == "--travel-planner"
    assert "unknown travel planner setting(s) ['decel']" in problem["msg"]


@pytest.mark.mavlink
@pytest.mark.slow
@pytest.mark.realtime  # a MAVSDK flight on the wall clock at 2x
def test_fly_over_mavlink_reads_the_sensors_through_mavsdk(tmp_path):
    mission, world, planner = _inputs(tmp_path)
    record = tmp_path / "flight.csv"
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli.main", "fly", str(mission), "--sim", "--sim-speed", "2",
         "--world", str(world), "--vehicle", "typhoon_h480", "--travel-planner", str(planner),
         "--record", str(record), "--json"],
        capture_output=True, text=True, timeout=240, cwd=ROOT,
    )
    assert proc.returncode == 1, proc.stderr[-2000:]
    _check_flight(json.loads(proc.stdout), record)
