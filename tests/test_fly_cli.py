"""`gcs fly` on the in-process simulator: exit status, one JSON object, the record, errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.cli.main import main
from gcs.offboard.record import COLUMNS, read_record

ROOT = Path(__file__).resolve().parents[1]
LINE = {
    "schema": "streamline.mission/1",
    "name": "cli line",
    "defaults": {"speed": 0.5},
    "segments": [
        {"type": "line", "start": [0, 0, -1.5], "end": [3, 0, -1.5]},
        {"type": "hover", "position": [3, 0, -1.5], "duration_s": 1.0},
    ],
    "geofence": {"max_horizontal_m": 10, "max_altitude_m": 5},
    "finish": "hold",
}


def test_fly_in_process_json_and_record(tmp_path, capsys):
    mission = tmp_path / "line.json"
    mission.write_text(json.dumps(LINE))
    rec = tmp_path / "out.csv"
    code = main(
        ["fly", str(mission), "--in-process", "--json", "--record", str(rec), "--yaw", "along-path"]
    )
    out = capsys.readouterr().out
    assert code == 0
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1  # exactly one JSON object
    summary = json.loads(lines[0])
    assert summary["outcome"] == "completed"
    assert summary["reason"] == "mission complete"
    assert [s["kind"] for s in summary["segments"]] == ["line", "hover"]
    assert summary["truth_cross_track_rms_m"] < 0.1
    assert summary["disarmed"] is False  # finish "hold": still flying, holding
    rows = read_record(rec)
    assert list(rows[0].keys()) == list(COLUMNS)
    assert {r["phase"] for r in rows} >= {"follow", "finish"}


def test_fly_trajectory_controller_human_output(tmp_path, capsys):
    mission = tmp_path / "line.json"
    mission.write_text(json.dumps(LINE))
    code = main(["fly", str(mission), "--in-process", "--controller", "trajectory"])
    captured = capsys.readouterr()
    assert code == 0
    assert captured.out.startswith("outcome: completed (mission complete)")
    assert "segment 0 line" in captured.out


@pytest.mark.parametrize(
    "argv,message",
    [
        (["fly", "nope.json"], "mission: nope.json: no such file"),
        (["fly", "MISSION", "--rate", "0"], "--rate: must be within 1..500 Hz"),
        (["fly", "MISSION", "--sim-speed", "-1"], "--sim-speed: must be > 0"),
        (["fly", "MISSION", "--in-process", "--world", "nowhere.json"],
         "--world: nowhere.json: no such file"),
        (["fly", "MISSION", "--in-process", "--vehicle", "nohexa"],
         "--vehicle: unknown vehicle 'nohexa'; known: "),
    ],
)
def test_bad_arguments_exit_2_with_a_reason(tmp_path, capsys, argv, message):
    mission = tmp_path / "line.json"
    mission.write_text(json.dumps(LINE))
    argv = [str(mission) if a == "MISSION" else a for a in argv]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_invalid_mission_is_refused_with_its_location(tmp_path, capsys):
    bad = dict(LINE, segments=[{"type": "line", "start": [0, 0, -1.5], "end": [0, 0, -1.5]}])
    mission = tmp_path / "bad.json"
    mission.write_text(json.dumps(bad))
    assert main(["fly", str(mission), "--in-process", "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is False and out["problems"][0]["loc"] == "segments[0].end"
    assert "zero-length" in out["problems"][0]["msg"]
