"""Normalised thrust <-> newtons: agrees with the vehicle spec, hovers at MPC_THR_HOVER."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from airframe.spec import GRAVITY_M_S2, Rotor, VehicleSpec
from gcs.offboard.controllers.thrust_model import ThrustModel


def make_spec(mass_kg: float = 2.25, max_thrust_n: float = 9.0) -> VehicleSpec:
    """A hexa spec built directly (no data file)."""
    rotors = tuple(Rotor(0.24 * np.cos(a), 0.24 * np.sin(a), 0.0, s) for a, s in
                   zip(np.radians([90, 270, 330, 150, 30, 210]), [-1, 1, -1, 1, 1, -1],
                       strict=True))  # fmt: skip
    return VehicleSpec(
        name="test_hexa", mass_kg=mass_kg, inertia_kg_m2=np.diag([0.011, 0.015, 0.021]),
        arm_m=0.24, rotors=rotors, max_thrust_n=max_thrust_n, km_m=0.06, tau_up_s=0.0125,
        tau_down_s=0.025, rotor_drag_coeff=1.0e-4, body_drag_cda_m2=(0.0, 0.0, 0.0), radius_m=0.35,
        max_rotor_speed_rad_s=1500.0,
    )  # fmt: skip


@pytest.mark.parametrize("u", [0.0, 0.1, 0.37, 0.5, 0.99, 1.0, 1.5, -0.2])
def test_from_spec_agrees_with_the_spec(u: float) -> None:
    spec = make_spec()
    model = ThrustModel.from_spec(spec)
    assert model.norm_to_n(u) == pytest.approx(spec.thrust_norm_to_n(u))
    f = 30.0 * u
    assert model.n_to_norm(f) == pytest.approx(spec.thrust_n_to_norm(f))
    assert model.hover_norm(spec.mass_kg) == pytest.approx(spec.hover_thrust_norm)


@pytest.mark.parametrize("fac", [0.0, 0.3, 1.0])
def test_from_hover_balances_gravity_at_thr_hover(fac: float) -> None:
    model = ThrustModel.from_hover(mass_kg=1.39, thr_hover=0.42, thr_mdl_fac=fac)
    assert model.norm_to_n(0.42) == pytest.approx(1.39 * GRAVITY_M_S2)
    assert model.hover_norm(1.39) == pytest.approx(0.42)


@given(
    st.floats(min_value=0.0, max_value=1.0),
    st.floats(min_value=0.0, max_value=1.0),
)
def test_round_trip_on_the_curve(u: float, fac: float) -> None:
    model = ThrustModel(max_total_thrust_n=50.0, thr_mdl_fac=fac)
    assert model.n_to_norm(model.norm_to_n(u)) == pytest.approx(u, abs=1e-9)


def test_thrust_curve_is_convex_with_a_model_factor() -> None:
    model = ThrustModel(max_total_thrust_n=100.0, thr_mdl_fac=0.5)
    # Half command gives less than half thrust: (0.5 * 0.5 + 0.5 * 0.25) = 0.375.
    assert model.norm_to_n(0.5) == pytest.approx(37.5)
    assert model.n_to_norm(200.0) == 1.0 and model.n_to_norm(-5.0) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(mass_kg=0.0, thr_hover=0.5), "mass_kg"),
        (dict(mass_kg=1.0, thr_hover=1.0), "MPC_THR_HOVER"),
        (dict(mass_kg=1.0, thr_hover=0.5, thr_mdl_fac=1.5), "THR_MDL_FAC"),
    ],
)
def test_bad_hover_parameters(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ThrustModel.from_hover(**kwargs)


def test_bad_max_thrust() -> None:
    with pytest.raises(ValueError, match="max_total_thrust_n"):
        ThrustModel(max_total_thrust_n=0.0)
