"""`--signing-key` on the CLI: `gcs link keygen` (0600, never printed, never overwritten), the
refusals of `gcs fly/serve/params` that cannot sign, and one signed `gcs fly --sim` flight."""

from __future__ import annotations

import json
import stat

import pytest

from common.mavlink_signing import key_id, load_key_file
from gcs.cli.main import main

LINE = {
    "schema": "streamline.mission/1",
    "name": "signed line",
    "defaults": {"speed": 0.5},
    "segments": [{"type": "line", "start": [0, 0, -1.5], "end": [3, 0, -1.5]}],
    "geofence": {"max_horizontal_m": 10, "max_altitude_m": 5},
}


def test_keygen_creates_a_0600_key_and_prints_only_its_id(tmp_path, capsys):
    path = tmp_path / "link.key"
    assert main(["link", "keygen", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    key, _ = load_key_file(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert out == {"ok": True, "file": str(path), "key_id": key_id(key)}
    assert key.hex() not in json.dumps(out)
    assert main(["link", "keygen", str(path)]) == 2
    assert "not overwriting" in capsys.readouterr().err
    assert load_key_file(path)[0] == key


@pytest.mark.parametrize(
    "argv,message",
    [
        (["fly", "MISSION", "--in-process", "--signing-key", "KEY"], "needs a MAVLink link"),
        (["fly", "MISSION", "--connect", "serial:///dev/ttyUSB0:57600", "--signing-key", "KEY"],
         "udpin://HOST:PORT or udpout://HOST:PORT"),
        (["fly", "MISSION", "--signing-key", "OPEN"], "chmod 600"),
        (["serve", "--signing-key", "KEY"], "--signing-key: needs --connect URL or --sim"),
        (["serve", "--sim", "--signing-key", "OPEN"], "chmod 600"),
        (["params", "diff", "custom_hexa", "--signing-key", "MISSING", "--timeout", "1"],
         "cannot read signing key"),
    ],
)
def test_links_that_cannot_be_signed_are_refused(tmp_path, capsys, argv, message):
    mission = tmp_path / "line.json"
    mission.write_text(json.dumps(LINE))
    key = tmp_path / "k.key"
    assert main(["link", "keygen", str(key)]) == 0
    open_key = tmp_path / "open.key"
    open_key.write_bytes(bytes(32))
    open_key.chmod(0o644)
    subst = {"MISSION": str(mission), "KEY": str(key), "OPEN": str(open_key),
             "MISSING": str(tmp_path / "none.key")}
    capsys.readouterr()
    rc = main([subst.get(a, a) for a in argv])
    assert rc in (1, 2)
    captured = capsys.readouterr()
    assert message in captured.err + captured.out


@pytest.mark.mavlink
@pytest.mark.slow
def test_gcs_fly_sim_with_a_signing_key_flies_signed(tmp_path, capsys):
    mission = tmp_path / "line.json"
    mission.write_text(json.dumps(LINE))
    key = tmp_path / "k.key"
    assert main(["link", "keygen", str(key)]) == 0
    capsys.readouterr()
    rc = main(["fly", str(mission), "--sim", "--sim-speed", "2", "--signing-key", str(key),
               "--connect-timeout", "10", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0, out
    assert out["outcome"] == "completed"
    s = out["signing"]
    assert s["to_vehicle"] > 100 and s["to_mavsdk"] > 100, s
    assert s["dropped_unsigned"] == s["dropped_bad_signature"] == s["dropped_replayed"] == 0, s
    assert key.read_bytes().hex() not in json.dumps(out)
