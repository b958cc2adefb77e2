"""`gcs sim-run`: one JSON object with the summary, clear errors for bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_sim_run_json_summary_of_the_fig52_line(capsys):
    code = main(["sim-run", str(EXAMPLES / "fig52-line.json"), "--json", "--finish", "hold"])
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    summary = json.loads(out[0])
    assert code == 0
    assert summary["ok"] and summary["complete"] and summary["collisions"] == []
    assert summary["vehicle"] == "custom_hexa"
    assert summary["rms_xte_m"] < 0.05 and summary["max_xte_m"] < 0.15
    assert summary["duration_s"] > 10


def test_sim_run_reports_a_collision_from_a_world_file(tmp_path, capsys):
    world = tmp_path / "world.json"
    world.write_text(json.dumps({"obstacles": [
        {"type": "cylinder", "name": "pole", "center_ne_m": [3.0, 0.0], "radius_m": 0.3,
         "height_m": 3.0}]}))
    code = main(["sim-run", str(EXAMPLES / "fig52-line.json"), "--world", str(world), "--json",
                 "--speed", "1.0"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1
    assert len(summary["collisions"]) == 1
    hit = summary["collisions"][0]
    assert hit["obstacle"] == "pole"
    assert hit["position_ned_m"][0] == pytest.approx(3.0 - 0.3 - 0.24, abs=0.05)


@pytest.mark.parametrize("args, loc, message", [
    (["--wind", "1,2"], "--wind", "--wind: expected three finite numbers"),
    (["--world", "/nonexistent/world.json"], "--world", "/nonexistent/world.json: no such file"),
    (["--vehicle", "quadzilla"], "--vehicle", "unknown vehicle 'quadzilla'; known: "),
])
def test_sim_run_bad_input_says_what_is_wrong(args, loc, message, capsys):
    code = main(["sim-run", str(EXAMPLES / "fig52-line.json"), "--json", *args])
    obj = json.loads(capsys.readouterr().out)
    assert code == 2 and obj["ok"] is False
    assert obj["problems"][0]["loc"] == loc and message in obj["problems"][0]["msg"]


def test_an_unknown_vehicle_lists_the_known_ones(capsys):
    from airframe.spec import available_vehicles

    assert main(["sim-run", str(EXAMPLES / "fig52-line.json"), "--vehicle", "nohexa"]) == 2
    err = capsys.readouterr().err
    assert "unknown vehicle 'nohexa'; known: " + ", ".join(available_vehicles()) in err


def test_sim_run_missing_mission_file(capsys):
    code = main(["sim-run", "/nonexistent/mission.json"])
    assert code == 2
    assert "mission.json" in capsys.readouterr().err


def test_an_invalid_mission_is_bad_input_with_its_locations(tmp_path, capsys):
    bad = json.loads((EXAMPLES / "fig52-line.json").read_text())
    bad["segments"][0]["speed"] = -1.0
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    assert main(["sim-run", str(f), "--json"]) == 2
    obj = json.loads(capsys.readouterr().out)
    assert obj["ok"] is False and obj["problems"][0]["loc"] == "segments[0].speed"


def test_sim_run_text_output_via_the_console_script():
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli.main", "sim-run", str(EXAMPLES / "fig52-line.json"),
         "--wind", "0.5,0,0", "--finish", "land"],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "cross-track" in proc.stdout and "collisions     none" in proc.stdout
    assert "landed         yes" in proc.stdout
