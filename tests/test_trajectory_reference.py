"""The trajectory-tracking baseline reference: moves along the path in time, regardless of
the vehicle; consistent position / velocity / acceleration; hovers and ramps."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gcs.mission import compile_path, load_mission, mission_from_dict
from gcs.offboard.controllers.timed_reference import TimedReference

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
MIXED = compile_path(load_mission(EXAMPLES / "line-hover-circle-hover-line.json"))


def test_without_ramps_the_reference_moves_at_the_segment_speed():
    path = compile_path(load_mission(EXAMPLES / "fig52-line.json"))
    ref = TimedReference(path, ramp_time_s=0.0, start_time_s=10.0)
    assert ref.duration_s == pytest.approx(50.0)
    r = ref.at(10.0 + 15.0)
    assert r.pos_ned_m == pytest.approx([3.0, 0.0, -1.2])  # thesis Fig. 5.2: 3 m at 15 s
    assert r.vel_ned_m_s == pytest.approx([0.2, 0.0, 0.0]) and not r.complete
    before = ref.at(0.0)
    assert before.pos_ned_m == pytest.approx([0.0, 0.0, -1.2]) and not before.complete
    after = ref.at(61.0)
    assert after.complete and after.pos_ned_m == pytest.approx([10.0, 0.0, -1.2])
    assert np.all(after.vel_ned_m_s == 0.0)


def test_timeline_of_hovers_and_ramps():
    ref = TimedReference(MIXED, ramp_time_s=2.0)
    starts = ref.segment_start_times()
    # line 4 m at 0.2 m/s + 1 s lost to the start ramp; hovers 3 s; circle 4 pi m.
    assert starts == pytest.approx([0.0, 21.0, 24.0, 24.0 + 1.0 + 4 * math.pi / 0.2,
                                    27.0 + 1.0 + 4 * math.pi / 0.2])
    last = math.dist((4, 0, -1.2), (0, -3, -2.0)) / 0.3
    assert ref.duration_s == pytest.approx(starts[-1] + 1.0 + last)
    for t in np.linspace(21.05, 23.95, 7):
        r = ref.at(t)
        assert r.segment_index == 1 and np.all(r.vel_ned_m_s == 0.0)
        assert r.pos_ned_m == pytest.approx([4.0, 0.0, -1.2])
    assert [ref.at(s + 0.01).segment_index for s in starts] == [0, 1, 2, 3, 4]


def test_velocity_and_acceleration_are_the_derivatives_of_position():
    ref = TimedReference(MIXED, ramp_time_s=2.0)
    h = 1e-4
    boundaries = ref.segment_start_times()
    for t in np.linspace(0.3, ref.duration_s - 0.3, 157):
        if min(abs(t - b) for b in boundaries) < 0.01:
            continue
        r = ref.at(t)
        dp = (ref.at(t + h).pos_ned_m - ref.at(t - h).pos_ned_m) / (2 * h)
        dv = (ref.at(t + h).vel_ned_m_s - ref.at(t - h).vel_ned_m_s) / (2 * h)
        assert np.allclose(r.vel_ned_m_s, dp, atol=1e-6), t
        assert np.allclose(r.acc_ned_m_s2, dv, atol=1e-5), t


def test_ramp_is_c1_and_circle_acceleration_is_centripetal():
    ref = TimedReference(MIXED, ramp_time_s=2.0)
    speeds = [np.linalg.norm(ref.at(t).vel_ned_m_s) for t in (0.0, 0.5, 1.0, 2.0, 3.0)]
    assert speeds == pytest.approx([0.0, 0.2 * 0.15625, 0.1, 0.2, 0.2])
    r = ref.at(50.0)  # on the circle at full speed
    assert r.segment_index == 2
    assert np.linalg.norm(r.acc_ned_m_s2) == pytest.approx(0.2 ** 2 / 2.0)
    assert np.dot(r.acc_ned_m_s2, r.vel_ned_m_s) == pytest.approx(0.0, abs=1e-12)


def test_one_speed_for_all_segments_and_bad_arguments():
    ref = TimedReference(MIXED, speed_m_s=0.5, ramp_time_s=0.0)
    r = ref.at(1.0)
    assert np.linalg.norm(r.vel_ned_m_s) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="speed_m_s"):
        TimedReference(MIXED, speed_m_s=0.0)
    with pytest.raises(ValueError, match="ramp_time_s"):
        TimedReference(MIXED, ramp_time_s=-1.0)


def test_segments_shorter_than_the_ramp():
    m = mission_from_dict({"schema": "streamline.mission/1", "name": "short", "segments": [
        {"type": "line", "start": [0, 0, -1], "end": [0.05, 0, -1]},
        {"type": "line", "start": [0.05, 0, -1], "end": [0.05, 1, -1]}]})
    ref = TimedReference(compile_path(m), ramp_time_s=2.0)
    starts = ref.segment_start_times()
    # 0.05 m at the start of the ramp: E(t) = T (u^3 - u^4 / 2) = 0.25 s of full speed.
    u = starts[1] / 2.0
    assert 2.0 * (u ** 3 - u ** 4 / 2) == pytest.approx(0.25, abs=1e-9)
    assert ref.at(starts[1] + 1e-6).segment_index == 1
    assert ref.duration_s == pytest.approx(1.05 / 0.2 + 1.0)
