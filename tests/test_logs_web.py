"""The web logs routes (gcs.web.routers.logs): the flight list and its files with the token,
path tricks refused with a located 4xx before any path is built, and (one real flight on
`gcs serve --sim`) a flight recorded as CSV + .tlog + summary, listed and downloaded, and the
simulator's ULog listed and downloaded over MAVSDK LogFiles through the server."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from gcs.logs.flights import FlightLogDir
from gcs.web.app import create_app
from gcs.web.settings import WebSettings

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def flights(tmp_path: Path) -> FlightLogDir:
    d = FlightLogDir(tmp_path / "flights")
    fid = d.new_flight("One line")
    d.file(fid, "csv").write_text("t_s,phase\n0.0,follow\n")
    d.file(fid, "tlog").write_bytes(bytes(range(256)) * 3)
    d.write_summary(fid, {"outcome": "completed", "reason": "done", "duration_s": 12.5})
    (tmp_path / "secret.csv").write_text("secret")
    (tmp_path / "flights" / "evil.csv").symlink_to(tmp_path / "secret.csv")
    return d


@pytest.fixture
def client(tmp_path: Path, flights: FlightLogDir):
    settings = WebSettings(missions_dir=tmp_path / "missions", token=TOKEN,
                           allowed_hosts=("testserver",), flights_dir=flights.root)
    with TestClient(create_app(settings)) as c:
        yield c


def test_the_flight_list_needs_the_token_and_shows_files_and_outcome(client, flights):
    assert client.get("/api/logs/flights").status_code == 401
    r = client.get("/api/logs/flights", headers=AUTH)
    assert r.status_code == 200
    body = r.json()
    assert body["recording"] is True
    (f,) = body["flights"]  # the symlink out of the directory is not a flight
    assert f["id"].endswith("-One-line") and f["outcome"] == "completed"
    assert f["files"]["csv"] == 21 and f["files"]["tlog"] == 768 and f["duration_s"] == 12.5


def test_each_file_downloads_as_an_attachment(client, flights):
    fid = flights.flights()[0].id
    assert client.get(f"/api/logs/flights/{fid}/tlog").status_code == 401
    for kind in ("csv", "tlog", "json"):
        r = client.get(f"/api/logs/flights/{fid}/{kind}", headers=AUTH)
        assert r.status_code == 200, r.text
        assert r.content == flights.file(fid, kind).read_bytes()
        assert f'filename="{fid}.{kind}"' in r.headers["content-disposition"]
        assert r.headers["content-disposition"].startswith("attachment")


@pytest.mark.parametrize("path,status,loc", [
    ("../secret/csv", 404, "url"),  # the client resolves '..': outside the flight routes
    ("..%2Fsecret/csv", 422, "flight_id"),  # encoded: reaches the route as '../secret'
    ("%2e%2e/csv", 422, "flight_id"),
    ("%2e%2e%2f%2e%2e%2fsecret/csv", 422, "flight_id"),
    ("/etc/passwd/csv", 422, "flight_id"),
    ("a/b/csv", 422, "flight_id"),
    (".hidden/csv", 422, "flight_id"),
    ("x" * 200 + "/csv", 422, "flight_id"),
    ("FID/passwd", 422, "kind"),
    ("FID/%2e%2e", 422, "kind"),
    ("FID/tlog%00.csv", 422, "kind"),
    ("nosuch/csv", 404, "flight_id"),
    ("evil/csv", 404, "flight_id"),  # a symlink pointing out of the directory
])
def test_path_tricks_get_a_located_4xx(client, flights, path, status, loc):
    fid = flights.flights()[0].id
    r = client.get(f"/api/logs/flights/{path.replace('FID', fid)}", headers=AUTH)
    assert r.status_code == status, r.text
    (problem,) = r.json()["detail"]
    assert problem["loc"] == ["path", loc] and problem["msg"]
    assert "secret" not in r.text or "secret" in path


def test_a_missing_kind_of_an_existing_flight_is_a_404_at_kind(client, flights, tmp_path):
    fid = flights.flights()[0].id
    flights.file(fid, "tlog").unlink()
    r = client.get(f"/api/logs/flights/{fid}/tlog", headers=AUTH)
    assert r.status_code == 404 and r.json()["detail"][0]["loc"] == ["path", "kind"]


def test_vehicle_logs_without_a_vehicle_are_503_and_bad_ids_422(client):
    assert client.get("/api/logs/vehicle").status_code == 401
    r = client.get("/api/logs/vehicle", headers=AUTH)
    assert r.status_code == 503 and "no vehicle" in r.json()["detail"]["reason"]
    for bad in ("-1", "65536", "x", "1.5"):
        r = client.get(f"/api/logs/vehicle/{bad}", headers=AUTH)
        assert r.status_code == 422, (bad, r.text)
        assert r.json()["detail"][0]["loc"] == ["path", "log_id"]


def test_a_server_without_a_flights_dir_records_nothing(tmp_path):
    settings = WebSettings(missions_dir=tmp_path / "missions", token=TOKEN,
                           allowed_hosts=("testserver",))
    with TestClient(create_app(settings)) as c:
        assert c.get("/api/logs/flights", headers=AUTH).json() == {"recording": False,
                                                                  "flights": []}
        r = c.get("/api/logs/flights/x/csv", headers=AUTH)
        assert r.status_code == 404 and r.json()["detail"][0]["loc"] == ["path", "flight_id"]


@pytest.mark.mavlink
@pytest.mark.slow
def test_a_web_flight_is_recorded_and_its_logs_download(tmp_path):
    from pyulog import ULog

    from gcs.offboard.record import read_record
    from tests.browser_kit import Server
    from tests.test_logs_flight import read_tlog

    srv = Server(tmp_path / "missions", "--sim", "--flights", str(tmp_path / "flights"))
    try:
        srv.wait_for(lambda f: f["link"]["state"] == "ok", 60, "the simulator link")
        mission = {"schema": "streamline.mission/1", "name": "web line",
                   "defaults": {"speed": 1.0},
                   "segments": [{"type": "line", "start": [0, 0, -1.5], "end": [3, 0, -1.5]}],
                   "geofence": {"max_horizontal_m": 20, "max_altitude_m": 5}}
        r = srv.http.post("/api/vehicle/mission/start", json={"mission": mission}, timeout=30.0)
        assert r.status_code == 200, r.text
        srv.wait_for(lambda f: (f["guidance"].get("summary") or {}).get("outcome") is not None,
                     120, "the flight's end")
        flights = srv.http.get("/api/logs/flights").json()["flights"]
        assert len(flights) == 1 and flights[0]["outcome"] == "completed", flights
        fid = flights[0]["id"]
        assert set(flights[0]["files"]) == {"csv", "tlog", "json"}
        tlog = tmp_path / "got.tlog"
        tlog.write_bytes(srv.http.get(f"/api/logs/flights/{fid}/tlog").content)
        assert tlog.read_bytes() == (tmp_path / "flights" / f"{fid}.tlog").read_bytes()
        rows = read_record(tmp_path / "flights" / f"{fid}.csv")
        xyz = np.array([[m.x, m.y, m.z] for m in read_tlog(tlog)["LOCAL_POSITION_NED"]])
        est = np.array([[float(r[k]) for k in ("est_n_m", "est_e_m", "est_d_m")]
                        for r in rows if r["est_n_m"] != ""])
        assert len(est) > 50  # every estimate the runner used is a LOCAL_POSITION_NED sent
        nearest = np.min(np.linalg.norm(est[:, None, :] - xyz[None, :, :], axis=2), axis=1)
        assert nearest.max() < 2e-6, nearest.max()
        summary = json.loads((tmp_path / "flights" / f"{fid}.json").read_text())
        assert summary["tlog"]["dropped_datagrams"] == 0

        logs = srv.http.get("/api/logs/vehicle", timeout=60.0).json()["logs"]
        assert len(logs) == 1 and logs[0]["id"] == 0 and logs[0]["size_bytes"] > 1000
        r = srv.http.get("/api/logs/vehicle/0", timeout=120.0)
        assert r.status_code == 200 and len(r.content) == logs[0]["size_bytes"]
        got = tmp_path / "vehicle.ulg"
        got.write_bytes(r.content)
        names = {d.name for d in ULog(str(got)).data_list}
        assert "vehicle_local_position" in names
        r = srv.http.get("/api/logs/vehicle/7", timeout=60.0)
        assert r.status_code == 404 and r.json()["detail"][0]["loc"] == ["path", "log_id"]
        assert srv.interrupt() == 0
    finally:
        if srv.proc.poll() is None:
            srv.proc.kill()
            srv.proc.wait(10)
    assert not [p for p in tmp_path.glob("flights/.*")], os.listdir(tmp_path / "flights")
