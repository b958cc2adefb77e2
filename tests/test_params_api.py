"""The parameter API's edges without a vehicle: token required, hostile bodies answered with a
located 422 (never a 5xx), a missing confirmation refused, no vehicle a 503 with the reason."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from gcs.web.app import create_app
from gcs.web.settings import WebSettings

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def client(tmp_path: Path):
    s = WebSettings(missions_dir=tmp_path / "missions", token=TOKEN,
                    allowed_hosts=("testserver",))
    with TestClient(create_app(s), raise_server_exceptions=False) as c:
        yield c


def test_token_required(client: TestClient):
    assert client.get("/api/params").status_code == 401
    assert client.post("/api/params/set", json={"name": "A", "value": 1}).status_code == 401


def test_no_vehicle_is_a_503_with_the_reason(client: TestClient):
    r = client.get("/api/params", headers=AUTH)
    assert r.status_code == 503
    assert "no vehicle" in r.json()["detail"]["reason"]
    r = client.post("/api/params/set", json={"name": "MPC_XY_CRUISE", "value": 4.0},
                    headers=AUTH)
    assert r.status_code == 503 and r.json()["detail"]["command"] == "param-set"


@pytest.mark.parametrize(("body", "where"), [
    ({"name": "MPC_XY_CRUISE", "value": "4"}, ["body", "value"]),
    ({"name": "MPC_XY_CRUISE", "value": True}, ["body", "value"]),
    ({"name": "MPC_XY_CRUISE", "value": None}, ["body", "value"]),
    ({"name": "MPC_XY_CRUISE", "value": [1]}, ["body", "value"]),
    ({"name": "MPC_XY_CRUISE"}, ["body", "value"]),
    ({"name": "X" * 17, "value": 1}, ["body", "name"]),
    ({"name": "bad name", "value": 1}, ["body", "name"]),
    ({"name": 5, "value": 1}, ["body", "name"]),
])
def test_hostile_set_bodies_are_located_422(client: TestClient, body, where):
    r = client.post("/api/params/set", json=body, headers=AUTH)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:2] == where


def test_non_finite_values_are_refused(client: TestClient):
    for v in ("NaN", "Infinity", "-Infinity", "1e999"):
        r = client.post("/api/params/set", content=f'{{"name": "A", "value": {v}}}',
                        headers={**AUTH, "Content-Type": "application/json"})
        assert r.status_code == 422, (v, r.text)
    assert not math.isfinite(float("1e999"))


def test_files_are_checked_before_the_vehicle_is_asked(client: TestClient):
    r = client.post("/api/params/diff", json={"text": "1 1 MPC_XY_CRUISE abc 9\n"},
                    headers=AUTH)
    assert r.status_code == 422
    (p,) = r.json()["detail"]
    assert p["loc"] == ["body", "text", 1] and "line 1" in p["msg"]
    r = client.post("/api/params/diff", json={"text": "x" * 300_000}, headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][:2] == ["body", "text"]
    r = client.post("/api/params/apply", json={"text": "# empty\n"}, headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "confirm"]
    r = client.post("/api/params/apply", json={"text": "# empty\n", "confirm": "yes"},
                    headers=AUTH)
    assert r.status_code == 422


def test_reference_must_be_a_known_vehicle(client: TestClient):
    r = client.post("/api/params/reference", json={"vehicle": "nohexa"}, headers=AUTH)
    assert r.status_code == 422
    assert "known: custom_hexa, typhoon_h480" in r.json()["detail"][0]["msg"]
    r = client.post("/api/params/reference", json={"vehicle": "custom_hexa"}, headers=AUTH)
    assert r.status_code == 200 and r.json()["count"] == 140
