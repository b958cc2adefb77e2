"""`gcs params show` and the offline error paths of the live commands."""

from __future__ import annotations

import json

import pytest

from airframe.param_meta import PARAM_META
from gcs.cli.main import main
from gcs.sim_launcher import free_udp_port


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_show_vehicle_name_lists_changed_values(capsys):
    code, out, _ = run(capsys, "params", "show", "typhoon_h480")
    assert code == 0
    assert f"{len(PARAM_META)} parameters, valid" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("MPC_XY_VEL_P_ACC"))
    assert line.split("*")[1].split()[:2] == ["3", "1.8"]  # value, PX4 default


def test_show_json_is_one_object_with_figures(capsys):
    code, out, _ = run(capsys, "params", "show", "custom_hexa", "--json", "--all")
    assert code == 0
    obj = json.loads(out)  # exactly one JSON document on stdout
    assert obj["ok"] and obj["count"] == len(obj["params"]) == len(PARAM_META)
    by = {p["name"]: p for p in obj["params"]}
    assert by["MIS_TAKEOFF_ALT"]["value"] == 1.2 and by["MIS_TAKEOFF_ALT"]["changed"]
    assert by["MPC_XY_VEL_P_ACC"]["changed"] is False
    assert obj["changed"] == sum(p["changed"] for p in obj["params"])


def test_show_reports_problems_with_line_numbers(tmp_path, capsys):
    f = tmp_path / "bad.params"
    f.write_text("# c\n1\t1\tMC_ROLL_P\t99\t9\n1\t1\tMC_ROLL_P\t5\t9\n")
    code, _, err = run(capsys, "params", "show", str(f))
    assert code == 2
    assert f"{f}:2: MC_ROLL_P" in err and "above the PX4 maximum 12" in err
    assert f"{f}:3: duplicate parameter MC_ROLL_P (first set on line 2)" in err
    code, out, _ = run(capsys, "params", "show", str(f), "--json")
    obj = json.loads(out)
    assert code == 2 and not obj["ok"]
    assert [p["line"] for p in obj["problems"]] == [2, 3]
    assert [p["loc"] for p in obj["problems"]] == [f"{f}:2", f"{f}:3"]


def test_show_missing_file(tmp_path, capsys):
    code, _, err = run(capsys, "params", "show", str(tmp_path / "none.params"))
    assert code == 2 and "none.params: no such file" in err


@pytest.mark.mavlink
def test_diff_without_vehicle_says_no_heartbeat(capsys):
    port = free_udp_port()
    code, out, _ = run(capsys, "params", "diff", "custom_hexa", "--connect",
                       f"udpin://127.0.0.1:{port}", "--timeout", "0.5", "--json")
    obj = json.loads(out)
    assert code == 2 and not obj["ok"]
    msg = obj["problems"][0]["msg"]
    assert "no autopilot heartbeat" in msg and str(port) in msg


def test_download_refuses_to_overwrite(tmp_path, capsys):
    f = tmp_path / "x.params"
    f.write_text("keep")
    code, _, err = run(capsys, "params", "download", str(f), "--connect", "udpin://127.0.0.1:9")
    assert code == 2 and "exists" in err and f.read_text() == "keep"


def test_show_unknown_vehicle_lists_the_known_ones(capsys):
    code, _, err = run(capsys, "params", "show", "nohexa")
    assert code == 2
    assert "unknown vehicle 'nohexa'" in err and "custom_hexa, typhoon_h480" in err
    code, out, _ = run(capsys, "params", "show", "nohexa", "--json")
    obj = json.loads(out)
    assert code == 2 and obj == {"ok": False, "problems": [{
        "loc": "FILE", "msg": "unknown vehicle 'nohexa' and no such file; known vehicles: "
        "custom_hexa, typhoon_h480"}]}


def test_list_offline_gives_table_metadata(capsys):
    code, out, _ = run(capsys, "params", "list", "custom_hexa", "--json", "--search", "cruise")
    obj = json.loads(out)
    assert code == 0 and obj["metadata"]["source"] == "table"
    (r,) = obj["params"]
    assert r["name"] == "MPC_XY_CRUISE" and r["value"] == 3.0 and r["units"] == "m/s"
    assert (r["min"], r["max"], r["default"], r["non_default"]) == (3.0, 20.0, 5.0, True)
    code, _, err = run(capsys, "params", "list")
    assert code == 2 and "give a parameter FILE" in err
