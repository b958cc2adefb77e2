"""The sweep file (streamline.sweep/1): located errors, paths into the scenario, axis values,
derived quantities, seeds and run ids (no flights: these run in milliseconds)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from gcs.scenario.sweep import SweepError, docpath, load_sweep, sweep_from_dict
from gcs.scenario.sweep.cells import cell_scenario, cells, run_seed, runs
from gcs.scenario.sweep.rows import RowLog, read_rows

GUST = {
    "schema": "streamline.sweep/1",
    "name": "g",
    "scenario": "wind-gust-circle",
    "axes": [
        {"name": "strength", "grid": {"from": 2, "to": 12, "n": 3}},
        {"name": "direction", "list": [0, 90]},
        {"name": "t_on", "path": "world.wind[0].steps[0].t_s",
         "random": {"uniform": [14, 18], "n": 2, "seed": 7}},
    ],
    "derived": [
        {"path": "world.wind[0].steps[0].vel_ned_m_s",
         "wind_vector": {"speed": "strength", "towards_deg": "direction"}},
        {"path": "world.wind[0].steps[1].t_s", "sum": ["t_on", 5.0]},
    ],
    "controllers": ["velocity", "trajectory"],
}


def problems(data: dict, fine: bool = False) -> dict[str, str]:
    with pytest.raises(SweepError) as exc:
        sweep_from_dict(data, ".", fine=fine)
    return {p.location: p.message for p in exc.value.problems}


def test_the_shipped_sweeps_load_coarse_and_fine() -> None:
    root = Path(__file__).resolve().parents[1] / "sweeps"
    gust = load_sweep(root / "gust-envelope.json")
    fine = load_sweep(root / "gust-envelope.json", fine=True)
    assert [len(a.values) for a in fine.axes] == [2, 11, 10, 8]  # vehicles x 2-12 x 2-20 x 8
    assert fine.n_runs == 2 * 11 * 10 * 8 * 3 and gust.n_runs < fine.n_runs
    jump = load_sweep(root / "estimate-jump-envelope.json")
    assert {a.name for a in jump.axes} == {"jump_m", "correct_s"}


def test_axis_values_derived_values_and_paths() -> None:
    sw = sweep_from_dict(GUST)
    assert sw.axes[0].values == (2.0, 7.0, 12.0)
    assert sw.axes[2].values == sweep_from_dict(GUST).axes[2].values  # seeded draws
    assert all(14 <= v < 18 for v in sw.axes[2].values)
    assert sw.n_cells == 12 and sw.n_runs == 24
    c = next(c for c in cells(sw) if c.params["strength"] == 12.0 and c.params["direction"] == 90)
    doc = cell_scenario(sw, c)
    steps = doc["world"]["wind"][0]["steps"]
    assert steps[0]["vel_ned_m_s"] == pytest.approx([0.0, 12.0, 0.0], abs=1e-6)  # towards east
    assert steps[0]["t_s"] == c.params["t_on"] and steps[1]["t_s"] == pytest.approx(
        c.params["t_on"] + 5.0)
    assert doc["expect"] == {} and all(v == {} for v in doc["controllers"].values())
    assert sw.base_doc["world"]["wind"][0]["steps"][0]["t_s"] == 16.0  # base untouched


def test_seeds_come_from_sweep_seed_cell_and_repeat_only() -> None:
    sw = sweep_from_dict({**GUST, "repeats": 2})
    rs = list(runs(sw))
    assert len(rs) == sw.n_runs == 48 and len({r.run_id for r in rs}) == 48
    by_cell = {}
    for r in rs:
        by_cell.setdefault((r.cell, r.repeat), set()).add(r.seed)
    assert all(len(s) == 1 for s in by_cell.values())  # controllers share a cell's seed
    assert len({next(iter(s)) for s in by_cell.values()}) == 24
    # the same cell in a differently ordered sweep gets the same seed
    other = sweep_from_dict({**GUST, "axes": [GUST["axes"][1], GUST["axes"][0], GUST["axes"][2]]})
    c0 = next(cells(sw))
    twin = next(c for c in cells(other) if c.params == c0.params)
    assert run_seed(0, twin, 0) == run_seed(0, c0, 0) != run_seed(1, c0, 0)


def test_docpath_parses_gets_and_refuses() -> None:
    doc = {"world": {"wind": [{"steps": [{"t_s": 1.0}]}]}}
    assert docpath.parse("world.wind[0].steps[0].t_s") == ("world", "wind", 0, "steps", 0, "t_s")
    docpath.put(doc, "world.wind[0].steps[0].t_s", 2.0)
    assert docpath.get(doc, "world.wind[0].steps[0].t_s") == 2.0
    for bad in ("world..x", "world.wind[x]", "", "9a"):
        with pytest.raises(docpath.PathError):
            docpath.parse(bad)
    with pytest.raises(docpath.PathError, match="past the end"):
        docpath.get(doc, "world.wind[3]")
    with pytest.raises(docpath.PathError, match="does not exist"):
        docpath.put(doc, "world.gusts", 1)


def test_malformed_files_get_every_problem_located() -> None:
    bad = copy.deepcopy(GUST)
    bad["axes"][0]["grid"]["n"] = 0
    bad["axes"][1] = {"name": "direction", "list": [0], "grid": {"from": 0, "to": 1, "n": 2}}
    bad["axes"][2]["path"] = "world.wind[5].steps[0].t_s"
    bad["derived"][0]["wind_vector"]["speed"] = "strenght"
    bad["controllers"] = ["velocity", "pid"]
    got = problems(bad)
    assert "axes[0].grid.n" in got and "axes[1]" in got and "controllers[1]" in got
    bad = copy.deepcopy(GUST)
    bad["axes"][2]["path"] = "world.wind[5].steps[0].t_s"
    bad["derived"][0]["wind_vector"]["speed"] = "strenght"
    bad["derived"][1]["path"] = "world.wnd"
    bad["set"] = {"end_z": 3}
    bad["envelope"] = {"x": "strength", "y": "nope"}
    got = problems(bad)
    assert "past the end" in got["axes[2].path"]
    assert "'strenght' is not an axis" in got["derived[0].wind_vector.speed"]
    assert "does not exist" in got["derived[1].path"] and "set.end_z" in got
    assert "envelope.y" in got
    assert "scenario" in problems({**GUST, "scenario": "no-such-scenario"})
    assert "fine" in problems(GUST, fine=True)
    assert "schema" in problems({k: v for k, v in GUST.items() if k != "schema"})
    twice = problems({**GUST, "axes": [GUST["axes"][0], GUST["axes"][0]], "derived": []})
    assert twice == {"axes[1].name": "'strength' is used by an earlier axis"}


def test_a_file_that_is_not_json_is_located(tmp_path: Path) -> None:
    p = tmp_path / "s.json"
    p.write_text('{"schema": "streamline.sweep/1",\n "name": }')
    with pytest.raises(SweepError) as exc:
        load_sweep(p)
    assert exc.value.problems[0].location == "line 2 column 10"


def test_rows_file_drops_a_torn_last_line_and_keeps_the_rest(tmp_path: Path) -> None:
    path = tmp_path / "rows.jsonl"
    log = RowLog(path)
    log.open(resume=False)
    for i in range(3):
        log.write({"run_id": f"r{i}", "cell": i})
    log.close()
    with path.open("a") as fh:
        fh.write('{"run_id": "r3", "ce')  # killed mid-write
    assert [r["run_id"] for r in read_rows(path)] == ["r0", "r1", "r2"]
    again = RowLog(path)
    assert [r["run_id"] for r in again.open(resume=True)] == ["r0", "r1", "r2"]
    again.write({"run_id": "r3", "cell": 3})
    again.close()
    lines = path.read_text().splitlines()
    assert [json.loads(x)["run_id"] for x in lines] == ["r0", "r1", "r2", "r3"]
