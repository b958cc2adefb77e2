"""`gcs scenario list|run|report`: one JSON object with --json, outputs on disk, exit codes,
a scenario file from anywhere runs like a built-in one."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from PIL import Image

from gcs.cli.main import main
from tests.hover_gust_scenario import hover_gust_scenario

TINY = hover_gust_scenario(
    "tiny-gust", title="tiny gust",
    expect={"collision": False, "completed": True, "max_deviation_m": {"min": 0.02}},
    plots={"gif": True})


def write(tmp_path: Path, raw: dict, name: str = "tiny.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(raw))
    return p


def run_json(capsys, argv: list[str]) -> tuple[int, dict]:
    rc = main(argv)
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1, out
    return rc, json.loads(lines[0])


def test_list_json(capsys) -> None:
    rc, obj = run_json(capsys, ["scenario", "list", "--json"])
    assert rc == 0 and obj["ok"] is True
    names = {s["name"] for s in obj["scenarios"]}
    assert {"wind-gust-circle", "perceptual-aliasing-corridor", "traversal-reversal",
            "hover-sequence"} <= names


def test_run_a_file_from_anywhere_writes_outputs(tmp_path: Path, capsys) -> None:
    f = write(tmp_path, TINY)
    out = tmp_path / "out"
    rc, obj = run_json(capsys, ["scenario", "run", str(f), "--out", str(out), "--json"])
    assert rc == 0, obj
    assert obj["ok"] is True and len(obj["runs"]) == 2
    for run in obj["runs"]:
        folder = out / "tiny-gust" / run["controller"]
        for name in ("metrics.json", "trace.csv", "top.png", "timeseries.png", "top.gif"):
            assert (folder / name).is_file(), name
        saved = json.loads((folder / "metrics.json").read_text())
        assert saved["metrics"] == run["metrics"]
        assert run["metrics"]["collision"] is False
        assert 0.02 < run["metrics"]["max_deviation_m"] < 1.0
        with Image.open(folder / "top.gif") as gif:
            assert gif.n_frames > 5
        assert (folder / "top.gif").stat().st_size < 1_000_000
        with Image.open(folder / "top.png") as png:
            assert png.size[0] > 500


def test_failing_expectation_exits_1(tmp_path: Path, capsys) -> None:
    raw = copy.deepcopy(TINY)
    raw["expect"]["max_deviation_m"] = {"min": 5.0}
    f = write(tmp_path, raw)
    rc, obj = run_json(capsys, ["scenario", "run", str(f), "--controller", "velocity",
                                "--no-plots", "--out", str(tmp_path / "o"), "--json"])
    assert rc == 1 and obj["ok"] is False
    (check,) = [c for c in obj["runs"][0]["checks"] if not c["passed"]]
    assert check["metric"] == "max_deviation_m" and check["requirement"] == \
        "max_deviation_m >= 5"


def test_bad_input_exits_2_with_the_location(tmp_path: Path, capsys) -> None:
    raw = copy.deepcopy(TINY)
    raw["controllers"]["pid"] = {}
    raw["mission"]["segments"][0]["duration_s"] = "long"
    f = write(tmp_path, raw)
    rc, obj = run_json(capsys, ["scenario", "run", str(f), "--json"])
    assert rc == 2 and obj["ok"] is False and set(obj) == {"ok", "problems"}
    found = {(p["loc"], p["msg"]) for p in obj["problems"]}
    assert any(loc == "controllers" and "unknown controller(s) ['pid']" in msg
               for loc, msg in found), found
    assert any(loc == "mission.segments[0].duration_s" for loc, _ in found), found

    def msgs(argv):
        rc, obj = run_json(capsys, ["scenario", "run", *argv, "--json"])
        assert rc == 2 and obj["ok"] is False
        return " | ".join(p["msg"] for p in obj["problems"])

    assert "unknown scenario 'no-such-scenario'" in msgs(["no-such-scenario"])
    ok = str(write(tmp_path, TINY, "ok.json"))
    assert "does not list controller geometric" in msgs([ok, "--controller", "geometric"])
    assert "does not list the mavlink transport" in msgs([ok, "--transport", "mavlink"])


def test_report_writes_markdown_with_table_and_figures(tmp_path: Path, capsys) -> None:
    raw = copy.deepcopy(TINY)
    raw["plots"] = {"gif": False}
    f = write(tmp_path, raw)
    out = tmp_path / "results"
    rc = main(["scenario", "report", str(f), "--out", str(out)])
    assert rc == 0
    assert "report:" in capsys.readouterr().out
    text = (out / "report.md").read_text()
    assert "| scenario | transport | velocity field (PX4 cascade) | trajectory tracking |" in text
    assert "| tiny-gust | inprocess | PASS" in text
    links = [ln for ln in text.splitlines() if ln.startswith("![")]
    assert len(links) == 4
    for ln in links:
        rel = ln[ln.index("(") + 1:-1]
        assert (out / rel).is_file(), rel


@pytest.mark.parametrize("argv", [["scenario"], ["scenario", "run"]])
def test_usage_errors(argv: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as e:
        rc = main(argv)
        raise SystemExit(rc)
    assert e.value.code == 2
