"""`gcs scenario sweep`: exit codes 0 / 1 / 2, one JSON object with --json, located problems,
and a sweep killed midway (SIGKILL of its process group) resumed with --resume has every run
exactly once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs.cli.main import main
from tests.test_sweep_fixture import write_tiny

ROOT = Path(__file__).resolve().parents[1]


def run_json(capsys, argv: list[str]) -> tuple[int, dict]:
    code = main(argv)
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    return code, json.loads(lines[0])


def test_malformed_sweep_exits_2_with_located_problems(tmp_path, capsys) -> None:
    path = write_tiny(tmp_path, axes=[{"name": "gust_m_s", "grid": {"from": 1, "to": 2}}],
                      controllers=["velocity", "pid"])
    code, out = run_json(capsys, ["scenario", "sweep", str(path), "--json"])
    assert code == 2 and out["ok"] is False
    locs = {p["loc"] for p in out["problems"]}
    assert {"axes[0].grid.n", "controllers[1]"} <= locs
    assert all(p["msg"] for p in out["problems"])
    code = main(["scenario", "sweep", str(tmp_path / "missing.json")])
    assert code == 2 and "cannot read" in capsys.readouterr().err


def test_bad_options_and_a_foreign_folder_exit_2(tmp_path, capsys) -> None:
    path = write_tiny(tmp_path)
    code, out = run_json(capsys, ["scenario", "sweep", str(path), "--jobs", "0", "--json"])
    assert code == 2 and out["problems"][0]["loc"] == "--jobs"
    code, out = run_json(capsys, ["scenario", "sweep", str(path), "--fine", "--json"])
    assert code == 2 and out["problems"][0]["loc"] == "fine"
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "sweep.json").write_text(json.dumps({"name": "other", "digest": "0"}))
    code, out = run_json(capsys, ["scenario", "sweep", str(path), "--out", str(out_dir),
                                  "--resume", "--json"])
    assert code == 2 and "another sweep" in out["problems"][0]["msg"]


@pytest.mark.slow
def test_a_run_that_cannot_be_flown_is_an_error_row_and_exit_1(tmp_path, capsys) -> None:
    # released at 0.5 s: the vehicle cannot be over the path start yet ("raise start_s")
    path = write_tiny(tmp_path, set={"start_s": 0.5}, controllers=["velocity"],
                      axes=[{"name": "gust_m_s", "list": [1.0]},
                            {"name": "towards_deg", "list": [180.0]}])
    code, out = run_json(capsys, ["scenario", "sweep", str(path), "--out",
                                  str(tmp_path / "o"), "--jobs", "1", "--json"])
    assert code == 1 and out["ok"] is False and out["errors"] == 1
    row = json.loads((tmp_path / "o" / "rows.jsonl").read_text())
    assert row["outcome"] == "error" and "start_s" in row["error"]
    code, out = run_json(capsys, ["scenario", "sweep", str(path), "--out",
                                  str(tmp_path / "o"), "--json"])
    assert code == 2 and "--resume" in out["problems"][0]["msg"]  # rows there, no --resume


@pytest.mark.slow
def test_killed_sweep_resumes_with_every_run_exactly_once(tmp_path, capsys) -> None:
    path = write_tiny(tmp_path)
    out_dir = tmp_path / "out"
    rows_file = out_dir / "rows.jsonl"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "gcs.cli.main", "scenario", "sweep",
                             str(path), "--out", str(out_dir), "--jobs", "2", "--json"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 240.0
        while time.monotonic() < deadline and proc.poll() is None:
            if rows_file.is_file() and rows_file.read_text().count("\n") >= 1:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep finished before it could be killed"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its pool workers
        proc.wait()
    before = [json.loads(x) for x in rows_file.read_text().splitlines() if x.strip()]
    assert 1 <= len(before) < 4
    code, out = run_json(capsys, ["scenario", "sweep", str(path), "--out", str(out_dir),
                                  "--resume", "--jobs", "1", "--json"])
    assert code == 0 and out["ok"] is True
    assert out["resumed"] == len(before) and out["flown"] == 4 - len(before)
    lines = [json.loads(x) for x in rows_file.read_text().splitlines()]
    ids = [r["run_id"] for r in lines]
    assert len(ids) == len(set(ids)) == 4  # each run exactly once: none lost, none repeated
    assert [r["run_id"] for r in lines[:len(before)]] == [r["run_id"] for r in before]
    assert out["controllers"]["velocity"]["runs"] == 2
    names = {Path(f).name for f in out["files"]}
    assert {"table-velocity.csv", "table-trajectory.csv", "collision_rate.png",
            "min_clearance.png", "envelope.md"} <= names
    worst = out["worst_cases"][0]
    assert worst["command"].startswith("gcs scenario run ") and Path(
        worst["scenario_file"]).is_file()


def test_a_mission_given_to_scenario_run_is_reported_as_a_mission(tmp_path, capsys) -> None:
    mission = {"schema": "streamline.mission/1", "name": "m",
               "segments": [{"type": "circle", "center": [0, 0, -1], "radius": -2}]}
    path = tmp_path / "m.json"
    path.write_text(json.dumps(mission))
    code, out = run_json(capsys, ["scenario", "run", str(path), "--json"])
    assert code == 2 and out["ok"] is False
    probs = {p["loc"]: p["msg"] for p in out["problems"]}
    assert "is a mission (streamline.mission/1), not a scenario" in probs["schema"]
    assert "must be > 0" in probs["mission.segments[0].radius"]


@pytest.mark.slow
def test_scenario_run_lists_the_files_it_wrote(tmp_path, capsys) -> None:
    write_tiny(tmp_path)
    code = main(["scenario", "run", str(tmp_path / "tiny-hover-gust.json"), "--controller",
                 "velocity", "--no-plots", "--out", str(tmp_path / "o")])
    assert code == 0
    wrote = [ln.split()[-1] for ln in capsys.readouterr().out.splitlines()
             if ln.strip().startswith("wrote ")]
    assert {Path(p).name for p in wrote} == {"trace.csv", "metrics.json"}
    assert all(Path(p).is_file() for p in wrote)
