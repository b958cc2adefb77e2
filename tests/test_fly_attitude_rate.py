"""`gcs fly --controller attitude-rate`: thesis eq. 3.5 body rates + thrust through MAVSDK at
100 Hz (against the MAVLink simulator), and the refusals (radio links, bad gains/vehicle)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.cli.fly_cmd import attitude_rate_link_problem, serial_baud
from gcs.cli.main import main
from gcs.offboard.record import read_record

ROOT = Path(__file__).resolve().parents[1]
RADIUS_M = 2.0
TURNS = 0.5
SPEED_M_S = 0.5
# Half of the thesis circle (examples/thesis-circle.json: centre (2, 0), r 2 m, 1.2 m up) at
# 0.5 m/s, then land: about 13 s of path following.
HALF_CIRCLE = {
    "schema": "streamline.mission/1",
    "name": "half thesis circle",
    "defaults": {"speed": SPEED_M_S, "convergence_speed": 0.2, "k_f": 8.0},
    "segments": [
        {
            "type": "circle",
            "center": [2.0, 0.0, -1.2],
            "radius": RADIUS_M,
            "start_bearing_deg": 180,
            "turns": TURNS,
            "direction": "cw",
        }
    ],
    "geofence": {"max_horizontal_m": 10.0, "max_altitude_m": 5.0, "min_altitude_m": 0.0},
    "finish": "land",
}
RADIO_REFUSAL = (
    "attitude-rate needs the companion's wired link; 100 Hz of SET_ATTITUDE_TARGET does not "
    "fit a 57600 radio"
)


def write_mission(tmp_path: Path) -> Path:
    path = tmp_path / "half-circle.json"
    path.write_text(json.dumps(HALF_CIRCLE))
    return path


@pytest.mark.slow
@pytest.mark.mavlink
@pytest.mark.realtime
def test_gcs_fly_sim_attitude_rate_flies_the_circle_part(tmp_path):
    """The whole CLI path: simulator child, MAVSDK, runner at 100 Hz, SET_ATTITUDE_TARGET.
    Measured 0.3 cm RMS (1x real time) and 0.5 cm (2x) truth cross-track on custom_hexa.

    At 1x (a realtime test, make test's serial pass): at --sim-speed 2 the 100 Hz of
    simulated time is 200 Hz of wall clock (a 5 ms period for a gRPC call and a tick), and
    with a busy core the runner skipped late ticks ("fell behind by more than a period") so
    ``achieved_rate_hz`` fell out of its 10 %: the flake of issue 17. At 1x the period is
    the product's own 10 ms."""
    mission = write_mission(tmp_path)
    rec = tmp_path / "rec.csv"
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli.main", "fly", str(mission), "--sim", "--sim-speed", "1",
         "--controller", "attitude-rate", "--record", str(rec), "--json"],
        capture_output=True, text=True, timeout=240, cwd=ROOT,
        env={**os.environ, "MAVLINK20": "1"},
    )  # fmt: skip
    assert proc.returncode == 0, (proc.stdout[-2000:], proc.stderr[-2000:])
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1
    s = json.loads(lines[0])
    assert s["outcome"] == "completed", s["reason"]
    assert (s["controller"], s["vehicle"], s["rate_hz"]) == ("attitude-rate", "custom_hexa", 100)
    assert s["gains"] == "preset custom_hexa"
    assert s["truth_cross_track_rms_m"] < 0.15
    assert s["cross_track_rms_m"] < 0.15
    assert s["achieved_rate_hz"] == pytest.approx(100.0, rel=0.1)
    assert s["landed"] and s["disarmed"]
    arc_s = TURNS * 2 * math.pi * RADIUS_M / SPEED_M_S
    (circle,) = [seg for seg in s["segments"] if seg["kind"] == "circle"]
    assert circle["duration_s"] == pytest.approx(arc_s, rel=0.1)
    follow = [r for r in read_record(rec) if r["phase"] == "follow"]
    assert follow and {r["sp_kind"] for r in follow} == {"rate"}


def test_serial_baud_of_mavsdk_urls():
    assert serial_baud("serial:///dev/ttyUSB0:57600") == 57600
    assert serial_baud("serial_flowcontrol:///dev/ttyS1:921600") == 921600
    assert serial_baud("serial:///dev/ttyUSB0") == 57600  # the radio default
    assert serial_baud("udpin://0.0.0.0:14540") is None
    assert serial_baud("tcpout://10.0.0.2:5760") is None


def test_link_check_refuses_radios_and_passes_the_wired_link():
    assert RADIO_REFUSAL in attitude_rate_link_problem("serial:///dev/ttyUSB0:57600", 100.0)
    # 115200 is still a radio (and 100 Hz of ATTITUDE_QUATERNION + LOCAL_POSITION_NED alone
    # needs 10 kB/s of downlink), whatever the uplink arithmetic says.
    assert "does not fit a 115200 radio" in attitude_rate_link_problem(
        "serial:///dev/ttyUSB0:115200", 100.0
    )
    assert attitude_rate_link_problem("serial:///dev/ttyS2:921600", 100.0) is None
    # 921600 baud carries 92 kB/s, half of it the budget: 500 Hz (25.5 kB/s) fits, and
    # 230400 baud (11.5 kB/s budget) does not carry 250 Hz (12.75 kB/s).
    assert attitude_rate_link_problem("serial:///dev/ttyS2:921600", 500.0) is None
    assert attitude_rate_link_problem("serial:///dev/ttyS2:230400", 250.0) is not None
    assert attitude_rate_link_problem("udpin://0.0.0.0:14540", 100.0) is None


def test_cli_refuses_attitude_rate_over_a_radio(tmp_path, capsys):
    mission = write_mission(tmp_path)
    argv = ["fly", str(mission), "--connect", "serial:///dev/ttyUSB0:57600",
            "--controller", "attitude-rate", "--json"]  # fmt: skip
    assert main(argv) == 2
    captured = capsys.readouterr()
    (problem,) = json.loads(captured.out)["problems"]  # --json: one object, the problem
    assert problem["loc"] == "--controller"
    assert RADIO_REFUSAL in problem["msg"]
    assert "5430 B/s uplink against a 2880 B/s budget" in problem["msg"]


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--gains", "GAINS"], "--gains: needs --controller attitude-rate"),
        (["--controller", "attitude-rate", "--vehicle", "x500"], "unknown vehicle 'x500'"),
        (["--controller", "attitude-rate", "--gains", "nowhere.json"],
         "--gains: nowhere.json: no such file"),
        (["--controller", "attitude-rate", "--gains", "GAINS"], "GAINS: unknown gain(s) k_x"),
    ],
)  # fmt: skip
def test_cli_bad_attitude_rate_options_exit_2_with_a_reason(tmp_path, capsys, extra, message):
    mission = write_mission(tmp_path)
    gains = tmp_path / "gains.json"
    gains.write_text(json.dumps({"preset": "custom_hexa", "k_x": 1.0}))
    extra = [str(gains) if a == "GAINS" else a for a in extra]
    assert main(["fly", str(mission), "--in-process", *extra]) == 2
    assert message.replace("GAINS", str(gains)) in capsys.readouterr().err


def test_in_process_attitude_rate_with_a_gains_file(tmp_path, capsys):
    """--in-process with a gains file (lockstep, seconds): the file's gains are used."""
    mission = write_mission(tmp_path)
    gains = tmp_path / "gains.json"
    gains.write_text(json.dumps({"preset": "custom_hexa", "k_v": 6.0}))
    argv = ["fly", str(mission), "--in-process", "--controller", "attitude-rate",
            "--gains", str(gains), "--json"]  # fmt: skip
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["outcome"] == "completed" and s["gains"] == str(gains)
    assert s["achieved_rate_hz"] == pytest.approx(100.0, rel=0.02)
    assert s["truth_cross_track_rms_m"] < 0.05
