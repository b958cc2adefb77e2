"""`gcs mission import/export` (QGroundControl .plan): the CLI gives what the web API gives
for the same file (FastAPI TestClient on the real app), export -> import round-trips, and
bad input (including a home at a pole, which the PX4 projection refuses as an origin) is a
located problem with exit 2 on the CLI and a 422 on the API, never a crash."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from gcs.cli.main import main
from gcs.web.app import create_app
from gcs.web.settings import WebSettings
from tests.qgc_plan_kit import qgc_plan

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
@pytest.fixture
def client(tmp_path: Path):
    settings = WebSettings(missions_dir=tmp_path / "missions", token=TOKEN,
                           allowed_hosts=("testserver",))
    with TestClient(create_app(settings)) as c:
        yield c


def run_json(capsys, argv: list[str]) -> tuple[int, dict]:
    """Run the CLI in-process; --json prints exactly one JSON object."""
    rc = main(argv)
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1, out
    return rc, json.loads(lines[0])


def write(path: Path, doc: dict) -> Path:
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("use_plan_speeds", [False, True])
def test_cli_import_equals_the_web_import(client, tmp_path: Path, capsys, use_plan_speeds):
    plan = qgc_plan()
    f = write(tmp_path / "field.plan", plan)
    argv = ["mission", "import", str(f), "--name", "field test", "--json"]
    params = {"name": "field test"}
    if use_plan_speeds:
        argv.append("--use-plan-speeds")
        params["use_plan_speeds"] = True
    rc, cli = run_json(capsys, argv)
    assert rc == 0 and cli["ok"] is True
    r = client.post("/api/missions/import", json=plan, headers=AUTH, params=params)
    assert r.status_code == 200, r.text
    web = r.json()
    for key in ("format", "mission", "origin", "notes"):
        assert cli[key] == web[key], key
    assert cli["mission"]["geofence"]["polygon"][0] == pytest.approx([-30.0, -60.0], abs=0.01)
    assert cli["mission"]["defaults"]["speed"] == (1.0 if use_plan_speeds else 0.2)


def test_cli_import_writes_the_mission_file(tmp_path: Path, capsys):
    f = write(tmp_path / "field.plan", qgc_plan())
    out = tmp_path / "field.json"
    rc, obj = run_json(capsys, ["mission", "import", str(f), "--out", str(out), "--json"])
    assert rc == 0 and obj["out"] == str(out)
    assert json.loads(out.read_text()) == obj["mission"]
    assert main(["mission", "validate", str(out)]) == 0
    # Without --json and --out the mission goes to stdout, the notes to stderr.
    capsys.readouterr()
    assert main(["mission", "import", str(f)]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == obj["mission"]
    assert "rallyPoints" in captured.err


def test_cli_export_equals_the_web_export_and_round_trips(client, tmp_path: Path, capsys):
    example = EXAMPLES / "line-hover-circle-hover-line.json"
    mission = json.loads(example.read_text())
    client.put("/api/missions/lhchl", json=mission, headers=AUTH)
    web_plan = client.get("/api/missions/lhchl/export", params={"format": "plan"},
                          headers=AUTH).json()
    plan_file = tmp_path / "lhchl.plan"
    rc, obj = run_json(capsys, ["mission", "export", str(example), "--plan", "--out",
                                str(plan_file), "--json"])
    assert rc == 0 and obj["plan"] == web_plan
    assert json.loads(plan_file.read_text()) == web_plan
    rc, back = run_json(capsys, ["mission", "import", str(plan_file), "--use-plan-speeds",
                                 "--json"])
    assert rc == 0
    orig = client.get("/api/missions/lhchl", headers=AUTH).json()["mission"]
    segs = back["mission"]["segments"]
    assert [s["type"] for s in segs] == [s["type"] for s in orig["segments"]]
    for a, b in zip(segs, orig["segments"], strict=True):
        for key in ("start", "end", "position", "center", "radius", "duration_s"):
            if key in b:
                assert a[key] == pytest.approx(b[key], abs=1e-6), key
        if b["type"] == "circle":
            assert a["start_bearing_deg"] == pytest.approx(b["start_bearing_deg"], abs=1e-6)
            assert a["direction"] == b["direction"]
        assert a.get("speed") == b.get("speed")
    assert back["mission"]["geofence"]["max_horizontal_m"] == orig["geofence"]["max_horizontal_m"]
    # --home overrides the mission's home (and the default PX4 SITL home).
    rc, obj = run_json(capsys, ["mission", "export", str(example), "--plan",
                                "--home=-33.5,151.25,12", "--json"])
    assert rc == 0 and obj["plan"]["mission"]["plannedHomePosition"] == [-33.5, 151.25, 12.0]


def test_a_home_at_a_pole_is_a_located_problem_not_a_crash(client, tmp_path: Path, capsys):
    plan = qgc_plan()
    plan["mission"]["plannedHomePosition"] = [90.0, 0.0, 0.0]
    f = write(tmp_path / "pole.plan", plan)
    rc, obj = run_json(capsys, ["mission", "import", str(f), "--json"])
    assert rc == 2 and obj["ok"] is False
    assert obj["problems"][0]["loc"] == "mission.plannedHomePosition"
    assert "(-90, 90)" in obj["problems"][0]["msg"]
    r = client.post("/api/missions/import", json=plan, headers=AUTH)
    assert r.status_code == 422
    assert r.json()["detail"][0]["location"] == "mission.plannedHomePosition"

    # A mission's home may be at a pole; exporting it cannot use it as the .plan origin.
    mission = json.loads((EXAMPLES / "thesis-circle.json").read_text())
    mission["home"] = {"lat_deg": -90.0, "lon_deg": 0.0, "alt_m": 0.0}
    mf = write(tmp_path / "pole.json", mission)
    rc, obj = run_json(capsys, ["mission", "export", str(mf), "--plan", "--json"])
    assert rc == 2 and obj["problems"][0]["loc"] == "home.lat_deg"
    client.put("/api/missions/pole", json=mission, headers=AUTH)
    r = client.get("/api/missions/pole/export", params={"format": "plan"}, headers=AUTH)
    assert r.status_code == 422
    assert r.json()["detail"][0]["location"] == "home.lat_deg"
    # ... unless another origin is given.
    r = client.get("/api/missions/pole/export", params={"format": "plan", "lat": 10.0},
                   headers=AUTH)
    assert r.status_code == 200
    r = client.get("/api/missions/pole/export", params={"format": "plan", "lat": 90.0},
                   headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "lat"]
    rc, obj = run_json(capsys, ["mission", "export", str(mf), "--plan", "--home", "90,0,0",
                                "--json"])
    assert rc == 2 and obj["problems"][0]["loc"] == "--home"


def test_coordinates_out_of_range_are_located(client, tmp_path: Path, capsys):
    plan = qgc_plan()
    plan["mission"]["items"][2]["params"][4] = 95.0
    plan["geoFence"]["polygons"][0]["polygon"][1] = [47.0, 200.0]
    f = write(tmp_path / "bad.plan", plan)
    rc, obj = run_json(capsys, ["mission", "import", str(f), "--json"])
    assert rc == 2
    where = {p["loc"]: p["msg"] for p in obj["problems"]}
    assert "latitude must be in [-90, 90]" in where["mission.items[2].params[4]"]
    assert "longitude" in where["geoFence.polygons[0].polygon[1]"]
    r = client.post("/api/missions/import", json=plan, headers=AUTH)
    assert r.status_code == 422
    assert {d["location"]: d["msg"] for d in r.json()["detail"]} == where


def test_bad_files_exit_2_with_locations(tmp_path: Path, capsys):
    f = tmp_path / "broken.plan"
    f.write_text('{"fileType": "Plan",\n "mission": }')
    rc, obj = run_json(capsys, ["mission", "import", str(f), "--json"])
    assert rc == 2 and obj["problems"][0]["loc"] == "line 2 column 13"
    rc, obj = run_json(capsys, ["mission", "import", str(tmp_path / "none.plan"), "--json"])
    assert rc == 2 and "cannot read the file" in obj["problems"][0]["msg"]
    # Converted but not a valid mission: plan speeds above the speed limit.
    plan = copy.deepcopy(qgc_plan())
    plan["mission"]["hoverSpeed"] = 15.0
    rc, obj = run_json(capsys, ["mission", "import", str(write(tmp_path / "fast.plan", plan)),
                                "--use-plan-speeds", "--json"])
    assert rc == 2 and obj["problems"][0]["loc"] == "defaults.speed"
    # An invalid mission cannot be exported.
    mission = json.loads((EXAMPLES / "thesis-circle.json").read_text())
    mission["segments"][0]["radius"] = -1
    rc, obj = run_json(capsys, ["mission", "export", str(write(tmp_path / "m.json", mission)),
                                "--plan", "--json"])
    assert rc == 2 and obj["problems"][0]["loc"] == "segments[0].radius"
    # Text mode: the problems on stderr, nothing on stdout.
    assert main(["mission", "import", str(f)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "line 2 column 13" in captured.err
