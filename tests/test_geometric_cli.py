"""`gcs sim-run MISSION --controller geometric|attitude-rate`: one JSON object with the
figures, the vehicle lands, bad options are clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.cli.main import main


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict]:
    code = main(["sim-run", "examples/thesis-circle.json", *argv, "--json"])
    out = capsys.readouterr().out
    assert out.count("\n") == 1, out  # exactly one JSON object
    return code, json.loads(out)


@pytest.mark.parametrize("controller", ["geometric", "attitude-rate"])
def test_sim_run_geometric_flies_the_circle_and_lands(capsys, controller: str) -> None:
    code, out = run_cli(capsys, "--vehicle", "custom_hexa", "--controller", controller,
                        "--speed", "1.0")  # fmt: skip
    assert code == 0, out
    assert out["ok"] and out["complete"] and out["landed"]
    assert out["controller"] == controller and out["gains"] == "preset custom_hexa"
    assert out["rms_xte_m"] < 0.10
    assert out["collisions"] == 0
    # two turns of r = 2 m at 1 m/s (+ the 2 s speed ramp)
    assert 25.0 < out["duration_s"] < 30.0


def test_sim_run_gains_file_override(capsys, tmp_path: Path) -> None:
    gains = tmp_path / "soft.json"
    gains.write_text(json.dumps({"k_v": 2.0}))
    code, out = run_cli(capsys, "--vehicle", "custom_hexa", "--controller", "geometric",
                        "--speed", "1.0", "--gains", str(gains), "--no-field-ff")  # fmt: skip
    assert code == 0 and out["gains"] == str(gains) and out["feed_forward"] is False
    # k_v 5.3 -> 2.0 and no field feed-forward: the velocity lags more across the path.
    assert out["rms_xte_m"] > 0.10


@pytest.mark.parametrize(
    ("argv", "loc", "message"),
    [
        (["--controller", "geometric", "--gains", "/no/such/gains.json"],
         "--gains", "/no/such/gains.json: no such file"),
        (["--gains", "x.json"], "--controller", "need --controller geometric or attitude-rate"),
        (["--no-drag-ff"], "--controller", "need --controller geometric or attitude-rate"),
        (["--controller", "geometric", "--speed", "-1"], "--speed", "must be > 0"),
    ],
)  # fmt: skip
def test_sim_run_geometric_bad_options(capsys, argv: list[str], loc: str, message: str) -> None:
    code, out = run_cli(capsys, *argv)
    assert code == 2
    assert out["ok"] is False and out["problems"][0]["loc"] == loc
    assert message in out["problems"][0]["msg"]


def test_sim_run_unknown_controller_is_an_argparse_error(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["sim-run", "examples/thesis-circle.json", "--controller", "pid"])
    assert info.value.code == 2
    assert "invalid choice: 'pid'" in capsys.readouterr().err
