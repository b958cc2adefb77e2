"""Mission file model and validation: every problem reported with its location and message."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest
from pydantic import TypeAdapter, ValidationError

from gcs.mission import (
    Mission,
    MissionError,
    ValidationLimits,
    load_mission,
    mission_from_dict,
    mission_to_dict,
    save_mission,
)
from gcs.mission.io import mission_from_json
from gcs.mission.validation import CheckedMission

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

ISSUE_EXAMPLE = {
    "schema": "streamline.mission/1", "name": "thesis circle",
    "defaults": {"speed": 0.2, "convergence_speed": 0.2, "k_f": 8.0},
    "segments": [
        {"type": "line", "start": [0, 0, -1.2], "end": [0, 2, -1.2]},
        {"type": "circle", "center": [0, 0, -1.2], "radius": 2.0, "start_bearing_deg": 90,
         "turns": 1.0, "direction": "cw"},
        {"type": "hover", "position": [0, 2, -1.2], "duration_s": 5.0, "speed": 0.0}],
    "obstacles": [{"type": "cylinder", "center": [0, 0], "radius": 0.4, "height": 3.0}],
}


def problems_of(data, limits=None) -> list[tuple[str, str]]:
    with pytest.raises(MissionError) as info:
        mission_from_dict(data, limits)
    return [(p.location, p.message) for p in info.value.problems]


def with_segment(index: int, **changes) -> dict:
    data = copy.deepcopy(ISSUE_EXAMPLE)
    data["segments"][index].update(changes)
    return data


def test_issue_example_loads_with_its_keys():
    m = mission_from_dict(ISSUE_EXAMPLE)
    assert m.schema_id == "streamline.mission/1"
    assert [s.type for s in m.segments] == ["line", "circle", "hover"]
    assert m.defaults.speed == 0.2 and m.defaults.k_f == 8.0
    assert m.finish == "land"
    assert m.obstacles[0].height == 3.0


@pytest.mark.parametrize("name", ["thesis-circle", "line-hover-circle-hover-line", "fig52-line"])
def test_examples_are_valid(name):
    m = load_mission(EXAMPLES / f"{name}.json")
    assert m.segments


def test_thesis_circle_example_matches_the_thesis_setup():
    m = load_mission(EXAMPLES / "thesis-circle.json")
    circle = m.segments[0]
    assert circle.type == "circle" and circle.radius == 2.0 and circle.center[2] == -1.2
    obstacle = m.obstacles[0]
    assert obstacle.type == "cylinder" and tuple(obstacle.center) == tuple(circle.center[:2])


def test_circle_start_and_end_follow_the_bearing_convention():
    # start_bearing 90 = east of the centre; a cw quarter turn from north ends east.
    data = with_segment(1, start_bearing_deg=90.0, turns=0.25)
    c = mission_from_dict({**data, "segments": data["segments"][:2]}).segments[1]
    assert c.start_point() == pytest.approx((0.0, 2.0, -1.2), abs=1e-12)
    assert c.end_point() == pytest.approx((-2.0, 0.0, -1.2), abs=1e-12)  # east -> south (cw)
    ccw = c.model_copy(update={"direction": "ccw"})
    assert ccw.end_point() == pytest.approx((2.0, 0.0, -1.2), abs=1e-12)  # east -> north
    north = c.model_copy(update={"start_bearing_deg": 0.0})
    assert north.end_point() == pytest.approx((0.0, 2.0, -1.2), abs=1e-12)


def test_zero_length_line_is_reported_at_its_end():
    probs = problems_of(with_segment(0, end=[0, 0, -1.2]))
    assert ("segments[0].end", "zero-length line: end is the same point as start") in probs


@pytest.mark.parametrize("radius", [0.0, -2.0])
def test_radius_must_be_positive(radius):
    probs = dict(problems_of(with_segment(1, radius=radius)))
    assert probs["segments[1].radius"] == f"must be > 0 (got {radius})"


def test_non_finite_numbers_are_reported_everywhere():
    text = json.dumps(ISSUE_EXAMPLE).replace('"radius": 2.0', '"radius": NaN')
    text = text.replace('"duration_s": 5.0', '"duration_s": Infinity')
    text = text.replace('"end": [0, 2, -1.2]', '"end": [0, -Infinity, -1.2]')
    with pytest.raises(MissionError) as info:
        mission_from_json(text)
    probs = {p.location: p.message for p in info.value.problems}
    assert probs["segments[1].radius"] == "must be a finite number (got nan)"
    assert probs["segments[2].duration_s"] == "must be a finite number (got inf)"
    assert probs["segments[0].end[1]"] == "must be a finite number (got -inf)"


def test_negative_duration():
    probs = dict(problems_of(with_segment(2, duration_s=-1.5)))
    assert probs["segments[2].duration_s"] == "must be >= 0 (got -1.5)"


def test_speeds_above_a_configurable_limit():
    data = with_segment(1, speed=1.5, convergence_speed=2.5)
    data["defaults"]["speed"] = 1.2
    data["speed_schedule"] = [{"t_s": 3.0, "speed": -1.1}]
    probs = dict(problems_of(data, ValidationLimits(max_speed_m_s=1.0,
                                                    max_convergence_speed_m_s=2.0)))
    assert probs["segments[1].speed"] == "1.5 m/s is above the limit of 1.0 m/s"
    assert probs["segments[1].convergence_speed"] == "2.5 m/s is above the limit of 2.0 m/s"
    assert probs["defaults.speed"] == "1.2 m/s is above the limit of 1.0 m/s"
    assert probs["speed_schedule[0].speed"] == "-1.1 m/s is above the limit of 1.0 m/s"
    # The same mission is fine under the default limits.
    assert mission_from_dict(data).segments[1].speed == 1.5


def test_gap_between_segments_says_how_far_apart():
    data = with_segment(1, center=[0.0, 0.5, -1.2])  # circle now starts at (0, 2.5, -1.2)
    probs = dict(problems_of(data))
    msg = probs["segments[1].start_bearing_deg"]
    assert "0.500 m away from the end of segments[0]" in msg and "tolerance 0.05 m" in msg
    msg = probs["segments[2].position"]
    assert "0.500 m away from the end of segments[1]" in msg
    # A looser tolerance accepts it.
    mission_from_dict(data, ValidationLimits(gap_tolerance_m=0.6))


def test_gap_at_a_line_start():
    data = copy.deepcopy(ISSUE_EXAMPLE)
    data["segments"].append({"type": "line", "start": [0, 2.3, -1.2], "end": [1, 2, -1.2]})
    probs = dict(problems_of(data))
    assert "0.300 m away from the end of segments[2]" in probs["segments[3].start"]


def test_every_problem_is_reported_at_once():
    data = copy.deepcopy(ISSUE_EXAMPLE)
    data["segments"][0]["end"] = [0, 0, -1.2]
    data["segments"][1]["radius"] = -1
    data["segments"][2]["duration_s"] = -3
    data["segments"].append({"type": "line", "start": [9, 9, -1.2], "end": [1, 1, -1.2],
                             "speed": 50.0})
    data["defaults"]["k_f"] = 0
    probs = problems_of(data)
    locations = [loc for loc, _ in probs]
    for loc in ("segments[0].end", "segments[1].radius", "segments[2].duration_s",
                "defaults.k_f", "segments[3].speed", "segments[3].start"):
        assert loc in locations, (loc, probs)
    text = str(MissionError([]))
    assert "0 problems" in text


def test_error_text_lists_location_and_message():
    with pytest.raises(MissionError) as info:
        mission_from_dict(with_segment(1, radius=0))
    assert "segments[1].radius: must be > 0" in str(info.value)


def test_structure_errors_have_locations():
    data = copy.deepcopy(ISSUE_EXAMPLE)
    data["segments"][0]["raduis"] = 2
    data["segments"][1]["type"] = "spiral"
    del data["segments"][2]["position"]
    data["segments"].append({"start": [0, 0, 0]})
    data["schema"] = "streamline.mission/9"
    probs = dict(problems_of(data))
    assert probs["segments[0].raduis"].startswith("unknown key")
    assert probs["segments[1]"] == ("unknown type 'spiral' (expected one of 'line', 'circle', "
                                    "'hover')")
    assert probs["segments[2].position"] == "required field is missing"
    assert probs["segments[3]"] == 'needs a "type" key'
    assert probs["schema"].startswith("must be 'streamline.mission/1'")


def test_missing_schema_and_empty_segments():
    data = copy.deepcopy(ISSUE_EXAMPLE)
    del data["schema"]
    data["segments"] = []
    probs = dict(problems_of(data))
    assert "required field is missing" in probs["schema"]
    assert "at least 1" in probs["segments"]


def test_hover_does_not_travel_and_circle_sweep_is_unambiguous():
    probs = dict(problems_of(with_segment(2, speed=0.3)))
    assert probs["segments[2].speed"].startswith("a hover does not travel")
    probs = dict(problems_of(with_segment(1, arc_deg=90.0)))
    assert probs["segments[1]"] == "give either turns or arc_deg, not both"
    probs = dict(problems_of(with_segment(0, speed=0.0)))
    assert probs["segments[0].speed"].startswith("must be > 0")
    probs = dict(problems_of(with_segment(1, normal=[0, 0, 0])))
    assert probs["segments[1].normal"] == "must be a non-zero vector"


def test_arc_deg_is_an_alternative_to_turns():
    data = with_segment(1, turns=None, arc_deg=180.0)
    del data["segments"][1]["turns"]
    data["segments"] = data["segments"][:2]
    c = mission_from_dict(data).segments[1]
    assert c.sweep_rad == pytest.approx(math.pi)


def test_obstacle_and_geofence_checks():
    data = copy.deepcopy(ISSUE_EXAMPLE)
    data["obstacles"].append({"type": "box", "min": [0, 0, -1], "max": [1, -1, 0]})
    data["geofence"] = {"max_horizontal_m": 1.5, "max_altitude_m": 1.0}
    probs = problems_of(data)
    d = dict(probs)
    assert d["obstacles[1].max"] == "must be greater than min on every axis (e: -1.0 <= 0.0)"
    # every segment flies at 1.2 m altitude > 1.0; the line and the circle go 2 m out.
    assert any(loc == "segments[1]" and "2.00 m from home (max_horizontal_m 1.5)" in msg
               for loc, msg in probs)
    assert any(loc == "segments[0]" and "altitude 1.20 m (max_altitude_m 1.0)" in msg
               for loc, msg in probs)


def test_geofence_polygon():
    data = copy.deepcopy(ISSUE_EXAMPLE)
    data["geofence"] = {"max_horizontal_m": 50, "max_altitude_m": 10,
                        "polygon": [[-3, -3], [3, -3], [3, 1], [-3, 1]]}
    probs = problems_of(data)
    assert ("segments[0]", "leaves the geofence polygon at [0, 1, -1.2]") in probs
    data["geofence"]["polygon"] = [[-3, -3], [3, -3], [3, 3], [-3, 3]]
    mission_from_dict(data)


def test_json_syntax_errors_have_a_location(tmp_path):
    f = tmp_path / "m.json"
    f.write_text('{"schema": "streamline.mission/1",\n "name": "x" "segments": []}')
    with pytest.raises(MissionError) as info:
        load_mission(f)
    assert info.value.problems[0].location == "line 2 column 14"
    assert info.value.source == str(f)
    with pytest.raises(MissionError) as info:
        load_mission(tmp_path / "missing.json")
    assert "cannot read the file" in info.value.problems[0].message


def test_pydantic_model_validation_rejects_gaps_for_api_use():
    # The model only describes; the pydantic type that also runs the whole-mission checks
    # is validation's CheckedMission.
    data = with_segment(1, center=[0.0, 0.5, -1.2])
    with pytest.raises(ValidationError) as info:
        TypeAdapter(CheckedMission).validate_python(data)
    assert "segments[1].start_bearing_deg" in str(info.value)
    schema = Mission.model_json_schema()
    assert "schema" in schema["properties"] and "segments" in schema["required"]


def test_round_trip_and_atomic_save(tmp_path):
    m = mission_from_dict(ISSUE_EXAMPLE)
    f = tmp_path / "out.json"
    f.write_text("old contents")
    save_mission(f, m)
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]  # no temporary file left
    again = load_mission(f)
    assert again == m
    d = mission_to_dict(again)
    assert d["schema"] == "streamline.mission/1"
    assert d["segments"][1]["start_bearing_deg"] == 90
    assert "arc_deg" not in d["segments"][1]
