"""`gcs logs list|download` (gcs/cli/logs_cmd.py): recorded flights from a directory, the
vehicle's logs from a real simulator over MAVSDK (a log directory prepared before it starts,
so no flight is needed), one JSON object under --json, exit codes 0 / 1 / 2."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import pytest

from gcs.cli.main import main
from gcs.logs.flights import FlightLogDir
from gcs.sim_launcher import SimProcess, free_udp_port
from sim_bridge.ulog import FlightLogger


def run(capsys, *argv: str) -> tuple[int, dict]:
    capsys.readouterr()
    rc = main(["logs", *argv, "--json"])
    out = capsys.readouterr().out
    assert out.count("\n") == 1, out  # exactly one JSON object
    return rc, json.loads(out)


@pytest.fixture
def flights(tmp_path: Path) -> FlightLogDir:
    d = FlightLogDir(tmp_path / "flights")
    fid = d.new_flight("cli line", dt.datetime(2026, 12, 17, 8, 0, tzinfo=dt.UTC))
    d.file(fid, "csv").write_text("t_s\n0.0\n")
    d.file(fid, "tlog").write_bytes(b"\x00" * 8 + b"\xfd" * 40)
    return d


def test_list_and_download_a_recorded_flight(capsys, flights, tmp_path):
    rc, out = run(capsys, "list", "--dir", str(flights.root))
    assert rc == 0 and out["ok"] is True
    (f,) = out["flights"]
    assert f["id"] == "20261217T080000Z-cli-line" and f["files"] == {"csv": 8, "tlog": 48}
    dest = tmp_path / "copy.tlog"
    rc, out = run(capsys, "download", f["id"], "--dir", str(flights.root), "-o", str(dest))
    assert rc == 0 and out["size_bytes"] == 48
    assert dest.read_bytes() == flights.file(f["id"], "tlog").read_bytes()
    # a --dir given but missing is a typo to report, not an empty list
    rc, out = run(capsys, "list", "--dir", str(tmp_path / "none"))
    assert rc == 2 and out["problems"][0]["loc"] == "--dir"


@pytest.mark.parametrize("argv,loc", [
    (["download", "../../etc/passwd"], "id"),
    (["download", "nosuch"], "id"),
    (["download", "20261217T080000Z-cli-line", "--kind", "json"], "kind"),
    (["download", "20261217T080000Z-cli-line", "-o", "/nonexistent/dir/x"], "output"),
    (["download", "x", "--connect", "udpin://127.0.0.1:1"], "id"),
    (["download", "70000", "--connect", "udpin://127.0.0.1:1"], "id"),
])
def test_bad_input_is_exit_2_with_a_located_problem(capsys, flights, argv, loc):
    rc, out = run(capsys, *argv, "--dir", str(flights.root))
    assert rc == 2 and out["ok"] is False
    (p,) = out["problems"]
    assert p["loc"] == loc and p["msg"]


def test_no_vehicle_is_exit_1_within_the_timeout(capsys):
    rc, out = run(capsys, "list", "--connect", f"udpin://127.0.0.1:{free_udp_port()}",
                  "--timeout", "1")
    assert rc == 1 and out["problems"][0]["loc"] == "--connect"


@pytest.mark.mavlink
def test_the_vehicles_logs_list_and_download_byte_for_byte(capsys, tmp_path):
    log_dir = tmp_path / "vehicle"
    sample = {"vehicle_local_position": (1.0, 2.0, -3.0, 0.0, 0.0, 0.0, 0.0),
              "vehicle_attitude": (1.0, 0.0, 0.0, 0.0),
              "vehicle_global_position": (47.0, 8.0, 500.0), "vehicle_status": (2,)}
    for minute in (0, 1):  # two ULogs the simulator has "flown" before it starts
        fl = FlightLogger(log_dir, utc=lambda m=minute: dt.datetime(2026, 12, 17, 7, m, 0,
                                                                     tzinfo=dt.UTC))
        for k in range(300 + 200 * minute):
            fl.tick(0.01 * k, True, lambda: sample)
        fl.tick(10.0, False, lambda: sample)
    files = sorted(log_dir.glob("*/*.ulg"))
    with SimProcess(extra_args=("--log-dir", str(log_dir))) as sim:
        rc, out = run(capsys, "list", "--connect", sim.url, "--timeout", "15")
        assert rc == 0, out
        assert [(e["id"], e["size_bytes"]) for e in out["logs"]] == [
            (0, files[0].stat().st_size), (1, files[1].stat().st_size)]
        dest = tmp_path / "got.ulg"
        rc, out = run(capsys, "download", "1", "--connect", sim.url, "-o", str(dest),
                      "--timeout", "15")
        assert rc == 0, out
        assert dest.read_bytes() == files[1].read_bytes()
        rc, out = run(capsys, "download", "5", "--connect", sim.url, "--timeout", "15")
        assert rc == 2 and "has no log 5" in out["problems"][0]["msg"]


LINE = {"schema": "streamline.mission/1", "name": "cli tlog line", "defaults": {"speed": 1.0},
        "segments": [{"type": "line", "start": [0, 0, -1.5], "end": [3, 0, -1.5]}],
        "geofence": {"max_horizontal_m": 20, "max_altitude_m": 5}}


def test_tlog_needs_a_udp_link(capsys, tmp_path):
    mission = tmp_path / "line.json"
    mission.write_text(json.dumps(LINE))
    for extra in (["--in-process"], ["--connect", "serial:///dev/ttyUSB0:57600"]):
        capsys.readouterr()
        rc = main(["fly", str(mission), *extra, "--tlog", str(tmp_path / "x.tlog")])
        assert rc == 2 and "--tlog: needs a UDP MAVLink link" in capsys.readouterr().err


@pytest.mark.mavlink
@pytest.mark.slow
def test_gcs_fly_writes_the_tlog_beside_the_record(capsys, tmp_path):
    from tests.test_logs_flight import read_tlog

    mission = tmp_path / "line.json"
    mission.write_text(json.dumps(LINE))
    capsys.readouterr()
    rc = main(["fly", str(mission), "--sim", "--sim-speed", "1.5", "--record",
               str(tmp_path / "rec.csv"), "--connect-timeout", "10", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0, out
    assert out["tlog"]["path"] == str(tmp_path / "rec.tlog") and "signing" not in out
    assert out["tlog"]["dropped_datagrams"] == 0 and out["tlog"]["frames"] > 1000
    msgs = read_tlog(tmp_path / "rec.tlog")
    assert sum(len(v) for v in msgs.values()) == out["tlog"]["frames"]
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "SET_POSITION_TARGET_LOCAL_NED",
            "COMMAND_LONG"} <= set(msgs)
