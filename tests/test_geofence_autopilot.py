"""The autopilot with an uploaded geofence and rally points, in lockstep with the real SimCore
(no MAVLink; simulated time, so nothing here depends on the machine's load).

PX4 release/1.17 (sim_bridge/autopilot/fence_rally.py cites the files): a breach of an
inclusion polygon runs GF_ACTION (the hexa keeps PX4's default 2, Hold: the vehicle brakes and
holds just past the fence); arming outside the fence and a reposition to outside it are
refused; a mission with a waypoint outside is not valid; Return flies to the closest rally
point and lands there.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from airframe.params import load_vehicle_params
from contract.geodetic import GeodeticOrigin, ned_to_geodetic
from contract.modes import FlightMode
from contract.setpoints import VelocitySetpoint
from sim_bridge.autopilot import NAV_WAYPOINT, Autopilot, MissionItem
from sim_bridge.autopilot.geofence import (
    FENCE_CIRCLE_EXCLUSION,
    FENCE_POLYGON_INCLUSION,
    HOME_INVALID_TEXT,
)
from sim_bridge.core import SimCore
from sim_bridge.mavlink.telemetry import GEOFENCE_BIT, TelemetryBuilder

ORIGIN = GeodeticOrigin(47.397742, 8.545594, 488.0)
FENCE_N = 15.0
"""The inclusion square spans +-FENCE_N [m] around home (inside the hexa's GF_MAX_HOR_DIST 30)."""
OUTSIDE_TEXT = "Geofence: approaching or outside geofence"


class Sim:
    """SimCore + Autopilot on one clock (now_s = simulation time), ticked at 100 Hz."""

    def __init__(self, **params):
        p = load_vehicle_params("custom_hexa")
        for name, value in params.items():
            p.set(name, value)
        self.core = SimCore(params=p)
        self.ap = Autopilot(self.core, self.core.params, ORIGIN)
        self.texts: list[str] = []

    @property
    def now(self) -> float:
        return self.core.t_s

    @property
    def pos(self) -> np.ndarray:
        return np.asarray(self.core.truth.pos_ned_m, dtype=float)

    def run(self, seconds: float, setpoint=None, until=None) -> float:
        t_end, next_sp = self.now + seconds, self.now
        while self.now < t_end - 1e-9:
            if setpoint is not None and self.now >= next_sp - 1e-9:
                self.ap.offboard_setpoint(self.now, setpoint)
                next_sp += 0.05
            self.core.step(4)
            self.ap.tick(self.now)
            self.texts += [t for _, t in self.ap.drain_status_texts()]
            if until is not None and until(self):
                break
        return self.now

    def airborne(self, alt_m: float = 2.5) -> None:
        assert self.ap.arm(self.now).accepted
        assert self.ap.takeoff(self.now, alt_m).accepted
        self.run(15, until=lambda s: s.ap.mode is FlightMode.HOLD)
        self.run(2)

    def fly_north(self, speed_m_s: float = 2.0, seconds: float = 15.0) -> None:
        """Offboard velocity north until the mode changes (or ``seconds``)."""
        vel = VelocitySetpoint((speed_m_s, 0.0, 0.0), yaw_rad=0.0)
        self.run(0.5, vel)
        assert self.ap.set_mode(self.now, 6).accepted  # OFFBOARD
        self.run(seconds, vel, until=lambda s: s.ap.mode is not FlightMode.OFFBOARD)


def _ll(north: float, east: float) -> tuple[float, float]:
    lat, lon, _ = ned_to_geodetic(ORIGIN, north, east, 0.0)
    return lat, lon


def square_fence(half_m: float = FENCE_N) -> list[MissionItem]:
    corners = [(-half_m, -half_m), (-half_m, half_m), (half_m, half_m), (half_m, -half_m)]
    return [MissionItem(seq=i, frame=6, command=FENCE_POLYGON_INCLUSION, param1=4,
                        lat_deg=_ll(n, e)[0], lon_deg=_ll(n, e)[1])
            for i, (n, e) in enumerate(corners)]


def rally(north: float, east: float, alt_m: float = 0.0, seq: int = 0) -> MissionItem:
    lat, lon = _ll(north, east)
    return MissionItem(seq=seq, frame=6, command=5100, lat_deg=lat, lon_deg=lon, alt_m=alt_m)


def waypoint(seq: int, north: float, east: float, alt_m: float) -> MissionItem:
    lat, lon = _ll(north, east)
    return MissionItem(seq=seq, frame=6, command=NAV_WAYPOINT, lat_deg=lat, lon_deg=lon,
                       alt_m=alt_m)


def test_leaving_the_inclusion_polygon_holds_just_past_the_fence():
    sim = Sim()
    assert int(sim.core.params.get("GF_ACTION")) == 2  # PX4's default, Hold
    sim.ap.set_geofence(square_fence())
    assert len(sim.ap.geofence_areas) == 1
    sim.airborne()
    sim.fly_north()
    assert sim.ap.mode is FlightMode.HOLD and sim.ap.in_failsafe and sim.ap.armed
    assert sim.ap.geofence_breached
    # detected within one 200 ms check at 2 m/s past the fence
    assert FENCE_N < sim.pos[0] < FENCE_N + 0.5
    sim.run(8.0)
    print(f"holds at north {sim.pos[0]:.2f} m (fence at {FENCE_N} m)")
    assert FENCE_N < sim.pos[0] < FENCE_N + 1.0 and abs(sim.pos[1]) < 0.3
    assert sim.ap.mode is FlightMode.HOLD
    assert OUTSIDE_TEXT in sim.texts and "Failsafe activated" in sim.texts
    # the user escapes by a mode change: Return goes home and lands, no second failsafe
    assert sim.ap.rtl(sim.now).accepted
    sim.run(60.0, until=lambda s: not s.ap.armed)
    assert not sim.ap.armed and math.hypot(*sim.pos[:2]) < 1.0
    assert sim.texts.count(OUTSIDE_TEXT) == 1


@pytest.mark.parametrize("gf_action, mode_after", [
    (1, FlightMode.OFFBOARD), (3, FlightMode.RTL), (5, FlightMode.LAND)])
def test_gf_action_selects_the_reaction(gf_action, mode_after):
    sim = Sim(GF_ACTION=gf_action)
    sim.ap.set_geofence(square_fence())
    sim.airborne()
    sim.fly_north(seconds=11.0)
    assert sim.ap.mode is mode_after
    assert OUTSIDE_TEXT in sim.texts
    assert ("Failsafe activated" in sim.texts) is (gf_action != 1)
    if gf_action == 1:
        assert sim.pos[0] > FENCE_N + 3.0  # a warning does not stop the vehicle


def test_landed_outside_the_fence_arming_is_refused():
    sim = Sim(GF_ACTION=5)
    sim.ap.set_geofence(square_fence())
    sim.airborne()
    sim.fly_north()
    assert sim.ap.mode is FlightMode.LAND
    sim.run(30.0, until=lambda s: not s.ap.armed)
    assert not sim.ap.armed and sim.pos[0] > FENCE_N
    out = sim.ap.arm(sim.now)
    assert not out.accepted and OUTSIDE_TEXT in out.reason
    # disarmed and outside: SYS_STATUS shows the geofence component unhealthy
    sim.run(0.5)
    builder = TelemetryBuilder(sim.core, sim.ap, ORIGIN, 1, [], deque())
    st = builder.build("SYS_STATUS")
    assert st.onboard_control_sensors_present & GEOFENCE_BIT
    assert not st.onboard_control_sensors_health & GEOFENCE_BIT
    sim.ap.set_geofence([])  # the fence cleared: healthy again
    sim.run(0.5)
    assert builder.build("SYS_STATUS").onboard_control_sensors_health & GEOFENCE_BIT
    assert sim.ap.arm(sim.now).accepted


def test_exclusion_circle_on_the_path_is_a_breach():
    sim = Sim()
    lat, lon = _ll(8.0, 0.0)
    sim.ap.set_geofence([MissionItem(seq=0, frame=6, command=FENCE_CIRCLE_EXCLUSION,
                                     param1=3.0, lat_deg=lat, lon_deg=lon)])
    sim.airborne()
    sim.fly_north()
    assert sim.ap.mode is FlightMode.HOLD
    assert 5.0 < sim.pos[0] < 5.5  # the circle's edge is at 5 m north


def test_reposition_outside_the_fence_is_ignored():
    sim = Sim()
    sim.ap.set_geofence(square_fence())
    sim.airborne()
    here = sim.pos.copy()
    assert sim.ap.goto(sim.now, (FENCE_N + 10.0, 0.0, -2.5)).accepted
    sim.run(6.0)
    assert "Reposition is outside geofence" in sim.texts
    assert sim.ap.mode is FlightMode.HOLD and np.linalg.norm(sim.pos - here) < 0.3
    assert sim.ap.goto(sim.now, (FENCE_N - 5.0, 0.0, -2.5)).accepted  # inside: flown
    sim.run(15.0)
    assert abs(sim.pos[0] - (FENCE_N - 5.0)) < 0.5


def test_fence_without_home_is_discarded():
    sim = Sim()
    far = [MissionItem(seq=i, frame=6, command=FENCE_POLYGON_INCLUSION, param1=4,
                       lat_deg=_ll(n, e)[0], lon_deg=_ll(n, e)[1])
           for i, (n, e) in enumerate([(50, 50), (50, 60), (60, 60), (60, 50)])]
    sim.ap.set_geofence(far)
    assert sim.ap.geofence_areas == [] and HOME_INVALID_TEXT in sim.texts + [
        t for _, t in sim.ap.drain_status_texts()]


def test_fence_uploaded_in_flight_must_contain_the_vehicle():
    sim = Sim()
    sim.airborne()
    assert sim.ap.goto(sim.now, (10.0, 0.0, -2.5)).accepted
    sim.run(10.0)
    sim.ap.set_geofence(square_fence(5.0))  # home inside, the vehicle (10 m north) outside
    texts = [t for _, t in sim.ap.drain_status_texts()]
    assert "Geofence invalid, doesn't contain current vehicle position" in texts
    assert sim.ap.geofence_areas == []
    sim.run(2.0)
    assert sim.ap.mode is FlightMode.HOLD and not sim.ap.in_failsafe


def test_mission_outside_the_fence_is_not_valid_until_the_fence_allows_it():
    sim = Sim()
    sim.ap.set_geofence(square_fence())
    sim.ap.set_mission([waypoint(0, 5.0, 0.0, 3.0), waypoint(1, 25.0, 0.0, 3.0)])
    texts = [t for _, t in sim.ap.drain_status_texts()]
    assert not sim.ap.mission_valid and "Geofence violation for waypoint 2" in texts
    out = sim.ap.start_mission(sim.now)
    assert not out.accepted and "Geofence violation for waypoint 2" in out.reason
    sim.ap.set_geofence(square_fence(28.0))
    assert sim.ap.mission_valid and sim.ap.start_mission(sim.now).accepted


def test_return_lands_at_the_closest_rally_point():
    sim = Sim()
    target = (20.0, 10.0)
    sim.ap.set_rally_points([rally(*target)])
    sim.airborne(3.0)
    assert sim.ap.goto(sim.now, (20.0, 0.0, -3.0)).accepted
    sim.run(20.0)
    assert sim.ap.rtl(sim.now).accepted
    sim.run(60.0, until=lambda s: not s.ap.armed)
    miss = math.hypot(sim.pos[0] - target[0], sim.pos[1] - target[1])
    print(f"landed {miss:.2f} m from the rally point, {math.hypot(*sim.pos[:2]):.1f} m from home")
    assert not sim.ap.armed and miss < 1.0
    assert any(t.startswith("RTL: start return at") for t in sim.texts)
    assert "RTL: land at destination" in sim.texts
    # home is closer than the rally point from near home: Return goes home
    sim2 = Sim()
    sim2.ap.set_rally_points([rally(*target)])
    sim2.airborne(3.0)
    assert sim2.ap.rtl(sim2.now).accepted
    sim2.run(60.0, until=lambda s: not s.ap.armed)
    assert math.hypot(*sim2.pos[:2]) < 1.0
