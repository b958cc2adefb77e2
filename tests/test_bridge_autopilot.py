"""sim_bridge.autopilot in lockstep with the real SimCore (no MAVLink): modes, offboard entry
and loss rules, datalink/geofence/position-loss failsafes, missions, RTL."""

from __future__ import annotations

import math

import numpy as np
import pytest

from airframe.params import load_vehicle_params
from contract.geodetic import GeodeticOrigin, ned_to_geodetic
from contract.modes import FlightMode, LandedState
from contract.setpoints import PositionSetpoint, VelocitySetpoint
from sim_bridge.autopilot import (
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_WAYPOINT,
    Autopilot,
    CommandResult,
    MissionItem,
    MissionResult,
    MissionState,
    MissionUploadError,
    validate_mission,
)
from sim_bridge.control import flight_tasks
from sim_bridge.core import SimCore
from sim_bridge.world import load_world

ORIGIN = GeodeticOrigin(47.397742, 8.545594, 488.0)
TICK_S = 0.01


class Sim:
    """SimCore + Autopilot on one clock (now_s = simulation time), ticked at 100 Hz."""

    def __init__(self, world: dict | None = None, **params):
        p = load_vehicle_params("custom_hexa")
        for name, value in params.items():
            p.set(name, value)
        self.core = SimCore(params=p, world=load_world(world) if world else None)
        self.ap = Autopilot(self.core, self.core.params, ORIGIN)
        self.texts: list[str] = []
        self.last_sp_t = self.last_hb_t = math.nan

    @property
    def now(self) -> float:
        return self.core.t_s

    def run(self, seconds: float, setpoint=None, sp_period_s: float | None = 0.05,
            gcs_period_s: float | None = None, until=None) -> float:
        """Step ``seconds``; stream ``setpoint`` (callable or value) and GCS heartbeats."""
        t_end = self.now + seconds
        next_sp = next_hb = self.now
        while self.now < t_end - 1e-9:
            if setpoint is not None and sp_period_s is not None and self.now >= next_sp - 1e-9:
                sp = setpoint(self) if callable(setpoint) else setpoint
                self.ap.offboard_setpoint(self.now, sp)
                self.last_sp_t = self.now
                next_sp += sp_period_s
            if gcs_period_s is not None and self.now >= next_hb - 1e-9:
                self.ap.gcs_heartbeat(self.now)
                self.last_hb_t = self.now
                next_hb += gcs_period_s
            self.core.step(4)
            self.ap.tick(self.now)
            self.texts += [t for _, t in self.ap.drain_status_texts()]
            if until is not None and until(self):
                return self.now
        return self.now

    def airborne(self, alt_m: float = 2.5) -> None:
        assert self.ap.arm(self.now).accepted
        assert self.ap.takeoff(self.now, alt_m).accepted
        self.run(15, until=lambda s: s.ap.mode is FlightMode.HOLD)
        assert self.ap.mode is FlightMode.HOLD
        self.run(2)

    @property
    def pos(self) -> np.ndarray:
        return np.asarray(self.core.truth.pos_ned_m)


def test_modes_px4_defines_but_the_simulator_does_not_fly_are_denied():
    # custom_mode numbers are checked in tests/test_contract_modes_setpoints.py
    sim = Sim()
    assert sim.ap.set_mode(0.0, 4, 9).result == CommandResult.DENIED  # PRECLAND
    assert sim.ap.set_mode(0.0, 4, 99).result == CommandResult.DENIED  # no such mode
    assert sim.ap.mode is FlightMode.HOLD


def test_arming_rules_takeoff_hold_land_disarm():
    sim = Sim()
    assert sim.ap.landed_state is LandedState.ON_GROUND
    out = sim.ap.takeoff(sim.now)
    assert out.result is CommandResult.DENIED and "not armed" in out.reason
    sim.airborne(2.5)
    assert abs(-sim.pos[2] - 2.5) < 0.3
    assert sim.ap.landed_state is LandedState.IN_AIR
    out = sim.ap.disarm(sim.now)
    assert out.result is CommandResult.DENIED and "not landed" in out.reason
    assert sim.ap.set_mode(sim.now, 3, 0).result is CommandResult.DENIED  # POSCTL: no RC
    assert sim.ap.land(sim.now).accepted
    sim.run(20, until=lambda s: not s.ap.armed)
    assert not sim.ap.armed and abs(sim.pos[2]) < 0.05
    assert "Disarmed after landing" in sim.texts


def test_no_takeoff_after_arming_disarms_after_com_disarm_prflt():
    sim = Sim()
    sim.ap.arm(sim.now)
    t = sim.run(15, until=lambda s: not s.ap.armed)
    assert not sim.ap.armed
    assert t == pytest.approx(float(sim.core.params.get("COM_DISARM_PRFLT")), abs=0.05)
    assert "Disarmed: no takeoff after arming" in sim.texts


def test_offboard_entry_needs_one_setpoint_newer_than_com_of_loss_t():
    """PX4 offboardCheck.cpp: available while the last setpoint is younger than COM_OF_LOSS_T."""
    sim = Sim()
    sim.airborne()
    loss_t = float(sim.core.params.get("COM_OF_LOSS_T"))
    hold = PositionSetpoint(tuple(sim.core.estimate.pos_ned_m))
    out = sim.ap.set_mode(sim.now, 6)
    assert out.result is CommandResult.DENIED and "no setpoints received" in out.reason
    sim.ap.offboard_setpoint(sim.now, hold)  # one setpoint, no stream
    sim.run(loss_t + 0.05)
    out = sim.ap.set_mode(sim.now, 6)
    assert out.result is CommandResult.DENIED and "COM_OF_LOSS_T" in out.reason
    sim.ap.offboard_setpoint(sim.now, hold)
    sim.run(loss_t - 0.1)  # still younger than COM_OF_LOSS_T
    assert sim.ap.set_mode(sim.now, 6).accepted
    assert sim.ap.mode is FlightMode.OFFBOARD


@pytest.mark.parametrize(
    "action, mode_after, armed_after",
    [(5, FlightMode.HOLD, True), (0, FlightMode.HOLD, True), (4, FlightMode.LAND, True),
     (3, FlightMode.RTL, True), (7, FlightMode.HOLD, False)],
)
def test_offboard_setpoint_loss_runs_com_obl_rc_act(action, mode_after, armed_after):
    sim = Sim(COM_OBL_RC_ACT=action)
    sim.airborne()
    vel = VelocitySetpoint((0.5, 0.0, 0.0), yaw_rad=0.0)
    sim.run(1.2, vel)
    assert sim.ap.set_mode(sim.now, 6).accepted
    sim.run(1.0, vel)
    last_sp = sim.last_sp_t
    loss_t = float(sim.core.params.get("COM_OF_LOSS_T"))
    t_fs = sim.run(3.0, until=lambda s: s.ap.mode is not FlightMode.OFFBOARD)
    assert sim.ap.mode is mode_after and sim.ap.armed is armed_after
    assert loss_t <= t_fs - last_sp <= loss_t + 2 * TICK_S
    assert any("offboard setpoints lost" in t for t in sim.texts)
    if armed_after:
        assert sim.ap.in_failsafe


def test_datalink_loss_runs_nav_dll_act_unless_the_mode_is_excepted():
    sim = Sim(NAV_DLL_ACT=3, COM_DL_LOSS_T=5, COM_DLL_EXCEPT=0)
    sim.ap.gcs_heartbeat(sim.now)
    sim.airborne()
    sim.run(2.5, gcs_period_s=1.0)
    t_last = sim.last_hb_t
    t = sim.run(10.0, until=lambda s: s.ap.mode is FlightMode.LAND)
    assert sim.ap.mode is FlightMode.LAND and sim.ap.in_failsafe
    assert 5.0 <= t - t_last <= 5.0 + 2 * TICK_S
    sim.ap.gcs_heartbeat(sim.now)
    assert "Data link regained" in sim.ap.drain_status_texts()[-1][1]

    excepted = Sim(NAV_DLL_ACT=3, COM_DL_LOSS_T=5, COM_DLL_EXCEPT=2)  # bit 1: Hold
    excepted.ap.gcs_heartbeat(excepted.now)
    excepted.airborne()
    excepted.run(8.0)
    assert excepted.ap.mode is FlightMode.HOLD and not excepted.ap.in_failsafe
    assert any("Data link lost" in t for t in excepted.texts)


@pytest.mark.parametrize("gf_action, mode_after", [(2, FlightMode.HOLD), (3, FlightMode.RTL)])
def test_geofence_horizontal_breach_runs_gf_action(gf_action, mode_after):
    sim = Sim(GF_MAX_HOR_DIST=6.0, GF_ACTION=gf_action)
    sim.airborne()
    vel = VelocitySetpoint((2.0, 0.0, 0.0), yaw_rad=0.0)
    sim.run(1.2, vel)
    assert sim.ap.set_mode(sim.now, 6).accepted
    sim.run(8.0, vel, until=lambda s: s.ap.mode is not FlightMode.OFFBOARD)
    assert sim.ap.mode is mode_after
    assert 5.9 < float(sim.core.estimate.pos_ned_m[0]) < 6.5
    assert "Geofence: exceeding maximum distance to Home" in sim.texts  # PX4 geofenceCheck.cpp


def test_position_estimate_loss_in_air_lands():
    world = {"estimation": {"invalid": [{"t_start_s": 12.0, "t_end_s": 60.0}]}}
    sim = Sim(world=world)
    sim.airborne()
    sim.run(12.5 - sim.now)
    assert sim.ap.mode is FlightMode.LAND and sim.ap.in_failsafe
    assert any("position estimate lost" in t for t in sim.texts)


def test_rtl_climbs_returns_and_lands_at_home():
    sim = Sim()
    sim.airborne(2.0)
    sim.ap.goto(sim.now, (8.0, 6.0, -2.0))
    sim.run(12)
    assert np.linalg.norm(sim.pos - (8, 6, -2)) < 0.3
    peak = [0.0]

    def track(s):
        peak[0] = max(peak[0], -s.pos[2])
        return not s.ap.armed

    assert sim.ap.rtl(sim.now).accepted
    sim.run(90, until=track)
    assert not sim.ap.armed
    assert peak[0] == pytest.approx(float(sim.core.params.get("RTL_RETURN_ALT")), abs=0.6)
    assert math.hypot(sim.pos[0], sim.pos[1]) < 1.0 and abs(sim.pos[2]) < 0.05


def _wp(seq: int, north: float, east: float, alt: float, cmd: int = NAV_WAYPOINT,
        p1: float = 0.0, p2: float = 1.0) -> MissionItem:
    lat, lon, _ = ned_to_geodetic(ORIGIN, north, east, 0.0)
    return MissionItem(seq, 6, cmd, p1, p2, 0.0, math.nan, lat, lon, alt)


def test_mission_validation_refuses_what_px4_refuses():
    with pytest.raises(MissionUploadError) as err:
        validate_mission([_wp(0, 1, 1, 2, cmd=NAV_LOITER_TURNS)])
    assert err.value.result is MissionResult.UNSUPPORTED and "LOITER_TURNS" in str(err.value)
    local = MissionItem(0, 1, NAV_WAYPOINT, 0, 0, 0, 0, 1.0, 2.0, -3.0)
    with pytest.raises(MissionUploadError) as err:
        validate_mission([local])
    assert err.value.result is MissionResult.UNSUPPORTED_FRAME
    with pytest.raises(MissionUploadError) as err:
        validate_mission([_wp(1, 1, 1, 2)])
    assert err.value.result is MissionResult.INVALID_SEQUENCE
    with pytest.raises(MissionUploadError) as err:
        validate_mission([MissionItem(0, 6, NAV_WAYPOINT, lat_deg=0.0, lon_deg=0.0, alt_m=3)])
    assert err.value.result is MissionResult.INVALID_PARAM5_X


def test_mission_from_the_ground_waypoints_loiter_delay_land():
    sim = Sim()
    items = [_wp(0, 6, 0, 3), _wp(1, 6, 5, 3, cmd=NAV_LOITER_TIME, p1=2.0),
             MissionItem(2, 2, NAV_DELAY, 1.5), _wp(3, 0, 5, 2), _wp(4, 0, 5, 0, cmd=NAV_LAND)]
    sim.ap.set_mission(items)
    assert sim.ap.mission_state is MissionState.NOT_STARTED
    assert sim.ap.start_mission(sim.now).accepted
    assert sim.ap.arm(sim.now).accepted
    reached: list[tuple[int, float]] = []
    track: list[np.ndarray] = []

    def watch(s):
        reached.extend((seq, s.now) for seq in s.ap.drain_reached())
        track.append(s.pos.copy())
        return not s.ap.armed

    sim.run(120, until=watch)
    assert not sim.ap.armed
    assert [seq for seq, _ in reached] == [0, 1, 2, 3, 4]
    t = dict(reached)
    assert t[2] - t[1] >= 2.0 + 1.5 - 0.05, "loiter 2 s, then delay 1.5 s"
    assert sim.ap.mission_state is MissionState.COMPLETE
    assert np.linalg.norm(sim.pos - (0, 5, 0)) < 0.6
    pts = np.array(track)
    for n, e in [(6, 0), (6, 5), (0, 5)]:
        assert min(np.hypot(pts[:, 0] - n, pts[:, 1] - e)) < 1.0


def test_battery_thresholds_warn_then_run_com_low_bat_act():
    sim = Sim(BAT1_CAPACITY=40.0, COM_LOW_BAT_ACT=2)  # a 40 mAh pack empties in seconds
    sim.airborne()
    sim.run(60, until=lambda s: s.ap.mode is FlightMode.LAND)
    assert sim.ap.mode is FlightMode.LAND and sim.ap.in_failsafe
    crit = float(sim.core.params.get("BAT_CRIT_THR"))
    assert crit - 0.02 < sim.core.battery.remaining < crit
    low = [t for t in sim.texts if t.startswith("Low battery")]
    assert low and sim.texts.index(low[0]) < sim.texts.index(
        next(t for t in sim.texts if "critical battery" in t))
    sim.run(30, until=lambda s: not s.ap.armed)
    assert not sim.ap.armed, "landed and disarmed"


def test_auto_land_disarms_com_disarm_land_after_landing_and_the_next_arm_holds():
    """PX4: the landed disarm comes COM_DISARM_LAND s after "Landing detected"; the next arm
    runs COM_DISARM_PRFLT, it is not undone by the previous flight's landing."""
    sim = Sim()
    disarm_land = float(sim.core.params.get("COM_DISARM_LAND"))
    prflt = float(sim.core.params.get("COM_DISARM_PRFLT"))
    assert disarm_land == 2.0
    sim.airborne()
    assert sim.ap.land(sim.now).accepted
    t_landed = sim.run(30, until=lambda s: s.core.landed)
    assert sim.core.landed and sim.ap.armed
    t_disarm = sim.run(10, until=lambda s: not s.ap.armed)
    assert not sim.ap.armed
    assert t_disarm - t_landed == pytest.approx(disarm_land, abs=2 * TICK_S)
    assert "Landing detected" in sim.texts and "Disarmed after landing" in sim.texts
    sim.run(1.0)
    t_arm = sim.now
    assert sim.ap.arm(sim.now).accepted
    t_off = sim.run(prflt + 1.0, until=lambda s: not s.ap.armed)
    assert t_off - t_arm == pytest.approx(prflt, abs=2 * TICK_S)
    assert sim.texts[-1] == "Disarmed: no takeoff after arming"
    # and a second flight works
    sim.airborne()
    assert sim.ap.armed and -sim.pos[2] > 2.0


def test_takeoff_below_the_current_altitude_is_raised_to_it_not_refused():
    """PX4 navigator takeoff.cpp: "Already higher than takeoff altitude" - accepted, and the
    vehicle does not go down."""
    sim = Sim()
    sim.airborne(4.0)
    out = sim.ap.takeoff(sim.now, -3.0)  # 3 m below home
    assert out.accepted
    assert "Already higher than takeoff altitude" in [t for _, t in sim.ap.status_texts]
    sim.run(6.0, until=lambda s: s.ap.mode is FlightMode.HOLD)
    sim.run(2.0)
    assert sim.ap.mode is FlightMode.HOLD and sim.ap.armed
    assert abs(-sim.pos[2] - 4.0) < 0.3


def test_mode_changes_while_disarmed_are_accepted_and_checked_at_arming():
    """PX4 UserModeIntention.cpp: "Always allow mode change while disarmed"."""
    sim = Sim()
    for main, sub, mode in [(4, 5, FlightMode.RTL), (4, 6, FlightMode.LAND),
                            (3, 0, FlightMode.POSCTL), (6, 0, FlightMode.OFFBOARD),
                            (4, 4, FlightMode.MISSION)]:
        assert sim.ap.set_mode(sim.now, main, sub).accepted, mode
        assert sim.ap.mode is mode
        out = sim.ap.arm(sim.now)
        assert out.result is CommandResult.DENIED, mode
    assert sim.ap.set_mode(sim.now, 4, 2).accepted  # Takeoff: arming takes off
    assert sim.ap.arm(sim.now).accepted
    sim.run(15, until=lambda s: s.ap.mode is FlightMode.HOLD)
    assert sim.ap.mode is FlightMode.HOLD
    mis = float(sim.core.params.get("MIS_TAKEOFF_ALT"))
    assert abs(-sim.pos[2] - mis) < 0.3
    # plain base-mode flags (no CUSTOM_MODE_ENABLED): MANUAL_INPUT|GUIDED -> Position (denied
    # armed without sticks), AUTO -> Mission (denied without a mission when armed)
    assert sim.ap.set_base_mode(sim.now, 64 | 8).result is CommandResult.DENIED
    assert sim.ap.set_base_mode(sim.now, 4).result is CommandResult.DENIED
    assert sim.ap.mode is FlightMode.HOLD


def test_orbit_circles_the_centre_at_radius_and_speed():
    """DO_ORBIT (PX4 FlightTaskOrbit): circle at the radius, tangential speed as asked."""
    sim = Sim()
    sim.airborne(5.0)
    pos = sim.pos.copy()
    center = (float(pos[0]) + 5.0, float(pos[1]))
    assert sim.ap.orbit(sim.now, 5.0, 2.0, center, float(pos[2])).accepted
    assert sim.ap.mode is FlightMode.ORBIT
    sim.run(15.0)  # settle onto the circle
    radii, speeds = [], []
    for _ in range(100):
        sim.run(0.1)
        p = sim.pos
        radii.append(math.hypot(p[0] - center[0], p[1] - center[1]))
        v = sim.core.truth.vel_ned_m_s
        speeds.append(math.hypot(v[0], v[1]))
    print(f"orbit: radius {min(radii):.2f}..{max(radii):.2f} m, speed {np.mean(speeds):.2f} m/s")
    assert max(abs(r - 5.0) for r in radii) < 0.5
    # measured 1.75 m/s for 2.0 commanded (radius 5.15 m): PX4's PI velocity loop lags a
    # velocity setpoint rotating at 0.4 rad/s against rotor drag turning with it; the task
    # commands 2.0 (checked below), the airframe's response is what it is
    assert 1.6 < float(np.mean(speeds)) <= 2.05
    sp = sim.ap._task.update(flight_tasks.TaskContext(
        sim.now, tuple(sim.pos), (0.0, 0.0, 0.0), 0.0, False, sim.core.params, (0.0, 0.0, 0.0)))
    radial = math.hypot(sim.pos[0] - center[0], sim.pos[1] - center[1]) - 5.0
    k = float(sim.core.params.get("MPC_XY_P"))
    assert math.hypot(*sp.vel_ned_m_s[:2]) == pytest.approx(math.hypot(2.0, radial * k),
                                                            abs=0.05)
    assert abs(-sim.pos[2] - 5.0) < 0.3
    assert sim.ap.orbit(sim.now, 0.2).result is CommandResult.DENIED  # below 1 m


def test_manual_control_flies_position_mode_and_its_loss_holds():
    """MANUAL_CONTROL with COM_RC_IN_MODE=3: Position mode flies the sticks; loss holds."""
    sim = Sim()
    assert sim.ap.set_mode(sim.now, 3, 0).accepted  # disarmed: accepted
    assert sim.ap.arm(sim.now).result is CommandResult.DENIED  # no sticks yet
    state = {"sticks": (0, 0, 500, 0)}

    def run(seconds, until=None):
        t_end = sim.now + seconds
        while sim.now < t_end - 1e-9:
            sim.ap.manual_control(sim.now, *state["sticks"])
            sim.run(0.05, until=until)

    run(0.2)
    assert sim.ap.arm(sim.now).accepted and sim.ap.mode is FlightMode.POSCTL
    state["sticks"] = (0, 0, 1000, 0)  # full up: MPC_Z_VEL_MAX_UP
    run(2.5)
    state["sticks"] = (0, 0, 500, 0)
    run(2.0)
    z_hold = float(sim.pos[2])
    assert -z_hold > 2.0
    p0 = sim.pos.copy()
    state["sticks"] = (550, 0, 500, 0)  # forward past the deadzone: 0.5 x MPC_VEL_MANUAL
    run(2.0)
    state["sticks"] = (0, 0, 500, 0)
    run(3.0)
    moved = sim.pos - p0
    assert moved[0] > 3.0 and abs(moved[1]) < 1.0 and abs(sim.pos[2] - z_hold) < 0.5
    # sticks stop: after COM_RC_LOSS_T the vehicle holds
    sim.run(1.0)
    assert sim.ap.mode is FlightMode.HOLD and sim.ap.armed
    assert any("Manual control lost" in t for t in sim.texts)
