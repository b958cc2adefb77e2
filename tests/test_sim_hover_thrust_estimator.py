"""PX4's hover-thrust estimator module around the filter (sim_bridge.control.hover_thrust_
estimator): speed-dependent measurement noise, innovation gate and recovery, bounds around
MPC_THR_HOVER. The filter's own PX4 cases are in tests/px4_conformance."""

from __future__ import annotations

import pytest

from sim_bridge.control.hover_thrust_estimator import (
    GRAVITY_M_S2,
    HTE_DEFAULTS,
    HoverThrustEstimator,
    ZeroOrderHoverThrustEkf,
)

PARAMS = {**HTE_DEFAULTS, "MPC_THR_HOVER": 0.3}


def _estimator(**over: float) -> HoverThrustEstimator:
    p = {**PARAMS, **over}
    return HoverThrustEstimator(lambda name: p[name])


def _fly(hte: HoverThrustEstimator, hover_true: float, thrust: float, seconds: float,
         vel=(0.0, 0.0, 0.0)) -> None:
    acc_up = GRAVITY_M_S2 * thrust / hover_true - GRAVITY_M_S2
    for _ in range(round(seconds / 0.01)):
        hte.update(0.01, True, False, 2.0, vel, -acc_up, thrust)


def test_fast_flight_scales_the_measurement_noise_and_slows_the_estimate():
    """Above HTE_VXY_THR (10 m/s) the noise is scaled by (|v_xy| - 10 + 1)^2: at 14 m/s
    R is 25 times larger, so the same 5 s of data move the estimate less."""
    slow, fast = _estimator(), _estimator()
    _fly(slow, 0.25, 0.25, 5.0)
    _fly(fast, 0.25, 0.25, 5.0, vel=(14.0, 0.0, 0.0))
    assert fast.ekf.acc_var_scale == pytest.approx(25.0)
    assert abs(slow.hover_thrust - 0.25) < 0.2 * abs(fast.hover_thrust - 0.25)
    climbing = _estimator()
    _fly(climbing, 0.25, 0.25, 0.1, vel=(0.0, 0.0, -4.0))  # 4 m/s up: HTE_VZ_THR 2 m/s
    assert climbing.ekf.acc_var_scale == pytest.approx(9.0)


def test_a_rejected_jump_is_taken_up_after_the_variance_bump():
    ekf = ZeroOrderHoverThrustEkf()
    ekf.set_hover_thrust(0.5)
    for _ in range(500):  # converge at hover 0.5, noiseless: R falls to its floor 1
        ekf.predict(0.02)
        ekf.fuse_acc_z(0.0, 0.5)
    # the hover thrust jumps to 0.3 (the thrust follows at once): a 6.5 m/s^2 innovation
    ekf.predict(0.02)
    ekf.fuse_acc_z(GRAVITY_M_S2 * 0.3 / 0.3 - GRAVITY_M_S2, 0.3)
    assert ekf.innov_test_ratio > 1.0 and ekf.hover_thrust == pytest.approx(0.5, abs=1e-9)
    max_var = 0.0
    for _ in range(500):  # 10 s: mostly rejected, the variance is bumped
        ekf.predict(0.02)
        ekf.fuse_acc_z(0.0, 0.3)
        max_var = max(max_var, ekf.state_var)
    # measured: 0.482 after 10 s, the variance past the 0.001 validity bound (1.8e-3)
    assert 0.45 < ekf.hover_thrust < 0.5 and max_var > 0.001
    for _ in range(500):  # the grown variance lets the measurements through (at ~15 s)
        ekf.predict(0.02)
        ekf.fuse_acc_z(0.0, 0.3)
    assert ekf.hover_thrust == pytest.approx(0.3, abs=0.001) and ekf.state_var < 0.001


def test_estimate_stays_within_mpc_thr_hover_plus_minus_hte_thr_range():
    hte = _estimator(HTE_THR_RANGE=0.05)
    _fly(hte, 0.15, 0.15, 20.0)  # true hover far below MPC_THR_HOVER 0.3
    assert hte.hover_thrust == pytest.approx(0.25)


def test_hte_parameters_are_vehicle_parameters_with_px4_defaults():
    # PX4's hover_thrust_estimator_params.yaml: the estimator's defaults and the parameter
    # metadata a client sees are the same numbers, and both vehicle files carry them
    from airframe.param_meta import PARAM_META
    from airframe.params import load_vehicle_params

    for name, default in HTE_DEFAULTS.items():
        assert PARAM_META[name].default == default, name
        for vehicle in ("custom_hexa", "typhoon_h480"):
            assert load_vehicle_params(vehicle).get(name) == default, (vehicle, name)
