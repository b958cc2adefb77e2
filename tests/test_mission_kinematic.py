"""Kinematic flights (x' = V(x)) of every example mission, and the `gcs mission` commands."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gcs.cli.main import main
from gcs.mission import load_mission
from gcs.mission.kinematic import fly_kinematic

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
EXAMPLE_FILES = sorted(EXAMPLES.glob("*.json"))
DT = 0.02


@pytest.fixture(scope="module")
def flights():
    return {f.stem: fly_kinematic(load_mission(f), dt_s=DT) for f in EXAMPLE_FILES}


def test_there_are_the_three_examples():
    assert {f.stem for f in EXAMPLE_FILES} >= {"thesis-circle", "line-hover-circle-hover-line",
                                               "fig52-line"}


@pytest.mark.parametrize("name", [f.stem for f in EXAMPLE_FILES])
def test_every_example_completes_visiting_segments_in_order(flights, name):
    r = flights[name]
    n = len(load_mission(EXAMPLES / f"{name}.json").segments)
    assert r.ended == "complete"
    assert r.segments_visited == list(range(n))
    # Starting on the path, the ideal vehicle stays on it to within one step's overshoot.
    assert r.max_distance_m < 0.2 * DT + 1e-3


def test_thesis_circle_flies_two_turns_in_the_nominal_time(flights):
    r = flights["thesis-circle"]
    # 2 turns of 2 pi 2 m at 0.2 m/s = 125.66 s, plus half the 2 s start ramp.
    assert r.duration_s == pytest.approx(4 * math.pi * 2.0 / 0.2 + 1.0, abs=2 * DT)
    centre = np.array([2.0, 0.0])
    radii = np.linalg.norm(r.positions_ned_m[:, :2] - centre, axis=1)
    assert np.all(np.abs(radii - 2.0) < 1e-3)
    # Never near the obstacle at the centre (radius 0.4 m).
    assert radii.min() > 1.99


def test_hover_durations_are_honoured(flights):
    r = flights["line-hover-circle-hover-line"]
    assert r.hover_times_s == {1: pytest.approx(3.0, abs=DT + 1e-9),
                               3: pytest.approx(3.0, abs=DT + 1e-9)}
    # While a hover is active the vehicle stays at the hover point.
    held = r.positions_ned_m[r.segment_indices == 1]
    assert np.max(np.linalg.norm(held - (4.0, 0.0, -1.2), axis=1)) < 0.01


def test_fig52_reversal_returns_along_the_line(flights):
    r = flights["fig52-line"]
    t, north = r.times_s, r.positions_ned_m[:, 0]
    lateral = np.linalg.norm(r.positions_ned_m[:, 1:] - (0.0, -1.2), axis=1)
    assert np.max(lateral) < 1e-9  # the whole flight stays on the line
    i15 = np.searchsorted(t, 15.0)
    # Out at 0.2 m/s (with the 2 s start ramp): 2.8 m at t = 15 s, the thesis's ~3 m.
    assert north[i15] == pytest.approx(2.8, abs=0.01)
    assert np.all(np.diff(north[:i15]) >= 0.0)
    # Reversed at 15 s: back at 0.2 m/s, reaching the start at ~29 s, then held there.
    back = (t > 15.0) & (t < 28.9)
    assert np.allclose(np.diff(north[back]) / DT, -0.2, atol=1e-6)
    held = (t > 29.2) & (t < 35.0)
    assert np.max(np.abs(north[held])) < 0.005
    kinds = [(e.kind, round(e.t_s, 2)) for e in r.events]
    assert ("speed", 15.0) in kinds and ("speed", 35.0) in kinds
    assert any(k == "hold_start" and 28.9 <= ts <= 29.1 for k, ts in kinds)
    # Then forward again to the end of the line.
    assert r.final_pos_ned_m[0] == pytest.approx(10.0, abs=0.2 * DT)


def test_a_start_off_the_path_converges_onto_it():
    m = load_mission(EXAMPLES / "thesis-circle.json")
    r = fly_kinematic(m, start_ned_m=(0.0, 0.0, -3.0), max_time_s=40.0)
    assert r.ended == "timeout"  # 40 s is less than two turns
    d = r.distances_m
    assert d[0] == pytest.approx(math.hypot(0.0, 1.8)) and d[-1] < 0.01
    assert np.all(np.diff(d) <= 1e-9)


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_validate_ok_and_json(capsys):
    code, out, _ = run_cli(capsys, "mission", "validate", str(EXAMPLES / "thesis-circle.json"))
    assert code == 0 and out.count("\n") == 1 and out.startswith("OK ")
    assert "1 segment (1 circle)" in out and "25.13 m" in out
    code, out, _ = run_cli(capsys, "mission", "validate",
                           str(EXAMPLES / "thesis-circle.json"), "--json")
    obj = json.loads(out)
    assert code == 0 and obj["valid"] and obj["summary"]["segments"] == 1


def test_cli_validate_lists_every_problem(capsys, tmp_path):
    bad = json.loads((EXAMPLES / "line-hover-circle-hover-line.json").read_text())
    bad["segments"][2]["radius"] = -2.0
    bad["segments"][1]["duration_s"] = -1.0
    bad["segments"][4]["speed"] = 7.0
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    code, out, _ = run_cli(capsys, "mission", "validate", str(f))
    assert code == 1
    assert "segments[2].radius: must be > 0 (got -2.0)" in out
    assert "segments[1].duration_s: must be >= 0 (got -1.0)" in out
    assert "segments[4].speed: 7.0 m/s is above the limit of 3.0 m/s" in out
    code, out, _ = run_cli(capsys, "mission", "validate", str(f), "--max-speed", "10",
                           "--json")
    obj = json.loads(out)
    assert code == 1 and not obj["valid"]
    assert {p["loc"] for p in obj["problems"]} == {"segments[2].radius",
                                                   "segments[1].duration_s"}


def test_cli_field(capsys):
    f = str(EXAMPLES / "thesis-circle.json")
    code, out, _ = run_cli(capsys, "mission", "field", f, "--at", "2,3,-1.2")
    obj = json.loads(out)
    assert code == 0 and obj["segment_index"] == 0 and obj["segment_kind"] == "circle"
    assert obj["x_star"] == pytest.approx([2.0, 2.0, -1.2])
    assert obj["distance_m"] == pytest.approx(1.0)
    g = 2 / math.pi * math.atan(8.0)
    # East of the centre, cw: the tangent points south; convergence pulls west.
    assert obj["tangent"] == pytest.approx([-1.0, 0.0, 0.0], abs=1e-12)
    assert obj["vel_ned_m_s"] == pytest.approx(
        [-0.2 * math.sqrt(1 - g * g), -0.2 * g, 0.0], abs=1e-12)
    code, out, _ = run_cli(capsys, "mission", "field", f, "--at", "1,2", "--json")
    assert code == 2 and "three numbers" in json.loads(out)["problems"][0]["msg"]
    code, out, _ = run_cli(capsys, "mission", "field", f, "--at", "1,2,3", "--segment", "4")
    assert code == 2 and "out of range" in json.loads(out)["problems"][0]["msg"]


def test_cli_fly_kinematic(capsys):
    f = str(EXAMPLES / "line-hover-circle-hover-line.json")
    code, out, err = run_cli(capsys, "mission", "fly-kinematic", f)
    assert code == 0
    assert "segments visited: 0 -> 1 -> 2 -> 3 -> 4" in out
    assert "hover segment 1: held 3.00 s (planned 3.00 s)" in out
    assert "100.0%" in err  # the progress bar
    code, out, err = run_cli(capsys, "mission", "fly-kinematic", f, "--json", "--dt", "0.05")
    obj = json.loads(out)
    assert code == 0 and obj["completed"] and obj["segments_visited"] == [0, 1, 2, 3, 4]
    assert obj["max_distance_m"] < 0.02 and err == ""


def test_cli_as_a_process_exit_codes(tmp_path):
    f = tmp_path / "gap.json"
    f.write_text(json.dumps({"schema": "streamline.mission/1", "name": "gap", "segments": [
        {"type": "line", "start": [0, 0, -1], "end": [1, 0, -1]},
        {"type": "line", "start": [1.5, 0, -1], "end": [2, 0, -1]}]}))
    proc = subprocess.run([sys.executable, "-m", "gcs.cli.main", "mission", "validate", str(f)],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 1
    assert "segments[1].start: starts at [1.5, 0, -1], 0.500 m away from the end of " \
           "segments[0]" in proc.stdout


def test_obstacle_clearance_is_reported(flights):
    r = flights["thesis-circle"]
    # Circle radius 2 m around a 0.4 m cylinder at its centre: 1.6 m clear all the way.
    assert r.min_obstacle_clearance_m == pytest.approx(1.6, abs=2e-3) and not r.collided
    m = load_mission(EXAMPLES / "thesis-circle.json")
    # Start inside the cylinder (below its 3 m top): a collision, then out onto the circle.
    inside = fly_kinematic(m, start_ned_m=(2.0, 0.1, -1.2), max_time_s=20.0)
    assert inside.collided and inside.min_obstacle_clearance_m == pytest.approx(-0.3, abs=1e-6)
    assert fly_kinematic(load_mission(EXAMPLES / "fig52-line.json")).min_obstacle_clearance_m \
        is None


def test_clearance_geometry():
    from gcs.mission.model import BoxObstacle, CylinderObstacle
    from gcs.mission.obstacles import clearance_m

    cyl = CylinderObstacle(center=(0.0, 0.0), radius=1.0, height=2.0)
    assert clearance_m(cyl, (3.0, 0.0, -1.0)) == pytest.approx(2.0)
    assert clearance_m(cyl, (0.0, 0.0, -5.0)) == pytest.approx(3.0)      # above the top
    assert clearance_m(cyl, (4.0, 0.0, -6.0)) == pytest.approx(5.0)      # diagonal to the rim
    assert clearance_m(cyl, (0.5, 0.0, -1.0)) == pytest.approx(-0.5)     # inside
    box = BoxObstacle(min=(0.0, 0.0, -2.0), max=(1.0, 1.0, 0.0))
    assert clearance_m(box, (2.0, 0.5, -1.0)) == pytest.approx(1.0)
    assert clearance_m(box, (0.5, 0.5, -1.0)) == pytest.approx(-0.5)
    assert clearance_m(box, (2.0, 2.0, -1.0)) == pytest.approx(math.sqrt(2.0))
