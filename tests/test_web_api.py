"""The web API through TestClient: missions CRUD, validation errors, import/export, field
preview, auth (tokens, Origin, Host), offline assets. No vehicle here (editor-only server);
flying is in test_web_flight.py."""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse

from gcs.web.app import create_app
from gcs.web.auth import WS_SUBPROTOCOL
from gcs.web.settings import WebSettings
from tests.qgc_plan_kit import HOME, qgc_plan

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
STATIC = Path(__file__).resolve().parent.parent / "gcs" / "web" / "static"


def _settings(tmp_path: Path, **kw) -> WebSettings:
    return WebSettings(missions_dir=tmp_path / "missions", token=TOKEN,
                       allowed_hosts=("testserver",), **kw)


@pytest.fixture
def client(tmp_path: Path):
    with TestClient(create_app(_settings(tmp_path))) as c:
        yield c


def _example(name: str = "line-hover-circle-hover-line.json") -> dict:
    return json.loads((EXAMPLES / name).read_text())


def _line_mission(name: str = "one line") -> dict:
    return {
        "schema": "streamline.mission/1",
        "name": name,
        "segments": [{"type": "line", "start": [0, 0, -1.5], "end": [4, 0, -1.5]}],
    }


# -- missions CRUD ------------------------------------------------------------------------
def test_crud_round_trip_and_listing(client: TestClient, tmp_path: Path):
    r = client.post("/api/missions", json=_example(), headers=AUTH)
    assert r.status_code == 201
    mid = r.json()["id"]
    assert mid == "line-hover-circle-hover-line"
    # Stored canonical form on disk is what the API returns.
    on_disk = json.loads((tmp_path / "missions" / f"{mid}.json").read_text())
    assert on_disk == r.json()["mission"]
    assert len(on_disk["segments"]) == 5

    # A second mission with the same name gets a fresh id, not an overwrite.
    r2 = client.post("/api/missions", json=_example(), headers=AUTH)
    assert r2.json()["id"] == f"{mid}-2"

    listing = client.get("/api/missions", headers=AUTH).json()
    assert [(m["id"], m["segments"]) for m in listing] == [(mid, 5), (f"{mid}-2", 5)]

    changed = _line_mission("renamed")
    r = client.put(f"/api/missions/{mid}", json=changed, headers=AUTH)
    assert r.status_code == 200
    got = client.get(f"/api/missions/{mid}", headers=AUTH).json()
    assert got["mission"]["name"] == "renamed" and len(got["mission"]["segments"]) == 1

    assert client.delete(f"/api/missions/{mid}", headers=AUTH).status_code == 204
    assert client.get(f"/api/missions/{mid}", headers=AUTH).status_code == 404
    assert client.delete(f"/api/missions/{mid}", headers=AUTH).status_code == 404


@pytest.mark.parametrize("bad_id", ["Upper", "a.b", "-lead", "x" * 65, "..x", "a b"])
def test_mission_ids_that_could_escape_the_directory_are_422(client: TestClient, bad_id: str):
    r = client.put(f"/api/missions/{bad_id}", json=_line_mission(), headers=AUTH)
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["path", "mission_id"]


def test_a_failed_write_leaves_the_old_mission_and_no_temp_file(
    client: TestClient, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    client.put("/api/missions/keep", json=_line_mission("original"), headers=AUTH)
    path = tmp_path / "missions" / "keep.json"
    before = path.read_bytes()

    def crash(*_a, **_k):
        raise OSError("disk pulled out mid-write")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        client.put("/api/missions/keep", json=_line_mission("new"), headers=AUTH)
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["keep.json"]


# -- validation -----------------------------------------------------------------------------
def test_validation_errors_are_422_with_the_field_location(client: TestClient):
    bad = _example()
    bad["segments"][2]["radius"] = -2.0
    bad["segments"][4]["start"] = [4.5, 0.0, -1.2]  # 0.5 m gap after the hover
    r = client.post("/api/missions/validate", json=bad, headers=AUTH)
    assert r.status_code == 422
    detail = r.json()["detail"]
    by_loc = {d["location"]: d for d in detail}
    assert by_loc["segments[2].radius"]["loc"] == ["body", "segments", 2, "radius"]
    assert "> 0" in by_loc["segments[2].radius"]["msg"]
    gap = by_loc["segments[4].start"]
    assert gap["loc"] == ["body", "segments", 4, "start"]
    assert "0.500 m away" in gap["msg"]
    # The same body is refused by save too, and nothing is stored.
    assert client.put("/api/missions/bad", json=bad, headers=AUTH).status_code == 422
    assert client.get("/api/missions", headers=AUTH).json() == []


def test_valid_mission_reports_its_canonical_form(client: TestClient):
    r = client.post("/api/missions/validate", json=_example("thesis-circle.json"), headers=AUTH)
    assert r.status_code == 200
    body = r.json()
    assert body["valid"] is True and body["segments"] == 1
    assert body["mission"]["segments"][0]["radius"] == 2.0


def test_non_object_body_is_a_clear_422(client: TestClient):
    r = client.post("/api/missions/validate", json=[1, 2], headers=AUTH)
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body"]
    assert "dictionary" in r.json()["detail"][0]["msg"]


# -- QGroundControl .plan ---------------------------------------------------------------------
def _qgc_plan() -> dict:
    """The .plan these API tests import (tests/test_web_fuzz.py and test_web_hostile.py too):
    tests/qgc_plan_kit.py's, without the fence polygon, hoverSpeed 5."""
    return qgc_plan(fence_polygon=False, hover_speed_m_s=5)


def test_plan_import_of_a_qgc_file_gives_local_ned_about_home(client: TestClient):
    r = client.post("/api/missions/import", json=_qgc_plan(), headers=AUTH,
                    params={"name": "field test"})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["format"] == "plan"
    segs = body["mission"]["segments"]
    # The loiter circle passes through the loiter-time point: no joining line is needed.
    assert [s["type"] for s in segs] == ["line", "hover", "circle", "line"]
    line = segs[0]
    assert line["start"] == pytest.approx([0.0, 0.0, -5.0], abs=1e-6)
    assert line["end"] == pytest.approx([10.0, 0.0, -5.0], abs=1e-6)
    assert segs[1]["duration_s"] == 4 and segs[1]["position"] == pytest.approx(line["end"])
    circle = segs[2]
    assert circle["center"] == pytest.approx([13.0, 0.0, -5.0], abs=1e-6)
    assert circle["radius"] == 3 and circle["turns"] == 1.5
    assert circle["direction"] == "ccw"  # negative radius = counter-clockwise
    # The loiter starts at the point of the circle nearest to where the vehicle comes from.
    assert circle["start_bearing_deg"] == pytest.approx(180.0)
    # 1.5 turns from bearing 180 deg end at bearing 0 deg: (16, 0); then land at home.
    assert segs[3]["start"] == pytest.approx([16.0, 0.0, -5.0], abs=1e-6)
    assert segs[3]["end"] == pytest.approx([0.0, 0.0, -5.0], abs=1e-6)
    m = body["mission"]
    assert m["finish"] == "land" and m["name"] == "field test"
    assert m["home"] == {"lat_deg": HOME[0], "lon_deg": HOME[1], "alt_m": HOME[2]}
    assert m["geofence"]["max_horizontal_m"] == 40
    assert m["defaults"]["speed"] == 0.2  # hoverSpeed 5 m/s is not applied by default
    notes = " | ".join(body["notes"])
    assert "hoverSpeed 5 m/s not applied" in notes
    assert "DO_CHANGE_SPEED 0.5 m/s not applied" in notes
    assert "rallyPoints" in notes


def test_plan_import_with_plan_speeds_applies_them(client: TestClient):
    plan = _qgc_plan()
    plan["mission"]["hoverSpeed"] = 1.0
    r = client.post("/api/missions/import", json=plan, headers=AUTH,
                    params={"use_plan_speeds": True, "save": True})
    assert r.status_code == 200, r.text
    m = r.json()["mission"]
    assert m["defaults"]["speed"] == 1.0
    # DO_CHANGE_SPEED 0.5 m/s applies to the travelling segments after it.
    assert [s.get("speed") for s in m["segments"]] == [None, None, 0.5, 0.5]
    saved = r.json()["id"]
    assert client.get(f"/api/missions/{saved}", headers=AUTH).status_code == 200


def test_plan_import_errors_name_the_item(client: TestClient):
    plan = _qgc_plan()
    plan["mission"]["items"][2]["frame"] = 10  # terrain frame
    plan["mission"]["items"].insert(3, {"type": "ComplexItem", "complexItemType": "survey"})
    r = client.post("/api/missions/import", json=plan, headers=AUTH)
    assert r.status_code == 422
    detail = {d["location"]: d["msg"] for d in r.json()["detail"]}
    assert "frame 10 is not supported" in detail["mission.items[2].frame"]
    assert "survey has no path equivalent" in detail["mission.items[3]"]
    r = client.post("/api/missions/import", json={"fileType": "Plan"}, headers=AUTH)
    assert r.status_code == 422
    assert r.json()["detail"][0]["location"] == "mission"


def test_plan_export_then_import_gives_back_the_mission(client: TestClient):
    mission = _example()
    client.put("/api/missions/lhchl", json=mission, headers=AUTH)
    r = client.get("/api/missions/lhchl/export", params={"format": "plan"}, headers=AUTH)
    assert r.status_code == 200
    assert 'filename="lhchl.plan"' in r.headers["content-disposition"]
    plan = r.json()
    cmds = [i["command"] for i in plan["mission"]["items"]]
    # takeoff, start, line end, hover, loiter turns (starts where the hover is), hover,
    # speed change for the last line, its end, land.
    assert cmds == [22, 16, 16, 19, 18, 19, 178, 16, 21]
    back = client.post("/api/missions/import", json=plan, headers=AUTH,
                       params={"use_plan_speeds": True}).json()["mission"]
    orig = client.get("/api/missions/lhchl", headers=AUTH).json()["mission"]
    assert [s["type"] for s in back["segments"]] == [s["type"] for s in orig["segments"]]
    for a, b in zip(back["segments"], orig["segments"], strict=True):
        for key in ("start", "end", "position", "center"):
            if key in b:
                assert a[key] == pytest.approx(b[key], abs=1e-6), key
        if b["type"] == "circle":
            assert a["radius"] == pytest.approx(b["radius"])
            assert a["start_bearing_deg"] == pytest.approx(b["start_bearing_deg"], abs=1e-6)
            assert a["direction"] == b["direction"] and a["turns"] == pytest.approx(1.0)
    assert back["segments"][4]["speed"] == 0.3
    assert back["geofence"]["max_horizontal_m"] == 15.0


def test_plan_export_of_a_circle_seen_from_below_mirrors_it(client: TestClient):
    from gcs.mission.model import Circle

    seg = {"type": "circle", "center": [0.0, 0.0, -2.0], "radius": 2.0,
           "start_bearing_deg": 90.0, "turns": 0.25, "direction": "ccw", "normal": [0, 0, 1]}
    mission = {"schema": "streamline.mission/1", "name": "below", "segments": [seg]}
    client.put("/api/missions/below", json=mission, headers=AUTH)
    plan = client.get("/api/missions/below/export", params={"format": "plan"},
                      headers=AUTH).json()
    back = client.post("/api/missions/import", json=plan, headers=AUTH).json()["mission"]
    circle = back["segments"][0]
    model = Circle(**{k: v for k, v in seg.items() if k != "type"})
    # Same start and end points as gcs.mission computes for the original.
    again = Circle(**{k: v for k, v in circle.items() if k != "type"})
    assert again.start_point() == pytest.approx(model.start_point(), abs=1e-6)
    assert again.end_point() == pytest.approx(model.end_point(), abs=1e-6)
    assert circle["direction"] == "cw" and circle["start_bearing_deg"] == pytest.approx(270.0)


def test_json_export_is_the_stored_file(client: TestClient):
    client.put("/api/missions/circle", json=_example("thesis-circle.json"), headers=AUTH)
    r = client.get("/api/missions/circle/export", headers=AUTH)
    assert r.json() == client.get("/api/missions/circle", headers=AUTH).json()["mission"]


# -- field preview -------------------------------------------------------------------------
def test_field_preview_matches_the_thesis_field(client: TestClient):
    req = {"mission": _line_mission(), "north_min_m": 1.0, "north_max_m": 1.0,
           "east_min_m": 0.0, "east_max_m": 1.0, "spacing_m": 1.0}
    r = client.post("/api/field/preview", json=req, headers=AUTH)
    assert r.status_code == 200, r.text
    q = r.json()
    assert q["east_m"] == [0.0, 1.0] and q["down_m"] == -1.5
    # On the line: pure traversal at eta_trav = 0.2 m/s along +north.
    assert (q["vel_north_m_s"][0], q["vel_east_m_s"][0]) == pytest.approx((0.2, 0.0), abs=1e-9)
    # 1 m east of it: G = 2/pi atan(8) pulls west at 0.2 G, H = sqrt(1 - G^2) keeps going north.
    g = 2 / math.pi * math.atan(8.0)
    assert q["vel_east_m_s"][1] == pytest.approx(-0.2 * g, rel=1e-9)
    assert q["vel_north_m_s"][1] == pytest.approx(0.2 * math.sqrt(1 - g * g), rel=1e-9)


def test_field_preview_refuses_huge_grids_and_bad_missions(client: TestClient):
    req = {"mission": _line_mission(), "north_min_m": -100, "north_max_m": 100,
           "east_min_m": -100, "east_max_m": 100, "spacing_m": 0.5}
    r = client.post("/api/field/preview", json=req, headers=AUTH)
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "spacing_m"]
    assert "at most 4096" in r.json()["detail"][0]["msg"]
    bad = {**req, "spacing_m": 50, "mission": {**_line_mission(), "segments": []}}
    assert client.post("/api/field/preview", json=bad, headers=AUTH).status_code == 422


# -- auth -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "method, path",
    [("get", "/api/missions"), ("post", "/api/missions/validate"), ("post", "/api/vehicle/arm"),
     ("post", "/api/vehicle/land"), ("get", "/api/vehicle/state"),
     ("post", "/api/field/preview"), ("delete", "/api/missions/x")],
)
def test_no_or_wrong_token_is_401(client: TestClient, method: str, path: str):
    r = client.request(method, path, json={})
    assert r.status_code == 401
    assert r.headers["www-authenticate"] == "Bearer"
    r = client.request(method, path, json={}, headers={"Authorization": "Bearer nope"})
    assert r.status_code == 401 and r.json()["detail"] == "wrong token"


def test_health_is_public_and_says_there_is_no_vehicle(client: TestClient):
    r = client.get("/api/health")
    assert r.status_code == 200
    assert r.json()["vehicle"] == "none" and r.json()["link"] == "none"


def test_commands_without_a_vehicle_say_why(client: TestClient):
    r = client.post("/api/vehicle/arm", headers=AUTH)
    assert r.status_code == 503
    assert r.json()["detail"] == {"command": "arm",
                                  "reason": "no vehicle: start the server with --sim or "
                                            "--connect URL"}


def test_websocket_needs_the_token(client: TestClient):
    for path in ("/api/telemetry", "/api/telemetry?token=wrong"):
        with pytest.raises(WebSocketDenialResponse) as e, client.websocket_connect(path):
            pass
        assert e.value.status_code == 401


def test_websocket_from_a_foreign_origin_is_refused_even_with_the_token(client: TestClient):
    with pytest.raises(WebSocketDenialResponse) as e, client.websocket_connect(
        "/api/telemetry",
        subprotocols=[WS_SUBPROTOCOL, f"bearer.{TOKEN}"],
        headers={"Origin": "http://evil.example"},
    ):
        pass
    assert e.value.status_code == 403
    assert b"evil.example" in e.value.content


def test_websocket_from_the_page_origin_streams_frames(client: TestClient):
    with client.websocket_connect(
        "/api/telemetry?hz=50",
        subprotocols=[WS_SUBPROTOCOL, f"bearer.{TOKEN}"],
        headers={"Origin": "http://testserver"},
    ) as ws:
        assert ws.accepted_subprotocol == WS_SUBPROTOCOL
        frames = [ws.receive_json() for _ in range(3)]
    assert [f["type"] for f in frames] == ["telemetry"] * 3
    seqs = [f["seq"] for f in frames]
    assert seqs == sorted(seqs) and len(set(seqs)) == 3
    assert frames[0]["link"] == {"state": "none", "heartbeat_age_s": None, "lost_after_s": 3.5,
                                 "url": None, "error": None}


def test_public_telemetry_opens_only_telemetry(tmp_path: Path):
    with TestClient(create_app(_settings(tmp_path, public_telemetry=True))) as c:
        with c.websocket_connect("/api/telemetry") as ws:
            assert ws.receive_json()["type"] == "telemetry"
        assert c.get("/api/vehicle/state").status_code == 200
        r = c.get("/api/vehicle/mission")
        assert r.status_code == 404 and r.json()["detail"] == "no mission has been flown yet"
        assert c.post("/api/vehicle/arm").status_code == 401
        assert c.get("/api/missions").status_code == 401


def test_unknown_host_header_is_refused(client: TestClient):
    # DNS rebinding: a page on evil.example resolving to 127.0.0.1 sends Host: evil.example.
    r = client.get("/api/health", headers={"Host": "evil.example"})
    assert r.status_code == 400


def test_default_allowed_hosts_are_loopback_only():
    assert "evil.example" not in WebSettings(token=TOKEN).effective_allowed_hosts()
    assert WebSettings(token=TOKEN, host="0.0.0.0").effective_allowed_hosts() == ["*"]


# -- offline ----------------------------------------------------------------------------------
def test_no_cdn_docs_and_a_local_docs_page(client: TestClient):
    assert client.get("/docs").status_code == 404
    assert client.get("/redoc").status_code == 404
    page = client.get("/api/docs")
    assert page.status_code == 200 and "/static/js/docs.js" in page.text
    spec = client.get("/api/openapi.json").json()
    assert spec["paths"]["/api/vehicle/arm"]["post"]["security"] == [{"HTTPBearer": []}]
    assert "security" not in spec["paths"]["/api/health"]["get"]
    # Mission bodies are documented with gcs.mission's own model.
    body = spec["paths"]["/api/missions/{mission_id}"]["put"]["requestBody"]
    assert body["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/Mission"}
    assert {"Line", "Circle", "Hover", "Geofence"} <= set(spec["components"]["schemas"])


def test_served_assets_reference_no_other_host(client: TestClient):
    page = client.get("/")
    assert page.status_code == 200
    assert "default-src 'self'" in page.headers["content-security-policy"]
    urls = re.compile(r"(?:https?:)?//[a-z0-9.-]+\.[a-z]{2,}", re.IGNORECASE)
    for path in STATIC.rglob("*"):
        if path.suffix in {".html", ".js", ".css"}:
            text = path.read_text()
            # The SVG namespace is an identifier, not a request.
            found = [u for u in urls.findall(text) if "www.w3.org" not in u]
            assert found == [], f"{path.name} references {found}"
            assert client.get(f"/static/{path.relative_to(STATIC)}").status_code == 200
