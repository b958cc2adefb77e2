"""The `gcs` command-line conventions, checked on every subcommand the parser has.

Walks the argparse tree (gcs.cli.main.build_parser) and checks, for every leaf command:
- it takes --json unless it reports no figures (the server);
- a missing input file (or, for commands that read none, a bad value) exits 2, and under
  --json prints exactly one JSON object on stdout: {"ok": false, "problems": [{loc, msg}]}
  with the offending argument located;
- the known vehicles are listed wherever a vehicle name is refused.

A new subcommand fails test_every_subcommand_has_a_bad_input_case until it is added to
BAD_INPUT below: the table is the list of commands the conventions are checked on.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator

import pytest

from airframe.spec import available_vehicles
from gcs.cli.main import build_parser, main

MISSING = "/nonexistent/streamline-cli-test/missing"

# Leaf command -> (argv after the command, the loc the problem must name). Every argv points
# at a missing input file, or gives a bad value where the command reads no file.
BAD_INPUT: dict[str, tuple[list[str], str]] = {
    "mission validate": ([f"{MISSING}.json"], "file"),
    "mission field": ([f"{MISSING}.json", "--at", "0,0,-1"], "file"),
    "mission fly-kinematic": ([f"{MISSING}.json"], "file"),
    "mission import": ([f"{MISSING}.plan"], f"{MISSING}.plan"),
    "mission export": ([f"{MISSING}.json", "--plan"], f"{MISSING}.json"),
    "sim": (["--world", f"{MISSING}.json", "--duration", "0.1"], "--world"),
    "sim-run": ([f"{MISSING}.json"], "MISSION.json"),
    "fly": ([f"{MISSING}.json", "--in-process"], "mission"),
    "scenario list": (["--bogus-option"], "arguments"),
    "scenario run": ([f"{MISSING}.json"], f"{MISSING}.json"),
    "scenario report": ([f"{MISSING}.json"], f"{MISSING}.json"),
    "scenario sweep": ([f"{MISSING}.json"], f"{MISSING}.json"),
    "serve": (["--connect", "udpin://127.0.0.1:14999", "--signing-key", f"{MISSING}.key"],
              "--signing-key"),
    "params show": ([f"{MISSING}.params"], f"{MISSING}.params"),
    "params diff": ([f"{MISSING}.params", "--timeout", "1"], f"{MISSING}.params"),
    "params upload": ([f"{MISSING}.params", "--timeout", "1"], f"{MISSING}.params"),
    "params download": ([f"{MISSING}/out.params", "--timeout", "1"], "FILE"),
    "params list": ([f"{MISSING}.params"], f"{MISSING}.params"),
    "logs list": (["--dir", MISSING], "--dir"),
    "logs download": (["1", "--dir", MISSING], "--dir"),
    "radio-sim": (["--loss", "2"], "--loss"),
    "link budget": (["--baud", "2400"], "--baud/--share"),
    "link keygen": ([f"{MISSING}/link.key"], "FILE"),
}

# Commands that report no figures, so take no --json: the web server runs until stopped.
NO_JSON = {"serve"}

# Commands whose output is JSON with or without --json (the field sample is a JSON document).
ALWAYS_JSON = {"mission field"}



def _leaves(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()
            ) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield " ".join(prefix), parser
        return
    for action in subs:
        for name, sub in action.choices.items():
            yield from _leaves(sub, (*prefix, name))


LEAVES = dict(_leaves(build_parser()))


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _one_problems_object(out: str) -> dict:
    lines = out.splitlines()
    assert len(lines) == 1, f"expected exactly one JSON line on stdout, got {out!r}"
    obj = json.loads(lines[0])
    assert isinstance(obj, dict) and obj["ok"] is False, obj
    assert isinstance(obj["problems"], list) and obj["problems"], obj
    for p in obj["problems"]:
        assert set(p) >= {"loc", "msg"} and isinstance(p["loc"], str) and p["msg"], p
    return obj


def test_every_subcommand_has_a_bad_input_case():
    assert set(LEAVES) == set(BAD_INPUT), "add new subcommands to BAD_INPUT"
    assert len(LEAVES) >= 19


@pytest.mark.parametrize("command", sorted(LEAVES))
def test_figure_reporting_commands_take_json(command: str):
    options = {o for a in LEAVES[command]._actions for o in a.option_strings}
    assert ("--json" in options) != (command in NO_JSON), command


@pytest.mark.parametrize("command", sorted(BAD_INPUT))
def test_bad_input_exits_2_with_the_problems_shape(command: str, capsys):
    argv, loc = BAD_INPUT[command]
    json_flag = [] if command in NO_JSON else ["--json"]
    code, out, err = _run(capsys, [*command.split(), *argv, *json_flag])
    assert code == 2, (out, err)
    if command in NO_JSON:
        assert out.strip() == "" or "Streamline GCS serving" not in out
        assert f"gcs {command}: {loc}: " in err
        return
    obj = _one_problems_object(out)
    assert obj["problems"][0]["loc"] == loc, obj
    # and without --json: nothing on stdout, the located problem on stderr, still exit 2
    code, out, err = _run(capsys, [*command.split(), *argv])
    assert code == 2
    if command in ALWAYS_JSON:
        assert _one_problems_object(out) == obj
    else:
        assert out == "" and loc in err, (out, err)


def test_missing_file_is_2_in_the_commands_that_used_to_disagree(capsys):
    """The issue's example: `mission validate` said 1 and `sim-run` 2 for a missing file."""
    for argv in (["mission", "validate", f"{MISSING}.json"], ["sim-run", f"{MISSING}.json"]):
        code, out, _ = _run(capsys, [*argv, "--json"])
        assert code == 2
        assert "no such file" in _one_problems_object(out)["problems"][0]["msg"]


@pytest.mark.parametrize("argv", [
    ["sim-run", "examples/fig52-line.json"],
    ["fly", "examples/fig52-line.json", "--in-process"],
    ["sim", "--duration", "0.1"],
])
def test_an_unknown_vehicle_lists_the_known_ones(argv: list[str], capsys):
    code, out, _ = _run(capsys, [*argv, "--vehicle", "nohexa", "--json"])
    assert code == 2
    p = _one_problems_object(out)["problems"][0]
    assert p["loc"] == "--vehicle"
    assert p["msg"] == f"unknown vehicle 'nohexa'; known: {', '.join(available_vehicles())}"


def test_argparse_errors_follow_the_shape_under_json(capsys):
    code, out, _ = _run(capsys, ["link", "budget", "--share", "1.5", "--json"])
    assert code == 2
    assert _one_problems_object(out)["problems"] == [
        {"loc": "--share", "msg": "must be in (0, 1], got 1.5"}]
    code, out, err = _run(capsys, ["link", "budget", "--share", "1.5"])
    assert code == 2 and out == "" and "--share" in err


@pytest.mark.parametrize("value_m, text", [
    (0.0004, "0.400 mm"),  # sim-run printed this as "RMS 0.0 cm"
    (0.0123, "1.23 cm"), (0.009999, "10.0 mm"), (0.5, "50.0 cm"), (1.234, "1.23 m"),
    (0.0, "0 mm"), (None, "-"),
])
def test_lengths_are_printed_in_a_unit_that_shows_them(value_m, text):
    from gcs.cli.output import format_length_m

    assert format_length_m(value_m) == text
