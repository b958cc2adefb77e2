"""Issue 15, each reproduced defect pinned: oversized and malformed requests get a located
4xx quickly (each failed before: a 500, a coerced value, an unbounded id, a slow 401)."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from test_web_api import _qgc_plan

from gcs.web.app import create_app
from gcs.web.settings import WebSettings

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"}


@pytest.fixture
def client(tmp_path: Path):
    s = WebSettings(missions_dir=tmp_path / "missions", token=TOKEN,
                    allowed_hosts=("testserver",))
    with TestClient(create_app(s), raise_server_exceptions=False) as c:
        yield c


def _line(**over) -> dict:
    m = {"schema": "streamline.mission/1", "name": "x",
         "segments": [{"type": "line", "start": [0, 0, -2], "end": [5, 0, -2]}]}
    m.update(over)
    return m


def _plan_with(edit) -> dict:
    plan = _qgc_plan()
    edit(plan)
    return plan


def _set_item_frame(value):
    return lambda p: p["mission"]["items"][1].__setitem__("frame", value)


PLAN_CASES = {
    "frame []": _set_item_frame([]),
    "frame {}": _set_item_frame({}),
    "rallyPoints not an object": lambda p: p.__setitem__("rallyPoints", "x"),
    "polygons not a list": lambda p: p["geoFence"].__setitem__("polygons", "abc"),
    "circles not a list": lambda p: p["geoFence"].__setitem__("circles", {"a": 1}),
    "polygon points strings": lambda p: p["geoFence"].__setitem__(
        "polygons", [{"polygon": ["a", "b", "c"], "inclusion": True}]),
    "polygon points 3-tuples": lambda p: p["geoFence"].__setitem__(
        "polygons", [{"polygon": [[1, 2, 3]] * 3, "inclusion": True}]),
    "polygon points null": lambda p: p["geoFence"].__setitem__(
        "polygons", [{"polygon": [None] * 3, "inclusion": True}]),
    "circle centre a string": lambda p: p["geoFence"]["circles"][0]["circle"].__setitem__(
        "center", "47,8"),
    "loiter 1e12 turns": lambda p: p["mission"]["items"][3]["params"].__setitem__(0, 1e12),
}


@pytest.mark.parametrize("case", list(PLAN_CASES))
def test_malformed_plans_are_located_422(client: TestClient, case: str):
    body = json.dumps(_plan_with(PLAN_CASES[case]))
    r = client.post("/api/missions/import?format=plan&save=true", content=body, headers=AUTH)
    assert r.status_code == 422, (case, r.status_code, r.text[:300])
    assert all(d["location"] for d in r.json()["detail"])
    assert client.get("/api/missions", headers=AUTH).json() == []


PREVIEW = {"north_min_m": -5, "north_max_m": 5, "east_min_m": -5, "east_max_m": 5,
           "spacing_m": 1.0}


@pytest.mark.parametrize("field, value", [
    ("north_max_m", math.nan), ("east_min_m", -math.inf), ("north_max_m", 1e18),
    ("spacing_m", math.nan), ("spacing_m", "1.0"), ("north_min_m", True),
])
def test_field_preview_with_nan_inf_or_huge_bounds_is_located_422(client, field, value):
    body = {**PREVIEW, "mission": _line(), field: value}
    t0 = time.perf_counter()
    r = client.post("/api/field/preview", content=json.dumps(body), headers=AUTH)
    assert r.status_code == 422, r.text[:300]
    assert r.json()["detail"][0]["loc"][-1] == field
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize("where, value", [
    ("altitude", math.nan), ("altitude", math.inf), ("speed", math.nan), ("line", 1e308),
    ("line", -1e308), ("line", "1.0"), ("line", True),
])
def test_nan_inf_huge_and_coerced_mission_numbers_are_located_422(client, where, value):
    if where == "line":
        m = _line(segments=[{"type": "line", "start": [0, 0, -2], "end": [value, 0, -2]}])
        loc = "segments[0].end[0]"
    elif where == "altitude":
        m = _line(geofence={"max_horizontal_m": 10, "max_altitude_m": value})
        loc = "geofence.max_altitude_m"
    else:
        m = _line(defaults={"speed": value})
        loc = "defaults.speed"
    for url in ("/api/missions/validate", "/api/missions"):
        r = client.post(url, content=json.dumps(m), headers=AUTH)
        assert r.status_code == 422, r.text[:300]
        assert loc in [d["location"] for d in r.json()["detail"]]
    assert client.get("/api/missions", headers=AUTH).json() == []


@pytest.mark.parametrize("field, value", [("altitude_m", math.nan), ("altitude_m", "2"),
                                          ("altitude_m", True)])
def test_command_numbers_are_strict(client: TestClient, field, value):
    r = client.post("/api/vehicle/takeoff", content=json.dumps({field: value}), headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == field


def test_names_have_a_maximum_and_ids_stay_bounded(client: TestClient):
    r = client.post("/api/missions", json=_line(name="n" * 10_000), headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"][0]["location"] == "name"
    long = "a" * 200
    ids = [client.post("/api/missions", json=_line(name=long), headers=AUTH).json()["id"]
           for _ in range(30)]
    assert len(set(ids)) == 30 and max(map(len, ids)) <= 64


def test_a_corrupt_stored_file_is_a_409_not_a_500(client: TestClient, tmp_path: Path):
    (tmp_path / "missions").mkdir(exist_ok=True)
    (tmp_path / "missions" / "bad.json").write_text("{not json")
    for method, url, body in (("get", "/api/missions/bad", None),
                              ("post", "/api/vehicle/mission/start", {"mission_id": "bad"})):
        r = client.request(method, url, json=body, headers=AUTH)
        assert r.status_code == 409, r.text
        assert r.json()["detail"][0]["location"] == "mission_id"


def test_a_huge_body_without_token_is_refused_before_it_is_read(client: TestClient):
    big = b"[" + b"0," * (25 * 1024 * 1024) + b"0]"  # 50 MB
    t0 = time.perf_counter()
    r = client.post("/api/missions", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 401 and time.perf_counter() - t0 < 2.0
    t0 = time.perf_counter()
    r = client.post("/api/missions", content=big, headers=AUTH)
    assert r.status_code == 413 and time.perf_counter() - t0 < 2.0

    def chunks():  # no Content-Length: the limit holds while reading
        for _ in range(100):
            yield b" " * 65536

    r = client.post("/api/missions/validate", content=chunks(), headers=AUTH)
    assert r.status_code == 413
