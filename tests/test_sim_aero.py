"""Physical checks of the simulated airframe's aerodynamics (issue 14, point 2).

The model (airframe/data/README.md, sim_bridge/jsbsim_model.py): each rotor adds
-rotor_drag_coeff * |omega_i| * v_air in the rotor plane (Gazebo's motor model), and the body
adds -0.5 rho CdA_i |v_i| v_i per body axis, both on the air-relative velocity. Figures below
are simulated time, so nothing here depends on machine load.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_sim_flight import airborne, sample

from airframe.spec import GRAVITY_M_S2, VehicleSpec, load_vehicle_spec
from contract.frames import tilt_of
from sim_bridge.jsbsim_aircraft import FT_TO_M, N_TO_LBF
from sim_bridge.jsbsim_model import AXIAL_ZERO_THRUST_M_S, JSBSimHexa
from sim_bridge.world import StepWind, World

VEHICLES = ["custom_hexa", "typhoon_h480"]
# Gazebo's typhoon_h480 maps an armed zero command to 100 of 1500 rad/s (zero_position_armed);
# the same fraction of full speed is taken as idle for both airframes
IDLE_SPEED_FRACTION = 100.0 / 1500.0


def drag_body_n(spec: VehicleSpec, v_air_body: np.ndarray, rotor_speed_sum: float) -> np.ndarray:
    """The model's drag force in body FRD [N] for air-relative body velocity [m/s]."""
    q = np.array(spec.body_drag_quad_n_per_m2_s2)
    f = -q * np.abs(v_air_body) * v_air_body
    f[:2] -= spec.rotor_drag_coeff * rotor_speed_sum * v_air_body[:2]
    return f


def steady_tilt_in_wind_rad(spec: VehicleSpec, wind_m_s: float) -> float:
    """Pitch at which thrust, drag and weight balance for a vehicle at rest in a horizontal
    wind along body x (equal rotor speeds, thrust reduced by the axial air speed as Gazebo
    does); bisection on the horizontal force balance."""
    n = len(spec.rotors)
    ct = spec.thrust_coeff_n_s2
    w_world = np.array([wind_m_s, 0.0, 0.0])  # air velocity NED; vehicle at rest

    def residual(theta: float) -> float:
        c, s = math.cos(theta), math.sin(theta)
        r = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # body -> NED, pitch theta
        v_air_b = r.T @ (-w_world)
        axial = max(0.0, 1.0 - abs(v_air_b[2]) / AXIAL_ZERO_THRUST_M_S)
        thrust = spec.mass_kg * GRAVITY_M_S2 / c
        for _ in range(50):  # vertical balance, thrust depends on the rotor speed
            speed_sum = n * math.sqrt(thrust / n / (ct * axial))
            f_w = r @ (drag_body_n(spec, v_air_b, speed_sum) + np.array([0.0, 0.0, -thrust]))
            thrust += (f_w[2] + spec.mass_kg * GRAVITY_M_S2) / c
        speed_sum = n * math.sqrt(thrust / n / (ct * axial))
        f_w = r @ (drag_body_n(spec, v_air_b, speed_sum) + np.array([0.0, 0.0, -thrust]))
        return f_w[0]

    lo, hi = 0.0, 1.4  # nose up: thrust leans south, against the air moving north
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if residual(lo) * residual(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return abs(0.5 * (lo + hi))


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_hover_thrust_carries_the_mass(vehicle):
    core = airborne(vehicle, alt_m=2.0)
    thrusts = []
    for _ in range(400):
        core.step(5)
        thrusts.append(float(core.rotor_thrusts_n.sum()))
    weight = core.spec.mass_kg * GRAVITY_M_S2
    assert np.mean(thrusts) == pytest.approx(weight, rel=0.005)
    assert core.truth.pos_ned_m[2] == pytest.approx(-2.0, abs=0.05)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_in_plane_drag_follows_the_rotor_speed(vehicle):
    """Airborne and level in a 3 m/s wind, rotors at hover speed and at idle: JSBSim's body-x
    aerodynamic force is the model's (rotor part proportional to sum |omega|)."""
    spec = load_vehicle_spec(vehicle)
    hover_n = spec.mass_kg * GRAVITY_M_S2 / len(spec.rotors)
    pushes = {}
    for label, speed in (("hover", spec.hover_rotor_speed_rad_s),
                         ("idle", IDLE_SPEED_FRACTION * spec.max_rotor_speed_rad_s)):
        m = JSBSimHexa(spec)
        for _ in range(int(1.5 / m.dt_s)):  # climb off the gear
            m.step([1.3 * hover_n] * len(spec.rotors))
        cmd = [spec.thrust_coeff_n_s2 * speed * speed] * len(spec.rotors)
        for _ in range(int(0.4 / m.dt_s)):  # the motors settle (time constants <= 30 ms)
            m.step(cmd)
        assert m.rotor_speed_rad_s[0] == pytest.approx(speed, rel=1e-3)
        m.set_wind_ned(3.0, 0.0, 0.0)
        for _ in range(4):
            m.step(cmd)
        u_air = m.fdm["velocities/u-aero-fps"] * FT_TO_M
        assert u_air == pytest.approx(-3.0, abs=0.05)
        pushes[label] = m.fdm["forces/fbx-aero-lbs"] / N_TO_LBF
        expected = drag_body_n(spec, np.array([u_air, 0.0, 0.0]), len(spec.rotors) * speed)[0]
        assert pushes[label] == pytest.approx(expected, rel=1e-3), label
    # hover: the rotor term dominates (Gazebo's coefficient); idle: a fraction of it
    assert pushes["idle"] < 0.5 * pushes["hover"]


RAMP_STEPS = 100


def _steady_wind_hold(vehicle: str, wind_m_s: float) -> dict[str, np.ndarray]:
    """Position hold at 2 m; a horizontal wind from the south (air moving north) builds up
    from 8 s to 18 s (a ramp of 0.1 s steps) and then stays; 40 s sampled from 8 s on."""
    ramp = tuple((8.0 + 0.1 * k, (wind_m_s * k / RAMP_STEPS, 0.0, 0.0))
                 for k in range(1, RAMP_STEPS + 1))
    world = World(wind=(StepWind(ramp),))
    core = airborne(vehicle, world, alt_m=2.0)
    while core.t_s < 8.0:
        core.step(4)
    s = sample(core, 40.0)
    s["t"] = s["t"] - 8.0
    return s


# (vehicle, wind): every case the airframe can hold within PX4's MPC_TILTMAX_AIR (45 deg)
HOLDABLE = [("custom_hexa", 3.0), ("custom_hexa", 6.0), ("custom_hexa", 9.0),
            ("typhoon_h480", 3.0), ("typhoon_h480", 6.0)]


@pytest.mark.parametrize(("vehicle", "wind_m_s"), HOLDABLE)
def test_steady_wind_hold_keeps_altitude_and_leans_as_drag_over_weight(vehicle, wind_m_s):
    s = _steady_wind_hold(vehicle, wind_m_s)
    alt_err = np.abs(-s["pos"][:, 2] - 2.0)
    assert alt_err.max() < 0.3, f"altitude off by {alt_err.max():.3f} m"
    steady = s["t"] > 30.0
    assert np.abs(s["vel"][steady]).max() < 0.02, "not steady by 30 s"
    tilt = np.degrees(np.mean([tilt_of(tuple(q)) for q in s["q"][steady]]))
    expected = math.degrees(steady_tilt_in_wind_rad(load_vehicle_spec(vehicle), wind_m_s))
    assert expected < 45.0
    assert tilt == pytest.approx(expected, abs=1.0)


def test_typhoon_cannot_hold_9_m_s_within_the_tilt_limit():
    """Gazebo's Typhoon rotor drag (3.17 N/(m/s) at hover) needs 54.5 deg of tilt to stand in
    a 9 m/s wind, more than MPC_TILTMAX_AIR = 45 deg: PX4 tilts to the limit and is blown
    downwind (measured: 70 m in 40 s), altitude kept within 0.3 m (vertical thrust first)."""
    spec = load_vehicle_spec("typhoon_h480")
    assert math.degrees(steady_tilt_in_wind_rad(spec, 9.0)) == pytest.approx(54.5, abs=0.1)
    s = _steady_wind_hold("typhoon_h480", 9.0)
    late = s["t"] > 30.0
    tilt = np.degrees([tilt_of(tuple(q)) for q in s["q"][late]])
    assert tilt.mean() == pytest.approx(45.0, abs=0.5)
    assert s["vel"][late, 0].min() > 1.0, "drifting downwind"
    assert np.abs(-s["pos"][:, 2] - 2.0).max() < 0.3


def _idle_fall(spec: VehicleSpec, wind_n_m_s: float = 0.0) -> tuple[JSBSimHexa, list]:
    """Climb at full thrust for 8 s, then every rotor at idle: (model, [(t, vd, alt)])."""
    m = JSBSimHexa(spec)
    n = len(spec.rotors)
    for _ in range(int(8.0 / m.dt_s)):
        m.step([spec.max_thrust_n] * n)
    m.set_wind_ned(wind_n_m_s, 0.0, 0.0)
    idle = spec.thrust_coeff_n_s2 * (IDLE_SPEED_FRACTION * spec.max_rotor_speed_rad_s) ** 2
    rows = []
    while m.position_ned_m()[2] < -5.0 and m.t_s < 120.0:
        m.step([idle] * n)
        rows.append((m.t_s, m.velocity_ned_m_s()[2], -m.position_ned_m()[2]))
    return m, rows


# terminal descent speed at idle, level, from the model's vertical CdA (README):
# typhoon_h480 18.0 m/s, custom_hexa 25.2 m/s (idle thrust falls with the descent speed)
TERMINAL_M_S = {"typhoon_h480": 18.0, "custom_hexa": 25.2}


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_terminal_descent_at_idle_is_set_by_the_vertical_drag_area(vehicle):
    spec = load_vehicle_spec(vehicle)
    _, rows = _idle_fall(spec)
    vd = np.array([r[1] for r in rows])
    idle_thrust = len(spec.rotors) * spec.thrust_coeff_n_s2 * (
        IDLE_SPEED_FRACTION * spec.max_rotor_speed_rad_s) ** 2
    model = 20.0
    for _ in range(50):  # idle thrust falls with the descent speed (Gazebo's axial factor)
        lift = idle_thrust * max(0.0, 1.0 - model / AXIAL_ZERO_THRUST_M_S)
        model = math.sqrt((spec.mass_kg * GRAVITY_M_S2 - lift)
                          / spec.body_drag_quad_n_per_m2_s2[2])
    assert vd.max() == pytest.approx(model, rel=0.02)
    assert model == pytest.approx(TERMINAL_M_S[vehicle], abs=0.05)
    assert 10.0 < vd.max() < 30.0  # a falling bluff body of this size and mass


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_nothing_holds_the_vehicle_up_at_idle_in_a_strong_wind(vehicle):
    """At idle in a 9 m/s wind the vehicle starts falling at nearly g: the in-plane rotor
    drag has fallen with the rotor speed, so drag cannot carry it."""
    spec = load_vehicle_spec(vehicle)
    _, rows = _idle_fall(spec, wind_n_m_s=9.0)
    # from the apex (vd crosses 0) 0.5 s on
    i0 = next(i for i, r in enumerate(rows) if r[1] > 0.0)
    t0, v0, _ = rows[i0]
    i1 = next(i for i, r in enumerate(rows) if r[0] >= t0 + 0.5)
    acc = (rows[i1][1] - v0) / (rows[i1][0] - t0)
    assert acc > 0.9 * GRAVITY_M_S2
