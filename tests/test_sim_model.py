"""JSBSim hexarotor model: XML = spec JSON, inertia = stated mass distribution, physics signs,
motor lag and limits, wind acting through drag, determinism."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from airframe.params import load_vehicle_params
from airframe.spec import DATA_DIR, GRAVITY_M_S2, load_vehicle_spec
from sim_bridge.jsbsim_aircraft import (
    FT_TO_M,
    ModelMismatchError,
    check_model_file,
    model_path,
    render_aircraft_xml,
)
from sim_bridge.jsbsim_model import AXIAL_ZERO_THRUST_M_S, JSBSimHexa

VEHICLES = ("custom_hexa", "typhoon_h480")


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_committed_xml_is_the_rendering_of_the_spec(vehicle):
    spec = load_vehicle_spec(vehicle)
    assert model_path(vehicle).read_text() == render_aircraft_xml(spec)
    check_model_file(spec)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_xml_numbers_equal_the_spec(vehicle):
    spec = load_vehicle_spec(vehicle)
    root = ET.fromstring(model_path(vehicle).read_text())
    mb = root.find("mass_balance")
    assert float(mb.find("emptywt").text) == pytest.approx(spec.mass_kg, rel=1e-8)
    for axis, i in (("ixx", 0), ("iyy", 1), ("izz", 2)):
        assert float(mb.find(axis).text) == pytest.approx(spec.inertia_kg_m2[i][i], rel=1e-8)
    forces = root.findall("external_reactions/force")
    assert [f.get("name") for f in forces] == [f"rotor{i}" for i in range(1, 7)]
    for f, r in zip(forces, spec.rotors, strict=True):
        loc = f.find("location")
        assert loc.get("unit") == "M"
        # structural frame: x aft, y right, z up
        assert -float(loc.find("x").text) == pytest.approx(r.x_m, abs=1e-9)
        assert float(loc.find("y").text) == pytest.approx(r.y_m, abs=1e-9)


def test_a_spec_change_without_regenerating_is_refused(tmp_path):
    spec = load_vehicle_spec("custom_hexa")
    d = tmp_path / "custom_hexa"
    d.mkdir()
    (d / "custom_hexa.xml").write_text(render_aircraft_xml(spec).replace("1.39", "1.40"))
    with pytest.raises(ModelMismatchError, match="regenerate"):
        check_model_file(spec, tmp_path)
    with pytest.raises(ModelMismatchError, match="no JSBSim model"):
        check_model_file(load_vehicle_spec("typhoon_h480"), tmp_path)


def _inertia_from_distribution(raw: dict) -> tuple[float, np.ndarray]:
    arm = raw["arm_m"]
    unit = [(r["x_m"] / arm, r["y_m"] / arm) for r in raw["rotors"]]
    inertia = np.zeros(3)
    mass = 0.0
    for c in raw["mass_distribution"]:
        if c["kind"] == "point_at_rotors":
            for ux, uy in unit:
                x, y = ux * arm, uy * arm
                inertia += c["mass_each_kg"] * np.array([y * y, x * x, x * x + y * y])
                mass += c["mass_each_kg"]
        elif c["kind"] == "rods_to_rotors":
            r1 = c["r_inner_m"]
            mean_r2 = (arm**3 - r1**3) / (3 * (arm - r1))  # <r^2> of a uniform rod
            for ux, uy in unit:
                inertia += c["mass_each_kg"] * mean_r2 * np.array([uy * uy, ux * ux, 1.0])
                mass += c["mass_each_kg"]
        elif c["kind"] == "box":
            a, b, h = c["size_m"]
            m = c["mass_kg"]
            inertia += m / 12 * np.array([b * b + h * h, a * a + h * h, a * a + b * b])
            mass += m
        elif c["kind"] == "rigid":
            inertia += np.array(c["inertia_kg_m2"])
            mass += c["mass_kg"]
        else:
            raise AssertionError(f"unknown component {c['kind']}")
    return mass, inertia


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_inertia_is_the_stated_mass_distribution(vehicle):
    raw = json.loads((DATA_DIR / f"{vehicle}.json").read_text())
    mass, inertia = _inertia_from_distribution(raw)
    assert mass == pytest.approx(raw["mass_kg"], abs=1e-9)
    # rotor positions are stored to 1 micrometre: agreement to 1e-5 relative
    assert inertia == pytest.approx(np.array(raw["inertia_kg_m2"]), rel=1e-5)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_param_file_rotor_geometry_matches_the_spec(vehicle):
    spec = load_vehicle_spec(vehicle)
    ps = load_vehicle_params(vehicle)
    for i, r in enumerate(spec.rotors):
        assert ps.get(f"CA_ROTOR{i}_PX") == pytest.approx(r.x_m, abs=2e-4)
        assert ps.get(f"CA_ROTOR{i}_PY") == pytest.approx(r.y_m, abs=2e-4)
        # PX4: KM > 0 for CCW rotors
        assert math.copysign(1, ps.get(f"CA_ROTOR{i}_KM")) == r.spin


def _hexa(vehicle: str = "custom_hexa") -> tuple[JSBSimHexa, float]:
    spec = load_vehicle_spec(vehicle)
    return JSBSimHexa(spec), spec.mass_kg * GRAVITY_M_S2 / len(spec.rotors)


def test_rests_on_the_ground_then_lifts_with_thrust_above_weight():
    m, hover = _hexa()
    for _ in range(400):
        m.step([0.0] * 6)
    assert m.on_ground()
    assert np.allclose(m.position_ned_m(), 0.0, atol=2e-3)
    for _ in range(400):
        m.step([1.2 * hover] * 6)
    assert not m.on_ground()
    # 0.2 g net upward for about 0.95 s (motor spin-up): roughly 0.8 m, straight up
    n, e, d = m.position_ned_m()
    assert -1.1 < d < -0.6 and abs(n) < 1e-3 and abs(e) < 1e-3


def test_rotor_forces_act_at_their_positions():
    m, hover = _hexa()
    for _ in range(400):
        m.step([1.1 * hover] * 6)
    extra = [0.3, 0, 0, 0, 0, 0]  # motor 1, mid right
    for _ in range(20):
        m.step([1.1 * hover + x for x in extra])
    p, q, r = m.rates_frd()
    assert p < -0.05 and abs(q) < 1e-3  # rolls left
    m2, hover = _hexa()
    for _ in range(400):
        m2.step([1.1 * hover] * 6)
    for _ in range(20):
        m2.step([1.1 * hover + (0.3 if i == 2 else 0.0) for i in range(6)])  # motor 3
    p, q, r = m2.rates_frd()
    assert p > 0.02 and q > 0.03  # front left: rolls right, pitches up


def test_yaw_reaction_of_ccw_rotors_is_positive():
    m, hover = _hexa()
    spec = m.spec
    for _ in range(400):
        m.step([1.1 * hover] * 6)
    for _ in range(100):
        m.step([1.1 * hover + 0.2 * r.spin for r in spec.rotors])
    assert m.rates_frd()[2] > 0.05


def test_motor_lag_time_constants_and_speed_limit():
    m, _ = _hexa()
    spec = m.spec
    w_max = spec.max_rotor_speed_rad_s
    n_up = round(spec.tau_up_s / m.dt_s)
    for _ in range(n_up):
        m.step([1e6] * 6)  # far above the limit: clipped to max speed
    w = m.rotor_speed_rad_s[0]
    assert w == pytest.approx(w_max * (1 - math.exp(-n_up * m.dt_s / spec.tau_up_s)), rel=1e-9)
    for _ in range(399):
        m.step([1e6] * 6)
    # climbing fast now: Gazebo's axial factor 1 - |w_air| / 25 m/s, w_air as of this step
    axial = 1.0 - abs(m.fdm["velocities/w-aero-fps"]) * FT_TO_M / AXIAL_ZERO_THRUST_M_S
    m.step([1e6] * 6)
    assert m.rotor_speed_rad_s[0] == pytest.approx(w_max, rel=1e-6)
    assert m.rotor_thrust_n[0] == pytest.approx(spec.max_thrust_n * axial, rel=1e-6)
    n_down = round(spec.tau_down_s / m.dt_s)
    for _ in range(n_down):
        m.step([0.0] * 6)
    assert m.rotor_speed_rad_s[0] == pytest.approx(
        w_max * math.exp(-n_down * m.dt_s / spec.tau_down_s), rel=1e-9)


def test_wind_pushes_through_drag_on_air_relative_velocity():
    m, hover = _hexa()
    spec = m.spec
    for _ in range(800):
        m.step([1.05 * hover] * 6)
    # level, held up by thrust = weight: only drag acts horizontally
    m.set_wind_ned(3.0, 0.0, 0.0)
    v0 = m.velocity_ned_m_s()[0]
    for _ in range(40):
        m.step([hover * math.cos(0.0)] * 6)
    a = (m.velocity_ned_m_s()[0] - v0) / (40 * m.dt_s)
    drag = spec.drag_coeff_n_per_m_s * 3.0 + spec.quad_drag * 9.0
    assert a == pytest.approx(drag / spec.mass_kg, rel=0.1)
    # the vehicle drifts toward the air velocity, not beyond it
    for _ in range(4000):
        m.step([hover] * 6)
    assert 2.0 < m.velocity_ned_m_s()[0] <= 3.0 + 1e-6


def test_same_commands_give_identical_trajectories():
    a, hover = _hexa()
    b, _ = _hexa()
    for k in range(600):
        cmd = [hover * (1.1 + 0.05 * math.sin(0.01 * k * (i + 1))) for i in range(6)]
        a.step(cmd)
        b.step(cmd)
    assert a.position_ned_m() == b.position_ned_m()
    assert a.euler_rad() == b.euler_rad()
