"""Hexa mixer: allocation from geometry (thesis eq. 3.3/3.4), PX4 normalisation, desaturation."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from airframe.spec import load_vehicle_spec
from sim_bridge.control.mixer import HexaMixer, allocation_matrix, effectiveness_matrix

VEHICLES = ("custom_hexa", "typhoon_h480")


@pytest.fixture(params=VEHICLES)
def mixer(request) -> HexaMixer:
    return HexaMixer.from_spec(load_vehicle_spec(request.param))


def test_allocation_times_effectiveness_is_identity(mixer):
    assert np.allclose(mixer.gamma @ mixer.pinv, np.eye(4), atol=1e-12)


def test_effectiveness_signs_follow_rotor_geometry():
    spec = load_vehicle_spec("custom_hexa")
    g = effectiveness_matrix(spec.rotors, spec.km_m)
    l = spec.arm_m
    # motor 1 (mid right) pushing up rolls left: negative roll moment; motor 2 the opposite
    assert g[1, 0] == pytest.approx(-l) and g[1, 1] == pytest.approx(l)
    # motor 3 (front left) pitches nose up (+) and rolls right (+)
    assert g[2, 2] == pytest.approx(l * math.sqrt(3) / 2, rel=1e-5)
    assert g[1, 2] == pytest.approx(l / 2, rel=1e-5)
    # CCW rotors (2, 4, 5) give +yaw in FRD, CW (1, 3, 6) -yaw
    assert [math.copysign(1, v) for v in g[3]] == [-1, 1, -1, 1, 1, -1]


def test_pseudo_inverse_has_the_magnitudes_of_thesis_eq_3_4():
    spec = load_vehicle_spec("custom_hexa")
    l, km = spec.arm_m, spec.km_m
    p = allocation_matrix(effectiveness_matrix(spec.rotors, km))
    # eq. 3.4 (thrust form): 1/6, 1/(3l) or 1/(6l), sqrt(3)/(6l), 1/(6 km)
    assert np.allclose(p[:, 0], 1 / 6)
    assert np.allclose(np.abs(p[:, 1]), [1 / (3 * l)] * 2 + [1 / (6 * l)] * 4)
    assert np.allclose(np.abs(p[:, 2]), [0, 0] + [math.sqrt(3) / (6 * l)] * 4, atol=1e-12)
    assert np.allclose(np.abs(p[:, 3]), 1 / (6 * km))


def test_unsaturated_physical_demand_is_reproduced_exactly(mixer):
    f = 0.5 * mixer.thrust_scale_n
    demand = (f, 0.2, -0.3, 0.05)
    res = mixer.mix_physical(*demand)
    assert res.rp_scale == 1.0 and res.yaw_scale == 1.0
    assert np.allclose(mixer.wrench(res.thrusts_n), demand, atol=1e-9)


def test_normalisation_matches_px4_rules(mixer):
    # unit roll or pitch: the larger RMS allocation norm over the rotors acting on the axis
    # is sqrt(n_nonzero/2); unit yaw: the largest rotor command is 1; unit collective: all 1
    sr, sp, sy = mixer.torque_scale_nm
    u_roll = np.array(mixer.mix_normalized(1e-3, 0, 0, 0.5).thrusts_n) / mixer.max_thrust_n
    u_pitch = np.array(mixer.mix_normalized(0, 1e-3, 0, 0.5).thrusts_n) / mixer.max_thrust_n
    u_yaw = np.array(mixer.mix_normalized(0, 0, 1e-3, 0.5).thrusts_n) / mixer.max_thrust_n
    r = (u_roll - 0.5) / 1e-3
    p = (u_pitch - 0.5) / 1e-3
    y = (u_yaw - 0.5) / 1e-3
    rms = max(math.sqrt(np.sum(r**2) / (np.count_nonzero(np.abs(r) > 1e-6) / 2)),
              math.sqrt(np.sum(p**2) / (np.count_nonzero(np.abs(p) > 1e-6) / 2)))
    assert rms == pytest.approx(1.0, rel=1e-6)
    assert np.max(y) == pytest.approx(1.0, rel=1e-6)
    assert np.allclose(mixer.mix_normalized(0, 0, 0, 1.0).thrusts_n, mixer.max_thrust_n)
    # physical moment of a unit normalised torque equals the declared scale
    assert mixer.wrench(mixer.mix_normalized(0.1, 0, 0, 0.5).thrusts_n)[1] == pytest.approx(
        0.1 * sr)
    assert mixer.wrench(mixer.mix_normalized(0, 0, 0.1, 0.5).thrusts_n)[3] == pytest.approx(
        0.1 * sy)
    assert sp == sr


def test_saturated_demands_stay_within_limits_and_never_exceed_the_demand(mixer):
    # PX4's sequential desaturation (ControlAllocationSequentialDesaturation) scales roll,
    # then pitch, then yaw on its own and clips last, so roll and pitch no longer share one
    # scale factor and the final clip may trade a little roll for pitch
    # (tests/px4_conformance pins PX4's own cases). What holds for any demand: every rotor
    # within [0, max], the roll-pitch torque never larger than demanded, and yaw (mixed last,
    # with its own margin) delivered in its direction and never more than demanded.
    rng = random.Random(7)
    tmax = mixer.max_thrust_n
    sr, sp, sy = mixer.torque_scale_nm
    for _ in range(3000):
        roll, pitch, yaw = (rng.uniform(-2, 2) for _ in range(3))
        thrust = rng.uniform(-0.2, 1.3)
        res = mixer.mix_normalized(roll, pitch, yaw, thrust)
        t = np.array(res.thrusts_n)
        assert np.all(t >= 0.0) and np.all(t <= tmax + 1e-9)
        _, mx, my, mz = mixer.wrench(t)
        assert math.hypot(mx / sr, my / sp) <= math.hypot(roll, pitch) + 1e-7
        assert mz * yaw >= -1e-9 and abs(mz) <= abs(yaw * sy) + 1e-7
        assert 0.0 <= res.yaw_scale <= 1.0 and 0.0 <= res.rp_scale <= 1.0


def test_priority_gives_up_yaw_first_then_collective_then_roll_pitch(mixer):
    # near full thrust, a moderate roll: the collective drops, roll is delivered in full
    res = mixer.mix_normalized(0.3, 0.0, 0.0, 1.0)
    assert res.rp_scale == 1.0 and res.thrust_norm < 1.0
    # roll plus a large yaw at hover: roll in full, yaw reduced, collective unchanged
    res = mixer.mix_normalized(0.5, 0.0, 2.0, 0.5)
    assert res.rp_scale == 1.0 and res.yaw_scale < 1.0
    assert res.thrust_norm == pytest.approx(0.5)
    # roll beyond what the rotors can do: scaled down, all rotors within [0, max]
    res = mixer.mix_normalized(3.0, 0.0, 0.0, 0.5)
    assert res.rp_scale < 1.0
    assert min(res.thrusts_n) == pytest.approx(0.0, abs=1e-9)
    assert max(res.thrusts_n) == pytest.approx(mixer.max_thrust_n)


def test_fast_hexa_path_equals_the_generic_algorithm(mixer):
    rng = random.Random(3)
    for _ in range(2000):
        args = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-0.2, 1.2))
        mixer._hexa_fast = True
        fast = mixer.mix_normalized_tuple(*args)
        mixer._hexa_fast = False
        slow = mixer.mix_normalized_tuple(*args)
        assert np.allclose(fast[0], slow[0], atol=1e-9)
        assert fast[1:] == pytest.approx(slow[1:], abs=1e-9)


def test_bad_geometry_is_rejected():
    spec = load_vehicle_spec("custom_hexa")
    with pytest.raises(ValueError, match="max_thrust_n"):
        HexaMixer(spec.rotors, spec.km_m, 0.0)
    with pytest.raises(ValueError, match="independent"):
        HexaMixer(spec.rotors[:2], spec.km_m, 10.0)


def test_px4_desaturation_keeps_yaw_margin_and_needs_airmode_for_zero_thrust_authority(mixer):
    # full collective and a large yaw: PX4 reduces the collective to leave yaw some authority
    res = mixer.mix_normalized(0.0, 0.0, 1.0, 1.0)
    assert res.yaw_scale > 0.0 and res.thrust_norm < 1.0
    # airmode off (PX4 default): no roll at zero collective; airmode 1 raises the collective
    assert mixer.mix_normalized(0.2, 0.0, 0.0, 0.0).rp_scale == pytest.approx(0.0, abs=1e-9)
    mixer.airmode = 1
    try:
        res = mixer.mix_normalized(0.2, 0.0, 0.0, 0.0)
        assert res.rp_scale == pytest.approx(1.0) and res.thrust_norm > 0.0
    finally:
        mixer.airmode = 0
