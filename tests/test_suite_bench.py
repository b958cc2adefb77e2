"""bench.suite_bench: the suite's figures from pytest's JUnit XML (make test's passes)."""

from __future__ import annotations

import json
from pathlib import Path

from bench.suite_bench import figures, main

PARALLEL = """<?xml version="1.0" encoding="utf-8"?><testsuites><testsuite name="pytest" errors="0"
 failures="1" skipped="1" tests="3" time="120.5" timestamp="2026-12-17T08:00:00">
<testcase classname="tests.test_a" name="test_fast" time="0.010">
 <properties><property name="cpu_s" value="0.008"/></properties></testcase>
<testcase classname="tests.test_a.TestGroup" name="test_slow[x]" time="42.000">
 <properties><property name="cpu_s" value="30.5"/></properties><failure message="boom"/></testcase>
<testcase classname="tests.clients.test_c" name="test_skip" time="0.000"><skipped/></testcase>
</testsuite></testsuites>"""
SERIAL = """<?xml version="1.0" encoding="utf-8"?><testsuites><testsuite name="pytest" errors="0"
 failures="0" skipped="0" tests="1" time="80.0"><testcase classname="tests.test_radio_flight"
 name="test_flight" time="79.0"><properties><property name="cpu_s" value="12.0"/></properties>
</testcase></testsuite></testsuites>"""


def _files(tmp_path: Path) -> list[Path]:
    (tmp_path / "p.xml").write_text(PARALLEL)
    (tmp_path / "s.xml").write_text(SERIAL)
    return [tmp_path / "p.xml", tmp_path / "s.xml"]


def test_figures_sum_the_passes_and_rank_the_slowest_with_their_cpu(tmp_path):
    f = figures(_files(tmp_path), wall_file=None, top=2)
    assert f["available"] and f["wall_s"] == 200.5 and f["wall_source"] == "sum of pass durations"
    assert (f["tests"], f["failed"]) == (4, 1)
    assert f["cpu_s"] == 42.5  # the skipped test has no cpu_s
    assert f["slowest"] == [
        {"test": "tests/test_radio_flight.py::test_flight", "wall_s": 79.0, "cpu_s": 12.0},
        {"test": "tests/test_a.py::TestGroup::test_slow[x]", "wall_s": 42.0, "cpu_s": 30.5},
    ]
    assert [p["skipped"] for p in f["passes"]] == [1, 0]


def test_the_recorded_wall_time_of_make_test_wins_and_missing_passes_are_named(tmp_path):
    paths = _files(tmp_path)[:1] + [tmp_path / "absent.xml"]
    wall = tmp_path / "wall.json"
    wall.write_text(json.dumps({"wall_s": 301, "exit": 0}))
    f = figures(paths, wall_file=wall)
    assert (f["wall_s"], f["wall_source"]) == (301, "make test")
    assert f["missing"] == [str(tmp_path / "absent.xml")]
    assert figures([tmp_path / "absent.xml"], wall_file=None)["available"] is False


def test_cli_prints_one_json_object_and_refuses_bad_files_with_exit_2(tmp_path, capsys):
    assert main(["--json", "--junit", *map(str, _files(tmp_path))]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and json.loads(out[0])["tests"] == 4
    bad = tmp_path / "bad.xml"
    bad.write_text("<testsuites")
    for arg in (str(bad), str(tmp_path / "nowhere.xml")):
        assert main(["--json", "--junit", arg]) == 2
        err = json.loads(capsys.readouterr().out)
        assert err["ok"] is False and err["problems"][0]["loc"].startswith("--junit")
