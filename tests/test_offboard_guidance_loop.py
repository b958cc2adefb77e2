"""The pure guidance decision core, without any I/O.

The loop is real (with the real Sequencer and mission model); the "vehicle" is a kinematic
integrator that follows each setpoint exactly (velocity) or with a 1/s position loop, so the
tests see the loop's decisions, not a flight dynamics model.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from contract.frames import wrap_pi
from contract.modes import FlightMode
from contract.setpoints import PositionSetpoint, VelocitySetpoint
from contract.telemetry import VehicleSnapshot
from gcs.mission.model import Hover, Line, Mission
from gcs.mission.sequencer import Sequencer, SequencerConfig
from gcs.offboard.guidance.guards import CircleFence, SafetyLimits
from gcs.offboard.guidance.guidance_loop import (
    Action,
    ControlKind,
    GuidanceConfig,
    GuidanceLoop,
    Phase,
    Transit,
    VelocityController,
    YawPolicy,
    estimate_jumped,
    rate_limited_yaw,
)

DT = 0.02
LIMITS = SafetyLimits(max_speed_m_s=2.0, alt_floor_m=0.3, alt_ceiling_m=20.0, margin_m=0.2)


def line_mission(speed: float = 0.5, hover_s: float | None = None) -> Mission:
    segs: list = [Line(start=(0.0, 0.0, -2.0), end=(4.0, 0.0, -2.0), speed=speed)]
    if hover_s is not None:
        segs.append(Hover(position=(4.0, 0.0, -2.0), duration_s=hover_s))
        segs.append(Line(start=(4.0, 0.0, -2.0), end=(4.0, 3.0, -2.0), speed=speed))
    return Mission(name="test line", segments=segs)


class Plant:
    """A point that does what it is told: velocity exactly, position through a 1/s loop."""

    def __init__(self, pos, t0: float = 0.0, yaw: float = 0.0):
        self.pos = np.array(pos, dtype=float)
        self.vel = np.zeros(3)
        self.t = t0
        self.yaw = yaw
        self.samples = 0
        self.mode = FlightMode.OFFBOARD
        self.mode_t: float | None = t0
        self.armed = True
        self.reset_counter: int | None = None
        self.pos_t: float | None = t0

    def apply(self, sp, dt: float) -> None:
        if isinstance(sp, VelocitySetpoint):
            self.vel = np.array(sp.vel_ned_m_s)
        elif isinstance(sp, PositionSetpoint):
            ff = np.array(sp.vel_ned_m_s) if sp.vel_ned_m_s is not None else np.zeros(3)
            self.vel = ff + 1.0 * (np.array(sp.pos_ned_m) - self.pos)
        if sp is not None and getattr(sp, "yaw_rad", None) is not None:
            self.yaw = sp.yaw_rad
        self.pos = self.pos + self.vel * dt
        self.t += dt
        self.samples += 1
        self.pos_t = self.t

    def snap(self) -> VehicleSnapshot:
        return VehicleSnapshot(
            t_s=self.t,
            connected=True,
            pos_ned_m=tuple(self.pos),
            vel_ned_m_s=tuple(self.vel),
            pos_t_s=self.pos_t,
            position_samples=self.samples,
            yaw_rad=self.yaw,
            armed=self.armed,
            flight_mode=self.mode,
            mode_t_s=self.mode_t,
            reset_counter=self.reset_counter,
        )


def make_loop(mission: Mission, limits: SafetyLimits = LIMITS, **cfg) -> GuidanceLoop:
    seq = Sequencer(mission, SequencerConfig(ramp_time_s=0.5))
    return GuidanceLoop(
        seq, VelocityController(), limits, GuidanceConfig(finish_hover_s=1.0, **cfg)
    )


def fly(loop: GuidanceLoop, plant: Plant, seconds: float, hook=None):
    """Tick at 50 Hz for `seconds` (or until an action); returns the decisions."""
    out = []
    for _ in range(int(round(seconds / DT))):
        d = loop.tick(plant.t, plant.snap())
        out.append(d)
        if hook is not None:
            hook(plant, d)
        if d.action != Action.CONTINUE:
            break
        plant.apply(d.setpoint, DT)
    return out


def test_line_is_followed_to_the_end_then_hover_then_land():
    plant = Plant((0.0, 0.3, -2.0))
    loop = make_loop(line_mission(speed=0.5))
    loop.start(plant.t, plant.snap())
    ds = fly(loop, plant, 30.0)
    last = ds[-1]
    assert last.action == Action.LAND and last.reason == "mission complete"
    follow = [d for d in ds if d.phase == Phase.FOLLOW and d.guidance is not None]
    # converged onto the line: cross-track shrinks from 0.3 m to under 2 cm
    assert follow[0].guidance.distance_m == pytest.approx(0.3, abs=0.01)
    assert max(d.guidance.distance_m for d in follow[len(follow) // 2 :]) < 0.02
    assert np.linalg.norm(plant.pos - [4.0, 0.0, -2.0]) < 0.05
    # travelled at the segment speed in the middle of the line
    mid = [d for d in follow if 1.5 < d.guidance.x_star[0] < 2.5]
    assert np.mean([d.setpoint.vel_ned_m_s[0] for d in mid]) == pytest.approx(0.5, abs=0.02)
    finish = [d for d in ds if d.phase == Phase.FINISH]
    assert len(finish) == pytest.approx(1.0 / DT, abs=2)  # finish_hover_s = 1 s
    assert all(isinstance(d.setpoint, VelocitySetpoint) for d in ds[:-1])


def test_transit_flies_a_position_reference_to_the_start_then_follows():
    plant = Plant((-3.0, 0.0, -2.0))
    loop = make_loop(line_mission())
    transit = Transit(plant.pos, np.array([0.0, 0.0, -2.0]), 1.0, plant.t, 0.0)
    loop.start(plant.t, plant.snap(), transit)
    ds = fly(loop, plant, 10.0)
    tr = [d for d in ds if d.phase == Phase.TRANSIT]
    assert tr and all(isinstance(d.setpoint, PositionSetpoint) for d in tr)
    # the reference moves at the transit speed (1 m/s) in the first second
    assert tr[25].setpoint.pos_ned_m[0] == pytest.approx(-3.0 + 25 * DT, abs=1e-6)
    first_follow = next(d for d in ds if d.phase == Phase.FOLLOW)
    assert np.linalg.norm(np.array(first_follow.guidance.x_star) - [0.0, 0.0, -2.0]) < 0.16
    kinds = [e.kind for d in ds for e in d.events]
    assert kinds.index("transit") < kinds.index("on-path") < kinds.index("start")


def test_mode_taken_away_stops_streaming_and_never_fights():
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission())
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 1.0)
    plant.mode, plant.mode_t = FlightMode.POSCTL, plant.t
    d = loop.tick(plant.t, plant.snap())
    assert d.action == Action.STOP_STREAMING and d.setpoint is None
    assert "POSCTL" in d.reason and "not fighting" in d.reason
    # and it stays done: no more setpoints, whatever happens next
    plant.mode = FlightMode.OFFBOARD
    assert loop.tick(plant.t + DT, plant.snap()).setpoint is None


def test_a_mode_report_older_than_the_start_does_not_stop_the_loop():
    plant = Plant((0.0, 0.0, -2.0))
    plant.mode, plant.mode_t = FlightMode.HOLD, plant.t - 0.5  # heartbeat from before offboard
    loop = make_loop(line_mission())
    loop.start(plant.t, plant.snap())
    d = loop.tick(plant.t, plant.snap())
    assert d.action == Action.CONTINUE and d.setpoint is not None


def test_disarm_in_flight_stops_streaming():
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission())
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 0.2)
    plant.armed = False
    d = loop.tick(plant.t, plant.snap())
    assert d.action == Action.STOP_STREAMING and "disarmed" in d.reason


def test_stale_position_brakes_then_holds():
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission())
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 2.0)
    t_last = plant.pos_t
    decisions = []
    for k in range(1, 80):  # position stops arriving; the clock goes on
        now = t_last + k * DT
        snap = replace(plant.snap(), t_s=now)
        decisions.append((now - t_last, loop.tick(now, snap)))
        if decisions[-1][1].action != Action.CONTINUE:
            break
    ok = [d for age, d in decisions if age <= 0.5]
    brake = [d for age, d in decisions if 0.5 < age <= 1.0]
    assert all(d.stale == "ok" and d.setpoint.vel_ned_m_s[0] > 0.1 for d in ok)
    assert brake and all(
        d.stale == "brake" and d.setpoint.vel_ned_m_s == (0.0, 0.0, 0.0) for d in brake
    )
    age, final = decisions[-1]
    assert final.action == Action.HOLD and 1.0 < age <= 1.0 + DT + 1e-9
    assert "no position estimate" in final.reason


def test_estimator_reset_counter_triggers_reacquire():
    plant = Plant((0.0, 0.0, -2.0))
    plant.reset_counter = 3
    loop = make_loop(line_mission())
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 1.0)
    assert loop.state.resets == 0
    plant.reset_counter = 4
    d = loop.tick(plant.t, plant.snap())
    assert loop.state.resets == 1
    assert [e.kind for e in d.events] == ["estimate-reset"]
    assert "3 -> 4" in d.events[0].detail
    assert any(e.kind == "reacquire" for e in loop.sequencer.events)


def test_estimate_jump_beyond_flyable_distance_triggers_reacquire_and_flying_on():
    mission = line_mission(hover_s=2.0)
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(mission)
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 2.0)
    assert loop.state.resets == 0  # normal flight at 0.5 m/s is not a jump
    plant.pos = np.array([4.0, 2.0, -2.0])  # the estimate now says: on the last line
    plant.samples += 1
    d = loop.tick(plant.t, plant.snap())
    assert loop.state.resets == 1 and "jumped" in d.events[0].detail
    assert d.guidance.segment_index == 2  # re-acquired the nearest segment
    ds = fly(loop, plant, 20.0)
    assert ds[-1].action == Action.LAND  # and flew on from the new estimate to the end
    assert np.linalg.norm(plant.pos - [4.0, 3.0, -2.0]) < 0.05


def test_estimate_jumped_bound():
    jumped, moved, bound = estimate_jumped(
        np.zeros(3), np.array([1.0, 0, 0]), np.array([0.02, 0, 0]), 0.02, 0.3, 10.0
    )
    assert not jumped and moved == pytest.approx(0.02)
    assert bound == pytest.approx((1.0 + 0.2) * 0.02 + 0.3)
    assert estimate_jumped(np.zeros(3), np.zeros(3), np.array([0.4, 0, 0]), 0.02, 0.3, 10.0)[0]


def test_guards_clamp_every_setpoint():
    limits = replace(LIMITS, max_speed_m_s=0.3)
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission(speed=0.5), limits=limits)
    loop.start(plant.t, plant.snap())
    ds = fly(loop, plant, 4.0)
    clamped = [d for d in ds if "speed" in d.guards]
    assert clamped
    assert max(np.linalg.norm(d.setpoint.vel_ned_m_s) for d in ds) <= 0.3 + 1e-9
    assert any(e.kind == "guard" for d in ds for e in d.events)
    raw_max = max(np.linalg.norm(d.raw_setpoint.vel_ned_m_s) for d in clamped)
    assert raw_max > 0.45  # the field asked for more than the limit


def test_geofence_barrier_stops_the_vehicle_at_the_fence():
    fence = CircleFence((0.0, 0.0), 2.5, "small fence")
    limits = replace(LIMITS, fences=(fence,), margin_m=0.3)
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission(speed=0.5), limits=limits)
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 20.0)
    assert plant.pos[0] < 2.5 and plant.pos[0] > 2.0  # stopped inside, at the margin


def test_pause_holds_on_the_path_and_resume_continues():
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission(speed=0.5))
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 3.0)
    loop.pause(ramp_s=0.5)
    fly(loop, plant, 1.0)
    held_at = plant.pos.copy()
    ds = fly(loop, plant, 5.0)
    assert np.linalg.norm(plant.pos - held_at) < 0.01
    assert all(d.guidance.eta_trav == pytest.approx(0.0, abs=1e-9) for d in ds)
    assert loop.state.paused
    loop.resume(ramp_s=0.5)
    fly(loop, plant, 2.0)
    assert plant.pos[0] > held_at[0] + 0.5


def test_reverse_flies_back_along_the_path():
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission(speed=0.5))
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 4.0)
    x_turn = plant.pos[0]
    loop.reverse(ramp_s=0.5)
    ds = fly(loop, plant, 3.0)
    assert plant.pos[0] < x_turn - 0.8
    assert ds[-1].setpoint.vel_ned_m_s[0] == pytest.approx(-0.5, abs=0.02)
    assert max(abs(d.guidance.d_vec[1]) for d in ds) < 0.01  # still on the line


def test_set_speed_and_its_validation():
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission(speed=0.5))
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 2.0)
    loop.set_speed(0.2, ramp_s=0.0)
    ds = fly(loop, plant, 1.0)
    assert ds[-1].setpoint.vel_ned_m_s[0] == pytest.approx(0.2, abs=0.01)
    with pytest.raises(ValueError, match="exceeds the speed limit"):
        loop.set_speed(5.0)
    with pytest.raises(ValueError, match="finite"):
        loop.set_speed(math.nan)
    with pytest.raises(ValueError, match="ramp_s"):
        loop.set_speed(0.1, ramp_s=-1.0)


@pytest.mark.parametrize(
    "kind,action",
    [
        (ControlKind.HOLD, Action.HOLD),
        (ControlKind.LAND, Action.LAND),
        (ControlKind.RTL, Action.RTL),
    ],
)
def test_abort_controls_end_the_loop(kind, action):
    plant = Plant((0.0, 0.0, -2.0))
    loop = make_loop(line_mission())
    loop.start(plant.t, plant.snap())
    fly(loop, plant, 0.5)
    loop.abort(kind)
    d = loop.tick(plant.t, plant.snap())
    assert d.action == action and d.setpoint is None and "operator" in d.reason
    with pytest.raises(ValueError):
        loop.abort(ControlKind.PAUSE)


def test_speed_schedule_applies_at_its_time():
    plant = Plant((0.0, 0.0, -2.0))
    seq = Sequencer(line_mission(speed=0.5), SequencerConfig(ramp_time_s=0.0))
    loop = GuidanceLoop(
        seq,
        VelocityController(),
        LIMITS,
        GuidanceConfig(),
        speed_schedule=[(2.0, -0.2, 0.0), (4.0, None, 0.0)],
    )
    loop.start(plant.t, plant.snap())
    ds = fly(loop, plant, 5.0)
    t0 = ds[0].t_s
    v_at = {round(d.t_s - t0, 2): d.setpoint.vel_ned_m_s[0] for d in ds}
    assert v_at[1.9] == pytest.approx(0.5, abs=0.02)
    assert v_at[3.0] == pytest.approx(-0.2, abs=0.02)
    assert v_at[4.5] == pytest.approx(0.5, abs=0.02)


def test_yaw_policies():
    mission = line_mission(hover_s=0.5)
    # hold: heading at start whatever the path does
    plant = Plant((0.0, 0.0, -2.0), yaw=0.3)
    loop = make_loop(mission)
    loop.start(plant.t, plant.snap())
    ds = fly(loop, plant, 20.0)
    assert {d.yaw_rad for d in ds if d.yaw_rad is not None} == {0.3}
    # along the path: north on the first line, then east, turning at <= 60 deg/s
    plant = Plant((0.0, 0.0, -2.0), yaw=0.0)
    loop = make_loop(mission, yaw_policy=YawPolicy.ALONG_PATH)
    loop.start(plant.t, plant.snap())
    ds = fly(loop, plant, 20.0)
    yaws = [d.yaw_rad for d in ds if d.yaw_rad is not None]
    assert yaws[0] == pytest.approx(0.0)
    assert yaws[-1] == pytest.approx(math.pi / 2, abs=1e-6)
    steps = np.abs(np.diff(yaws))
    assert steps.max() <= math.radians(60.0) * DT + 1e-9


def test_yaw_helpers():
    assert wrap_pi(3 * math.pi) == pytest.approx(-math.pi)
    # the short way round across +-pi
    assert rate_limited_yaw(3.0, -3.0, 0.1) == pytest.approx(wrap_pi(3.1))
    assert rate_limited_yaw(0.0, 0.05, 0.1) == pytest.approx(0.05)


def test_tick_before_start_is_an_error_and_config_is_checked():
    loop = make_loop(line_mission())
    with pytest.raises(RuntimeError, match="before start"):
        loop.tick(0.0, Plant((0, 0, -2)).snap())
    with pytest.raises(ValueError, match="stale_after_s"):
        GuidanceConfig(stale_after_s=1.0, hold_after_s=0.5)
    with pytest.raises(ValueError, match="finish_action"):
        GuidanceConfig(finish_action="crash")
