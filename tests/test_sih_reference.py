"""PX4's SIH equations (sim_bridge.sih_plant) and our airframe flown by the same PX4 cascade.

Issue 14 asks the 3 m/s wind-step hold within 0.5 m, "or the note says with figures why PX4's
own gains cannot, then the limit follows PX4 SITL measured in the same conditions, e.g. from
PX4's own SIH model equations". First the plant is checked against what sih.cpp does
(facts: linear drag, first-order motors, fake ground, rate limit); then the closed loop on it
against the physics it implies; then the reference comparisons (bench.sih_reference_bench
prints the same figures).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from airframe.spec import GRAVITY_M_S2, load_vehicle_spec
from bench.sih_reference_bench import GUST_M_S, fly_gust_circle, fly_wind_step_hold
from contract.frames import tilt_of
from contract.setpoints import PositionSetpoint
from sim_bridge.control.flight_tasks import Takeoff
from sim_bridge.core import SimCore
from sim_bridge.sih_plant import SihPlant, secant_drag_n_per_m_s, sih_plant_factory
from sim_bridge.world import World

HZ = 400.0


def _plant(vehicle: str = "custom_hexa", **kw) -> SihPlant:
    return SihPlant(load_vehicle_spec(vehicle), HZ, **kw)


def test_rotors_off_the_descent_tends_to_sih_linear_drag_terminal_speed():
    # SIH: F = m g - KDV v  ->  v_terminal = m g / KDV (1.39 kg, KDV 1: 13.63 m/s)
    p = _plant(kdv_n_per_m_s=1.0, pos_ned_m=(0.0, 0.0, -5000.0))
    for _ in range(int(60 * HZ)):
        p.step([0.0] * 6)
    m = p.spec.mass_kg
    assert p.velocity_ned_m_s()[2] == pytest.approx(m * GRAVITY_M_S2 / 1.0, rel=1e-6)
    assert not p.on_ground()


def test_a_motor_command_step_moves_u_by_dt_over_tau_per_step():
    # SIH: u += dt / T_TAU (u_sp - u); thrust T_MAX u|u|; a full command from rest
    p = _plant(pos_ned_m=(0.0, 0.0, -10.0))
    spec = p.spec
    p.step([spec.max_thrust_n] * 6)
    u = (1.0 / HZ) / spec.tau_up_s
    assert p.rotor_thrust_n[0] == pytest.approx(spec.max_thrust_n * u * u, rel=1e-12)
    for _ in range(200):
        p.step([0.0] * 6)
    assert p.rotor_thrust_n[0] < 1e-6 * spec.max_thrust_n  # spins down with tau_down


def test_weight_per_rotor_holds_and_horizontal_speed_decays_with_m_over_kdv():
    p = _plant(kdv_n_per_m_s=2.0, pos_ned_m=(0.0, 0.0, -10.0), vel_ned_m_s=(1.0, 0.0, 0.0))
    m = p.spec.mass_kg
    for _ in range(int(10 * HZ)):
        p.step([m * GRAVITY_M_S2 / 6.0] * 6)
    vn, _, vd = p.velocity_ned_m_s()
    assert vn == pytest.approx(math.exp(-10.0 / (m / 2.0)), abs=1e-6)
    assert abs(vd) < 0.01  # only the motors' spin-up from rest, 7 mm/s
    assert p.rotor_thrust_n[0] == pytest.approx(m * GRAVITY_M_S2 / 6.0, rel=1e-9)


def test_the_fake_ground_holds_a_resting_vehicle_and_the_rates_stop_at_6_pi():
    p = _plant()
    for _ in range(int(HZ)):
        p.step([0.0] * 6)
    assert p.on_ground() and abs(p.position_ned_m()[2]) < 1e-3
    q = _plant(pos_ned_m=(0.0, 0.0, -100.0))
    left = [q.spec.max_thrust_n if r.y_m < 0 else 0.0 for r in q.spec.rotors]
    for _ in range(int(3 * HZ)):
        q.step(left)
    roll_rate = q.rates_frd()[0]
    assert roll_rate == pytest.approx(6.0 * math.pi)  # left rotors up: roll right (+p)


@pytest.mark.parametrize("wind_m_s", [3.0, 6.0])
def test_px4_cascade_on_sih_leans_into_steady_wind_by_atan_kdv_v_over_weight(wind_m_s):
    vehicle = "typhoon_h480"
    spec = load_vehicle_spec(vehicle)
    kdv = secant_drag_n_per_m_s(spec, wind_m_s)
    core = SimCore(vehicle, world=World.constant_wind(wind_m_s, 0.0),
                   plant=sih_plant_factory(wind_m_s))
    core.arm()
    core.set_task(Takeoff(alt_m=2.0))
    while not core.task.done:
        core.step(40)
    core.set_task(None)
    core.set_setpoint(PositionSetpoint((0.0, 0.0, -2.0)))
    core.step(int(40 * HZ))
    tilt = math.degrees(tilt_of(tuple(core.truth.q_wxyz)))
    expected = math.degrees(math.atan(kdv * wind_m_s / (spec.mass_kg * GRAVITY_M_S2)))
    assert tilt == pytest.approx(expected, abs=0.2)
    assert np.linalg.norm(core.truth.pos_ned_m - np.array([0.0, 0.0, -2.0])) < 0.05


@pytest.mark.parametrize("vehicle", ["custom_hexa", "typhoon_h480"])
def test_wind_step_hold_follows_px4_sih_with_px4_gains(vehicle):
    """The limit issue 14 allows in place of 0.5 m: PX4's gains on PX4's SIH equations (same
    mass, inertia, rotors, motors; KDV the airframe's drag at 3 m/s) peak at 0.557 m (hexa) and
    0.582 m (Typhoon), so 0.5 m is out of reach of PX4's gains on PX4's own simulator. Our
    airframe's horizontal peak stays within 5 % of that reference (measured 0.555 / 0.598 m:
    -0.3 % and +2.8 %; the rest is the drag law: Gazebo's rotor drag with each rotor's speed
    and the quadratic body drag against SIH's linear one). The Typhoon's vertical 0.16 m is
    the lift of its tilted rotor plane (Gazebo's in-plane rotor drag), which SIH does not
    model: within the 0.3 m the steady-wind altitude checks allow."""
    ours = fly_wind_step_hold(vehicle)
    px4 = fly_wind_step_hold(vehicle, sih_plant_factory(3.0))
    assert px4["peak_m"] > 0.5, "PX4's gains on SIH should miss 0.5 m too"
    assert ours["peak_horizontal_m"] <= 1.05 * px4["peak_horizontal_m"], (ours, px4)
    assert ours["peak_horizontal_m"] >= 0.95 * px4["peak_horizontal_m"], (ours, px4)
    assert ours["peak_vertical_m"] < 0.3
    assert ours["last_5_s_max_m"] < 0.01 and px4["last_5_s_max_m"] < 0.01


def test_gust_circle_on_px4_sih_holds_altitude_and_is_pushed_off_as_our_airframe():
    """The gust scenario (velocity controller) on SIH's equations, KDV the Typhoon's drag at
    the gust's 7 m/s: pushed off and back as on our airframe (6.86 m / 10.4 s against 6.96 m /
    10.8 s, within 5 % and 1 s), and the altitude within 0.5 m of the path (0.06 m): the 0.98 m
    of our airframe (docs/scenarios.md) is the lift of the rotor plane tilted into the gust,
    which SIH does not model and Gazebo's motor model does."""
    ours = fly_gust_circle()
    px4 = fly_gust_circle(sih_plant_factory(GUST_M_S))
    assert px4["collisions"] == 0 and ours["collisions"] == 0
    assert px4["max_altitude_error_m"] < 0.5
    assert ours["max_altitude_error_m"] > 0.5  # the known miss: when it goes, update the docs
    assert px4["max_deviation_m"] == pytest.approx(ours["max_deviation_m"], rel=0.05)
    assert px4["reconverge_s"] == pytest.approx(ours["reconverge_s"], abs=1.0)


def test_trajectory_tracking_hits_the_pillar_on_px4_sih_too():
    """The thesis's claim does not rest on our airframe: on SIH's equations the time-indexed
    reference also cuts across the pillar (our airframe: 27.6 s; SIH: 28.1 s)."""
    px4 = fly_gust_circle(sih_plant_factory(GUST_M_S), "trajectory")
    assert px4["collisions"] >= 1
    assert 20.0 < px4["first_collision_s"] < 32.0  # after the gust starts at 16 s
