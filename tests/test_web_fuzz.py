"""Issue 15, strict input: hostile documents against the mission, .plan, field-preview and
command schemas are answered 4xx with a location, never 5xx, and leave the store unchanged.

Hypothesis mutates valid documents: one to three leaves (or containers) replaced by hostile
values (strings that look like numbers, booleans, null, NaN/Infinity, +-1e308, 10^18, empty
or wrong containers, long strings). The listed defects of the issue are pinned by name in
test_web_hostile.py; this is the family around them."""

from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from test_web_api import _qgc_plan

from gcs.web.app import create_app
from gcs.web.settings import WebSettings

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"}

HOSTILE = st.sampled_from([
    "1.0", "", "x" * 5000, True, False, None, math.nan, math.inf, -math.inf, 1e308, -1e308,
    10**18, -(10**18), [], {}, [1, 2], [1, 2, 3, 4], [[]], {"a": 1}, [None, None, None],
    ["1", "2"], 0, -1, 1e-320,
])

MISSION = {
    "schema": "streamline.mission/1", "name": "fuzz",
    "defaults": {"speed": 0.5, "convergence_speed": 0.3, "k_f": 8.0},
    "segments": [
        {"type": "line", "start": [0, 0, -2], "end": [5, 0, -2]},
        {"type": "circle", "center": [5, 2, -2], "radius": 2, "start_bearing_deg": 180,
         "turns": 0.5, "direction": "ccw", "normal": [0, 0, -1]},
        {"type": "hover", "position": [5, 4, -2], "duration_s": 1},
    ],
    "obstacles": [{"type": "cylinder", "center": [2, 2], "radius": 0.5, "height": 3},
                  {"type": "box", "min": [0, 5, -3], "max": [1, 6, 0]}],
    "geofence": {"max_horizontal_m": 30, "max_altitude_m": 10, "min_altitude_m": 0,
                 "polygon": [[-10, -10], [20, -10], [20, 20], [-10, 20]]},
    "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_m": 400},
    "speed_schedule": [{"t_s": 1.0, "speed": 0.4, "ramp_s": 0.5}],
}


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, (*prefix, i))


def _mutate(doc, draw):
    doc = copy.deepcopy(doc)
    paths = [p for p in _paths(doc) if p]
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        parent = doc
        try:
            for k in path[:-1]:
                parent = parent[k]
            parent[path[-1]] = draw(HOSTILE)
        except (KeyError, IndexError, TypeError):
            continue
    return doc


@st.composite
def hostile_mission(draw):
    return _mutate(MISSION, draw)


@st.composite
def hostile_plan(draw):
    return _mutate(_qgc_plan(), draw)


@st.composite
def hostile_preview(draw):
    body = {"mission": MISSION, "north_min_m": -5, "north_max_m": 10, "east_min_m": -5,
            "east_max_m": 10, "spacing_m": 1.0, "down_m": -2, "segment": 0}
    return _mutate(body, draw)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fuzz")
    settings_ = WebSettings(missions_dir=Path(tmp) / "missions", token=TOKEN,
                            allowed_hosts=("testserver",))
    with TestClient(create_app(settings_)) as c:
        yield c


def _post(client: TestClient, url: str, body) -> object:
    # json.dumps writes NaN/Infinity as the tokens browsers never send but attackers do
    return client.post(url, content=json.dumps(body), headers=AUTH)


def _located(r) -> bool:
    detail = r.json().get("detail")
    if isinstance(detail, list):
        return bool(detail) and all("loc" in d and "msg" in d for d in detail)
    return isinstance(detail, dict | str) and bool(detail)


def _listing(client: TestClient) -> list:
    return client.get("/api/missions", headers=AUTH).json()


# make fuzz raises the count (FUZZ_EXAMPLES) and draws fresh examples (tests/conftest.py)
FUZZ = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "60")), deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


@FUZZ
@given(doc=hostile_mission())
@example(doc={**MISSION, "segments": [  # found by CI: 1e308**2 overflowed the length check
    MISSION["segments"][0], {**MISSION["segments"][1], "normal": [1e308, 0, 0]}]})
def test_mission_bodies_are_2xx_or_located_4xx(client: TestClient, doc):
    before = _listing(client)
    for url in ("/api/missions/validate", "/api/missions"):
        r = _post(client, url, doc)
        assert r.status_code < 500, (url, r.status_code, r.text[:500])
        if r.status_code >= 400:
            assert 400 <= r.status_code < 500 and _located(r), r.text[:500]
            assert _listing(client) == before
        elif url == "/api/missions":
            client.delete(f"/api/missions/{r.json()['id']}", headers=AUTH)


@FUZZ
@given(doc=hostile_plan())
def test_plan_imports_are_2xx_or_located_4xx(client: TestClient, doc):
    before = _listing(client)
    r = _post(client, "/api/missions/import?format=plan", doc)
    assert r.status_code < 500, (r.status_code, r.text[:500])
    if r.status_code >= 400:
        assert _located(r), r.text[:500]
    assert _listing(client) == before


@FUZZ
@given(doc=hostile_preview())
def test_field_previews_are_2xx_or_located_4xx(client: TestClient, doc):
    r = _post(client, "/api/field/preview", doc)
    assert r.status_code < 500, (r.status_code, r.text[:500])
    if r.status_code >= 400:
        assert _located(r), r.text[:500]


@FUZZ
@given(url=st.sampled_from(["/api/vehicle/takeoff", "/api/vehicle/mission/speed",
                            "/api/vehicle/mission/start"]),
       value=HOSTILE, key=st.sampled_from(["altitude_m", "speed_m_s", "mission_id", "mission",
                                           "extra"]))
def test_command_bodies_are_located_4xx(client: TestClient, url, value, key):
    before = _listing(client)
    r = _post(client, url, {key: value})
    # no vehicle in this app: a well-formed command gets 503 "no vehicle", never a 500
    assert r.status_code < 500 or r.status_code == 503, (r.status_code, r.text[:500])
    if r.status_code != 503:
        assert 400 <= r.status_code < 500 and _located(r), r.text[:500]
    assert _listing(client) == before
