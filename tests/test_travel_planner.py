"""The coefficient planner, pure: stop distance, along-path clearance on lines and arcs (a
wall beside the path never blocks, a box on it does), false echoes, dropouts, hysteresis,
the blocked policy and the operator's overrides; and the wrapper scaling only eta_trav
(the field's convergence term is untouched, bit for bit when nothing is in the way)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.mission.geometry import compile_path
from gcs.mission.model import Mission
from gcs.mission.sequencer import Sequencer
from gcs.offboard.guidance.path_clearance import PathClearance
from gcs.offboard.guidance.planned_sequencer import PlannedSequencer
from gcs.offboard.guidance.range_scan import (
    RangeScan,
    scan_from_distance_sensor,
    scan_from_obstacle_distance,
)
from gcs.offboard.guidance.travel_planner import (
    PlannerConfig,
    Reading,
    TravelPlanner,
    admissible_speed,
    stop_distance_m,
)

LINE = {"schema": "streamline.mission/1", "name": "line",
        "defaults": {"speed": 1.0, "convergence_speed": 0.5, "k_f": 4.0},
        "segments": [{"type": "line", "start": [0, 0, -1.2], "end": [20, 0, -1.2]}]}
ARC = {"schema": "streamline.mission/1", "name": "arc",
       "defaults": {"speed": 1.0, "convergence_speed": 0.5, "k_f": 4.0},
       "segments": [{"type": "circle", "center": [0, 0, -1.2], "radius": 5.0,
                     "start_bearing_deg": 0.0, "arc_deg": 180.0, "direction": "cw"}]}


def _path(doc):
    return compile_path(Mission.model_validate(doc))


def test_admissible_speed_stops_exactly_keep_short():
    a, lat, keep = 1.0, 0.35, 0.5
    for v in (0.2, 0.5, 1.0, 2.0):
        c = keep + stop_distance_m(v, a, lat)
        assert admissible_speed(c, keep, a, lat) == pytest.approx(v, rel=1e-12)
    assert admissible_speed(0.4, keep, a, lat) == 0.0
    assert admissible_speed(math.inf, keep, a, lat) == math.inf


def test_wall_beside_a_line_never_blocks_a_box_on_it_does():
    clear = PathClearance(_path(LINE))
    wall = [(n, 1.5) for n in np.arange(0.0, 10.0, 0.2)]  # 1.5 m east of the path
    assert clear.clearance_m(wall, 2.0, 1.0, 8.0, 0.6) == math.inf
    box_face = [(7.0, e) for e in np.arange(-0.5, 0.51, 0.1)]  # on the path at 7 m
    c = clear.clearance_m(box_face, 2.0, 1.0, 8.0, 0.6)
    assert c == pytest.approx(5.0 - 0.6, abs=0.06)  # where the corridor meets its face
    assert clear.clearance_m(box_face, 2.0, -1.0, 8.0, 0.6) == math.inf  # behind when reversing
    assert clear.clearance_m(box_face, 8.0, 1.0, 8.0, 0.6) == math.inf  # passed


def test_arc_clearance_follows_the_curve():
    clear = PathClearance(_path(ARC))
    # a box on the arc a quarter turn ahead (at (0, 5) on the circle)
    on_arc = [(0.0, 5.0)]
    c = clear.clearance_m(on_arc, 0.0, 1.0, 12.0, 0.5)
    assert c == pytest.approx(5.0 * math.pi / 2 - 0.5, abs=0.08)
    # 3 m straight ahead along the start tangent (east) but 0.83 m outside the curve: a
    # straight-line projection would stop for it, the arc does not
    outside = [(5.0, 3.0)]
    assert clear.clearance_m(outside, 0.0, 1.0, 12.0, 0.5) == math.inf
    # the circle's centre (a pillar inside the turn) never blocks
    assert clear.clearance_m([(0.0, 0.0)], 0.0, 1.0, 12.0, 0.5) == math.inf


def _step(p, t, clearance, speed=1.0, eta=1.0, source="scanner"):
    readings = [] if clearance is None else [Reading(source, t, clearance)]
    return p.update(t, readings, speed, eta)


def test_a_one_frame_false_echo_does_not_slow_the_vehicle():
    p = TravelPlanner(PlannerConfig())
    caps = []
    for k in range(30):
        t = k * 0.1
        out = _step(p, t, 0.8 if k == 10 else math.inf)
        caps.append(out.cap_m_s)
        assert out.state == "clear"
    assert min(caps) == math.inf
    # the same return in two frames in a row is an obstacle
    p2 = TravelPlanner(PlannerConfig())
    for k in range(3):
        out = _step(p2, k * 0.1, 0.5 if k >= 1 else math.inf, speed=0.5)
    assert out.state == "blocked" and out.cap_m_s == 0.0


def test_dropout_slows_to_the_safe_speed_and_recovers():
    cfg = PlannerConfig(dropout_speed_m_s=0.3, response_s=0.0)
    p = TravelPlanner(cfg)
    for k in range(10):
        out = _step(p, k * 0.1, math.inf)
    assert out.state == "clear"
    for k in range(10, 30):  # no frames for 2 s
        out = _step(p, k * 0.1, None)
    assert out.state == "dropout" and out.cap_m_s == pytest.approx(0.3)
    assert "dropout" in out.message
    # and never more than what the last known clearance allows
    p2 = TravelPlanner(cfg)
    _step(p2, 0.0, 0.9, speed=0.0)
    _step(p2, 0.1, 0.9, speed=0.0)
    for k in range(2, 12):  # 0.3 m flown blind since: 0.6 m left, 0.1 m beyond keep_m
        out = _step(p2, k * 0.1, None, speed=0.3)
    assert out.state == "dropout"
    assert out.cap_m_s == pytest.approx(admissible_speed(0.6, 0.5, 1.0, 0.45), abs=1e-6)


def test_blocked_waits_with_hysteresis_then_resumes_gently():
    cfg = PlannerConfig(resume_after_s=1.0, resume_margin_m=0.5)
    p = TravelPlanner(cfg)
    t = 0.0
    for _ in range(5):
        out = _step(p, t, 0.5, speed=0.0)
        t += 0.1
    assert out.state == "waiting" and out.cap_m_s == 0.0
    for _ in range(20):
        out = _step(p, t, 0.8, speed=0.0)  # free 0.3 m < margin: still blocked
        t += 0.1
    assert out.state == "waiting"
    assert out.message.startswith("blocked: obstacle 0.8 m ahead, waiting 2 s")
    st = out.status()
    assert st["state"] == "waiting" and st["clearance_m"] == 0.8 and st["waiting_s"] > 2.0
    for _ in range(9):
        out = _step(p, t, math.inf, speed=0.0)
        t += 0.1
    assert out.state == "waiting"  # gone for less than resume_after_s
    caps = []
    for _ in range(20):
        out = _step(p, t, math.inf, speed=0.0)
        caps.append(out.cap_m_s)
        t += 0.1
    assert out.state == "clear"
    assert all(b - a <= 0.5 * 0.1 + 1e-9 for a, b in zip(caps, caps[1:], strict=False))


def test_timeout_reverses_then_lands_and_overrides():
    cfg = PlannerConfig(wait_timeout_s=3.0, on_timeout="reverse", after_reverse="land")
    p = TravelPlanner(cfg)
    t = 0.0
    out = None
    while t < 5.0:
        out = _step(p, t, 0.5, speed=0.0)
        t += 0.1
    assert out.state == "reversing" and out.reverse
    out = _step(p, t, math.inf, speed=0.3)
    assert out.cap_m_s <= cfg.reverse_speed_m_s
    p.arrived(t)
    out = _step(p, t + 0.1, math.inf, speed=0.0)
    assert out.state == "stopped" and out.requested_action == "land"
    # the operator: resume at own risk creeps past, land stops
    q = TravelPlanner(PlannerConfig())
    for k in range(5):
        _step(q, k * 0.1, 0.5, speed=0.0)
    q.override("resume")
    out = _step(q, 0.6, 0.5, speed=0.0)
    assert out.state == "override" and out.cap_m_s > 0.0
    q.override("land")
    out = _step(q, 0.7, 0.5, speed=0.0)
    assert out.requested_action == "land"
    with pytest.raises(ValueError):
        q.override("fly")


def test_mavlink_decoding_matches_px4_semantics():
    fields = {"distances": [350] + [1001] * 17 + [150] + [65535] * 53, "increment": 5,
              "increment_f": 5.0, "angle_offset": 0.0, "min_distance": 20,
              "max_distance": 1000, "frame": 12}
    sc = scan_from_obstacle_distance(fields, 1.0, math.pi / 2, (0.0, 0.0, -1.0))
    assert len(sc.distances_m) == 19  # UINT16_MAX bins dropped
    assert sc.distances_m[0] == 3.5 and math.isinf(sc.distances_m[1])
    assert sc.bearings_rad[0] == pytest.approx(math.pi / 2)  # body frame turned by yaw
    (h,) = [h for h in sc.hits_ne_m() if abs(h[0]) < 1.0]
    assert h == pytest.approx((0.0, 3.5))
    north = scan_from_obstacle_distance({**fields, "frame": 0}, 1.0, math.pi / 2, (0, 0, -1))
    assert north.bearings_rad[0] == 0.0  # MAV_FRAME_GLOBAL: north-aligned
    ds = {"current_distance": 420, "min_distance": 20, "max_distance": 1200,
          "orientation": 0, "signal_quality": 100, "id": 0}
    r = scan_from_distance_sensor(ds, 0.0, 0.0, (0, 0, -1))
    assert r.distances_m == (4.2,)
    assert scan_from_distance_sensor({**ds, "current_distance": 1201}, 0, 0, (0, 0, 0)
                                     ).distances_m == (math.inf,)
    assert scan_from_distance_sensor({**ds, "current_distance": 10}, 0, 0, (0, 0, 0)
                                     ).distances_m == ()
    assert scan_from_distance_sensor({**ds, "orientation": 25}, 0, 0, (0, 0, 0)) is None


def test_warning_field_slows_for_a_return_beside_the_path_ahead():
    path = _path(LINE)
    cfg = PlannerConfig(warn_half_width_m=1.3, warn_speed_m_s=0.5)
    scans: list[RangeScan] = []
    planned = PlannedSequencer(Sequencer(path), path, TravelPlanner(cfg),
                               lambda: [scans.pop()] if scans else [])
    pos = np.array([5.0, 0.0, -1.2])
    person = (math.atan2(-1.0, 2.0),), (math.hypot(2.0, 1.0),)  # 2 m ahead, 1 m to the west
    for k in range(50, 90):  # past the sequencer's 2 s start ramp
        scans.append(RangeScan("scanner", k * 0.1, *person, 0.2, 10.0, tuple(pos)))
        out = planned.step(pos, k * 0.1)
    assert planned.output.state == "slowing" and planned.output.cap_m_s <= 0.5
    assert abs(out.eta_trav) <= 0.5


def test_wrapper_scales_only_eta_trav_and_is_exact_when_clear():
    path = _path(LINE)
    wall = RangeScan("scanner", 0.0, (math.pi / 2,), (1.5,), 0.2, 10.0, (0.0, 0.0, -1.2))
    plain = Sequencer(path)
    scans: list[RangeScan] = []
    planned = PlannedSequencer(Sequencer(path), path, TravelPlanner(PlannerConfig()),
                               lambda: [scans.pop()] if scans else [])
    rng = np.random.default_rng(1)
    for k in range(300):
        t = k * 0.02
        pos = np.array([0.02 * k, 0.3 * math.sin(0.05 * k), -1.2 + 0.1 * rng.standard_normal()])
        # the wall stands 1.5 m east of the path, the vehicle weaves across the path
        scans.append(RangeScan(wall.source, t, wall.bearings_rad, (1.5 - pos[1],),
                               0.2, 10.0, tuple(pos)))
        a, b = plain.step(pos, t), planned.step(pos, t)
        assert np.array_equal(a.vel_ned_m_s, b.vel_ned_m_s)  # bit for bit: a wall beside
        assert a.eta_trav == b.eta_trav
    # a box ahead: the traversal part shrinks, the convergence part stays
    box = RangeScan("scanner", 6.0, (0.0,), (1.2,), 0.2, 10.0, (6.0, 0.3, -1.2))
    scans[:] = [box]
    planned.step(np.array([6.0, 0.3, -1.2]), 6.0)
    scans[:] = [RangeScan("scanner", 6.02, (0.0,), (1.2,), 0.2, 10.0, (6.0, 0.3, -1.2))]
    pos = np.array([6.0, 0.3, -1.2])
    a, b = plain.step(pos, 6.02), planned.step(pos, 6.02)
    assert abs(b.eta_trav) < abs(a.eta_trav)
    t_hat = np.asarray(a.tangent)
    conv_a = np.asarray(a.vel_ned_m_s) - np.dot(a.vel_ned_m_s, t_hat) * t_hat
    conv_b = np.asarray(b.vel_ned_m_s) - np.dot(b.vel_ned_m_s, t_hat) * t_hat
    assert np.allclose(conv_a, conv_b, atol=1e-12)
    assert planned.status()["state"] in ("slowing", "blocked")


def test_trajectory_baseline_gets_the_same_rule_and_reverses():
    from types import SimpleNamespace

    from gcs.offboard.controllers.timed_reference import TimedReference
    from gcs.offboard.guidance.planned_sequencer import PlannedTrajectoryController

    doc = {**LINE, "segments": [
        {"type": "line", "start": [0, 0, -1.2], "end": [4, 0, -1.2]},
        {"type": "hover", "position": [4, 0, -1.2], "duration_s": 1.0},
        {"type": "line", "start": [4, 0, -1.2], "end": [20, 0, -1.2]}]}
    path = _path(doc)
    cfg = PlannerConfig(wait_timeout_s=2.0, on_timeout="reverse", response_s=0.0)
    box_n = 9.0
    state = {"pos": (0.0, 0.0, -1.2), "t": 0.0}

    def source():
        p = state["pos"]
        return [RangeScan("scanner", state["t"], (0.0,), (box_n - p[0],), 0.2, 10.0, p)]

    ctrl = PlannedTrajectoryController(TimedReference(path), 1.0, path, TravelPlanner(cfg),
                                       source)
    ctrl.start(0.0, None)
    taus, states = [], []
    for k in range(1, 1500):
        t = k * 0.02
        ref_pos = tuple(ctrl.reference.at(ctrl.tau_s).pos_ned_m)
        state["pos"], state["t"] = ref_pos, t  # a perfect tracker
        snap = SimpleNamespace(pos_ned_m=ref_pos)
        ctrl.control(t, snap, None, np.zeros(3), 0.0)
        taus.append(ctrl.tau_s)
        states.append(ctrl.core.planner.state)
    north = [ctrl.reference.at(x).pos_ned_m[0] for x in taus]
    # stopped keep_m short of where the corridor meets the box, to within 0.1 m (two path
    # samples: measured 0.098 m with this perfect tracker)
    assert max(north) < box_n - 0.6 - 0.5 + 0.15
    assert "waiting" in states and "reversing" in states and states[-1] == "stopped"
    assert abs(north[-1] - 4.0) < 0.1  # back at the hover point
    assert ctrl.core.planner.events[-1][1] == "stopped"
