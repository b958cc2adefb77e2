"""Issue 15: the closed-form fence check (gcs.mission.segment_bounds) agrees with dense
sampling and costs the same for any length; the hard input limits (gcs.mission.input_limits)
refuse oversized or loosely typed missions with a location before any geometry runs."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.mission.geometry import compile_path
from gcs.mission.io import MissionError, mission_from_dict
from gcs.mission.model import Mission
from gcs.mission.segment_bounds import (
    altitude_extremes,
    farthest_horizontal,
    first_outside_polygon,
    inside_polygon,
    piece_of,
)
from gcs.offboard.guidance.guards import CircleFence, SafetyLimits
from gcs.offboard.preflight import check_path

coord = st.floats(-50, 50)
POLY = [(-20.0, -20.0), (25.0, -15.0), (20.0, 22.0), (-5.0, 10.0), (-18.0, 18.0)]


def _circle(center, radius, normal, bearing, turns, direction):
    return Mission.model_validate({"name": "c", "segments": [{
        "type": "circle", "center": center, "radius": radius, "normal": normal,
        "start_bearing_deg": bearing, "turns": turns, "direction": direction}]})


@settings(max_examples=40, deadline=None)
@given(center=st.tuples(coord, coord, st.floats(-30, -1)), radius=st.floats(0.5, 30),
       normal=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, -0.05)),
       bearing=st.floats(0, 360), turns=st.floats(0.05, 3), cw=st.booleans(),
       fence_c=st.tuples(coord, coord))
def test_arc_extremes_match_dense_sampling(center, radius, normal, bearing, turns, cw, fence_c):
    seg = compile_path(_circle(list(center), radius, list(normal), bearing, turns,
                               "cw" if cw else "ccw")).segments[0]
    piece = piece_of(seg)
    s = np.linspace(0.0, seg.length_m, 2001)
    pts = np.array([seg.sample(x)[0] for x in s])
    dense_far = float(np.max(np.hypot(pts[:, 0] - fence_c[0], pts[:, 1] - fence_c[1])))
    far, _ = farthest_horizontal(piece, fence_c)
    (low, _), (high, _) = altitude_extremes(piece)
    tol = radius * (1 - math.cos(seg.length_m / radius / 2000)) + 1e-9  # sampling gap
    assert dense_far - 1e-9 <= far <= dense_far + tol + 1e-6
    assert abs(high - float(np.max(-pts[:, 2]))) <= tol + 1e-6
    assert abs(low - float(np.min(-pts[:, 2]))) <= tol + 1e-6
    out = first_outside_polygon(piece, POLY)
    dense_out = [p for p in pts if not inside_polygon(p[0], p[1], POLY)]
    assert (out is None) == (len(dense_out) == 0) or min(
        abs(_edge_distance(p)) for p in dense_out) < 1e-3


def _edge_distance(p) -> float:
    best = math.inf
    for i in range(len(POLY)):
        a, b = np.array(POLY[i - 1]), np.array(POLY[i])
        t = np.clip(np.dot(p[:2] - a, b - a) / np.dot(b - a, b - a), 0, 1)
        best = min(best, float(np.linalg.norm(p[:2] - (a + t * (b - a)))))
    return best


def test_fence_check_of_a_553_km_line_takes_microseconds_not_seconds():
    """Before: check_path sampled every 0.25 m (2.2 M points, 5.15 s on the event loop)."""
    mission = Mission.model_validate({"name": "far", "segments": [
        {"type": "line", "start": [0, 0, -2], "end": [553_000, 0, -2]}]})
    path = compile_path(mission)
    limits = SafetyLimits(fences=(CircleFence((0.0, 0.0), 100.0, "geofence radius"),))
    t0 = time.perf_counter()
    problems = check_path(path, limits)
    took = time.perf_counter() - t0
    assert problems and "geofence radius by 552900.00 m at (553000.00, 0.00, -2.00)" in problems[0]
    assert took < 0.05, took


def _line(**over):
    m = {"schema": "streamline.mission/1", "name": "x",
         "segments": [{"type": "line", "start": [0, 0, -2], "end": [5, 0, -2]}]}
    m.update(over)
    return m


@pytest.mark.parametrize("data, location", [
    (_line(segments=[{"type": "line", "start": [0, 0, -2], "end": [553_000, 0, -2]}]),
     "segments[0].end[0]"),
    (_line(segments=[{"type": "circle", "center": [0, 0, -2], "radius": 5,
                      "turns": 1e12}]), "segments[0].turns"),
    (_line(segments=[{"type": "line", "start": [0, 0, -2], "end": ["1.0", 0, -2]}]),
     "segments[0].end[0]"),
    (_line(segments=[{"type": "line", "start": [0, 0, -2], "end": [True, 0, -2]}]),
     "segments[0].end[0]"),
    (_line(segments=[{"type": "line", "start": [0, 0, -2], "end": [math.nan, 0, -2]}]),
     "segments[0].end[0]"),
    (_line(name="n" * 10_000), "name"),
    (_line(segments=[{"type": "hover", "position": [0, 0, -2], "duration_s": 1}] * 501),
     "segments"),
    (_line(defaults={"speed": "0.5"}), "defaults.speed"),
    (_line(segments=[{"type": "line", "start": [0, 0, -2], "end": [9000, 0, -2]},
                     {"type": "line", "start": [9000, 0, -2], "end": [-9000, 0, -2]}]),
     "segments"),
])
def test_hard_limits_refuse_with_a_location(data, location):
    t0 = time.perf_counter()
    with pytest.raises(MissionError) as info:
        mission_from_dict(data)
    assert location in [p.location for p in info.value.problems], info.value
    assert time.perf_counter() - t0 < 0.05
