"""PX4 zero_order_hover_thrust_ekf_test.cpp (src/modules/mc_hover_thrust_estimator/),
translated: run on sim_bridge.control.hover_thrust_estimator.ZeroOrderHoverThrustEkf.
Version: PX4/PX4-Autopilot commit 25ed6b67 as stored (6 cases).

The harness is PX4's: a fresh filter with its own defaults (estimate 0.5), 50 Hz
(dt 0.02 s), for t = 0 .. time step dt, predict then fuse the acceleration g T / h_true - g
plus accel_noise * N(0, 1) for the thrust T plus thr_noise * N(0, 1). PX4 draws N(0, 1) from
std::default_random_engine seeded 42; that generator's sequence is not reproduced here (a
seeded Python generator instead), which only matters for the noisy cases, and those assert
with PX4's own tolerances on statistics (estimate, noise variance), not on one sequence.
"""

from __future__ import annotations

import random

from px4_expect import near

from sim_bridge.control.hover_thrust_estimator import GRAVITY_M_S2, ZeroOrderHoverThrustEkf

DT_S = 0.02
ACCEL_NOISE_VAR_MIN = 1.0  # the implementation's lower bound of the learnt noise


class Harness:
    """PX4's ZeroOrderHoverThrustEkfTest fixture."""

    def __init__(self) -> None:
        self.ekf = ZeroOrderHoverThrustEkf()
        self.rng = random.Random(42)

    def run(self, hover_true: float, thrust: float, time_s: float, accel_noise: float = 0.0,
            thr_noise: float = 0.0) -> ZeroOrderHoverThrustEkf:
        ekf = self.ekf
        t = 0.0
        while t <= time_s:
            ekf.predict(DT_S)
            noisy_thrust = thrust + thr_noise * self.rng.gauss(0.0, 1.0)
            accel = GRAVITY_M_S2 * thrust / hover_true - GRAVITY_M_S2
            noisy_accel = accel + accel_noise * self.rng.gauss(0.0, 1.0)
            ekf.fuse_acc_z(noisy_accel, noisy_thrust)
            t += DT_S
        return ekf


def test_testStaticCase():
    s = Harness().run(0.5, 0.5, 2.0)
    assert near(s.hover_thrust, 0.5, 1e-4)
    assert near(s.state_var, 0.0, 1e-3)
    assert near(s.acc_var, ACCEL_NOISE_VAR_MIN, 1.0)


def test_testStaticConvergence():
    s = Harness().run(0.72, 0.72, 2.0)
    assert near(s.hover_thrust, 0.72, 1e-2)
    assert near(s.state_var, 0.0, 1e-3)
    assert near(s.acc_var, ACCEL_NOISE_VAR_MIN, 1.0)


def test_testStaticConvergenceWithNoise():
    sigma = 3.0
    s = Harness().run(0.72, 0.72, 10.0, sigma)
    assert near(s.hover_thrust, 0.72, 5e-2)
    assert near(s.state_var, 0.0, 1e-3)
    assert near(s.acc_var, sigma * sigma, 0.2 * sigma * sigma)


def test_testLargeAccelNoiseAndBias():
    sigma = 7.0
    s = Harness().run(0.72, 0.4, 15.0, sigma)  # thrust below hover: descending
    assert near(s.hover_thrust, 0.72, 7e-2)
    assert near(s.state_var, 0.0, 1e-3)
    assert near(s.acc_var, sigma * sigma, 0.2 * sigma * sigma)


def test_testThrustAndAccelNoise():
    accel_noise, thr_noise = 2.0, 0.01
    s = Harness().run(0.6, 0.72, 15.0, accel_noise, thr_noise)  # above hover: climbing
    assert near(s.hover_thrust, 0.6, 5e-2)
    assert near(s.state_var, 0.0, 1e-3)
    assert near(s.acc_var, accel_noise**2, 0.4 * accel_noise**2)


def test_testHoverThrustJump():
    accel_noise, thr_noise = 2.0, 0.01
    h = Harness()
    h.run(0.8, 0.8, 10.0, accel_noise, thr_noise)
    s = h.run(0.3, 0.3, 10.0, accel_noise, thr_noise)  # an extreme jump of the hover thrust
    assert near(s.hover_thrust, 0.3, 5e-2)
    assert near(s.state_var, 0.0, 1e-3)
    assert near(s.acc_var, accel_noise**2, 2.0 * accel_noise**2)
