"""PX4's hover-thrust estimator (mc_hover_thrust_estimator): a one-state Kalman filter.

Behaviour as PX4 documents and tests it (PX4-Autopilot
`src/modules/mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.{hpp,cpp}`,
`MulticopterHoverThrustEstimator.cpp`, `hover_thrust_estimator_params.yaml`; its unit tests
`zero_order_hover_thrust_ekf_test.cpp` run on this module in tests/px4_conformance), written
here from that behaviour:

`ZeroOrderHoverThrustEkf`, the filter. State: the hover thrust h (normalised collective that
holds altitude, level); it is constant, its variance P grows by the process noise q times
dt^2 each prediction. Measurement: the vertical acceleration a [m/s^2, UP] for the vertical
thrust T [normalised, UP], model a = g T / h - g, H = -g T / h^2. The innovation is gated
(normalised innovation squared over gate^2 below 1, else rejected); when the low-passed signed
test ratio (1 s) exceeds 0.2 while measurements are rejected, P is bumped by 1e3 q dt^2 so a
real change of the hover thrust is taken up. The measurement noise R is learnt from the
de-biased residual (2 s forgetting, R in [1, 400] (m/s^2)^2) and multiplied by a scale the
caller sets (speed-dependent: `HoverThrustEstimator`).

`HoverThrustEstimator`, the module around it: runs while armed and in air (in air: not landed
and more than 1 m above the ground once; landed clears it), fuses the ALLOCATED collective
rotated by the ACTUAL attitude (vertical component) against the measured vertical
acceleration, scales the measurement noise by max(1, |vz| - HTE_VZ_THR + 1,
|v_xy| - HTE_VXY_THR + 1) squared, bounds the estimate to MPC_THR_HOVER +- HTE_THR_RANGE, and
reports it valid when its variance is below 0.001 (and, to become valid, the test ratio below
1) for 2 s (valid drops at once). Disarmed, it resets to MPC_THR_HOVER with the initial
uncertainty HTE_HT_ERR_INIT. The position controller takes a valid estimate with
`PositionControl.update_hover_thrust`; an invalid one leaves its hover thrust where it was.

Units: thrust normalised [0, 1], accelerations m/s^2, times s. Pure: no I/O.
"""

from __future__ import annotations

import math

GRAVITY_M_S2 = 9.80665
NOISE_LEARNING_TAU_S = 2.0  # forgetting time of the measurement-noise estimate
LPF_TAU_S = 1.0  # low-pass of the residual and of the signed test ratio
LARGE_OFFSET_RATIO = 0.2  # low-passed signed test ratio that starts the recovery
VALID_VARIANCE = 0.001  # estimate variance below which the estimate is usable [thrust^2]
VALID_HYSTERESIS_S = 2.0  # time "valid" must hold before the estimate is published valid
IN_AIR_HEIGHT_M = 1.0  # distance to the ground above which the vehicle counts as in air

# PX4's firmware defaults of the estimator's parameters (hover_thrust_estimator_params.yaml)
HTE_DEFAULTS = {
    "HTE_HT_NOISE": 0.0036,  # process noise [normalised thrust / s]
    "HTE_ACC_GATE": 3.0,  # innovation gate [standard deviations]
    "HTE_HT_ERR_INIT": 0.1,  # initial 1-sigma uncertainty [normalised thrust]
    "HTE_VXY_THR": 10.0,  # horizontal speed above which the noise grows [m/s]
    "HTE_VZ_THR": 2.0,  # vertical speed above which the noise grows [m/s]
    "HTE_THR_RANGE": 0.2,  # bound of the estimate around MPC_THR_HOVER [normalised thrust]
}


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


class ZeroOrderHoverThrustEkf:
    """One-state hover-thrust Kalman filter (state h, its variance P, learnt noise R).

    Defaults are the filter's own (PX4's test uses them): h 0.5 within [0.1, 0.9], gate 3,
    P 0.01, process variance 12.5e-6, R 5, noise scale 1."""

    def __init__(self) -> None:
        self.hover_thrust = 0.5
        self.hover_thrust_min = 0.1
        self.hover_thrust_max = 0.9
        self.gate_size = 3.0
        self.state_var = 0.01
        self.process_var = 12.5e-6
        self.acc_var = 5.0
        self.acc_var_scale = 1.0
        self.dt_s = 0.02
        self.innov = 0.0
        self.innov_var = 0.0
        self.innov_test_ratio = 0.0
        self._residual_lpf = 0.0
        self._signed_ratio_lpf = 0.0

    # -- configuration
    def reset_accel_noise(self) -> None:
        self.acc_var = 5.0

    def set_hover_thrust(self, hover_thrust: float) -> None:
        self.hover_thrust = _clamp(hover_thrust, 0.1, 0.9)

    def set_process_noise_std_dev(self, noise: float) -> None:
        self.process_var = noise * noise

    def set_measurement_noise_scale(self, scale: float) -> None:
        self.acc_var_scale = scale * scale

    def set_hover_thrust_std_dev(self, std: float) -> None:
        self.state_var = std * std

    def set_accel_innov_gate(self, gate: float) -> None:
        self.gate_size = gate

    def set_hover_thrust_bounds(self, lo: float, hi: float) -> None:
        self.hover_thrust_min, self.hover_thrust_max = lo, hi

    # -- filter
    def predict(self, dt_s: float) -> None:
        """The state is constant: only its variance grows (process variance times dt^2)."""
        self.state_var += self.process_var * dt_s * dt_s
        self.dt_s = dt_s

    def predicted_acc_z(self, thrust: float) -> float:
        """Vertical acceleration [m/s^2, up] the model expects for a vertical thrust."""
        return GRAVITY_M_S2 * thrust / self.hover_thrust - GRAVITY_M_S2

    def fuse_acc_z(self, acc_z_up: float, thrust_up: float) -> None:
        """Fuse one measured vertical acceleration [m/s^2, up] for the vertical thrust
        [normalised, up] that produced it (gated; recovery when rejected for long)."""
        # (runs at the outer-loop rate: `predicted_acc_z` and `_clamp` written out)
        h = self.hover_thrust
        big_h = -GRAVITY_M_S2 * thrust_up / (h * h)
        r = self.acc_var * self.acc_var_scale
        p = self.state_var
        innov_var = big_h * p * big_h + r
        innov_var = r if r > innov_var else innov_var  # max(innov_var, r)
        innov = acc_z_up - (GRAVITY_M_S2 * thrust_up / h - GRAVITY_M_S2)
        gain = p * big_h / innov_var
        ratio = innov * innov / (self.gate_size * self.gate_size * innov_var)
        residual = innov
        if ratio < 1.0:
            x = h + gain * innov
            lo, hi = self.hover_thrust_min, self.hover_thrust_max
            self.hover_thrust = h = lo if x < lo else (hi if x > hi else x)
            x = (1.0 - gain * big_h) * p
            self.state_var = 1e-10 if x < 1e-10 else (1.0 if x > 1.0 else x)
            residual = acc_z_up - (GRAVITY_M_S2 * thrust_up / h - GRAVITY_M_S2)
        elif abs(self._signed_ratio_lpf) > LARGE_OFFSET_RATIO:
            # rejected for a while: the hover thrust changed (or the filter diverges)
            self.state_var += 1e3 * self.process_var * self.dt_s * self.dt_s
        dt = self.dt_s
        a = dt / (LPF_TAU_S + dt)
        self._residual_lpf = (1.0 - a) * self._residual_lpf + a * residual
        x = math.copysign(ratio, innov) if innov != 0.0 else 0.0
        x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
        self._signed_ratio_lpf = (1.0 - a) * self._signed_ratio_lpf + a * x
        an = dt / (NOISE_LEARNING_TAU_S + dt)
        res_nb = residual - self._residual_lpf
        x = (1.0 - an) * self.acc_var + an * (res_nb * res_nb + big_h * self.state_var * big_h)
        self.acc_var = 1.0 if x < 1.0 else (400.0 if x > 400.0 else x)
        self.innov, self.innov_var, self.innov_test_ratio = innov, innov_var, ratio


class HoverThrustEstimator:
    """PX4's hover-thrust estimator module: gating, noise scaling, validity, resets.

    `params(name)` returns a PX4 parameter's value (HTE_*, MPC_THR_HOVER)."""

    def __init__(self, param) -> None:  # noqa: ANN001 - a callable name -> float
        self.ekf = ZeroOrderHoverThrustEkf()
        self.valid = False
        self.in_air = False
        self._t_s = 0.0
        self._requested_valid = False
        self._requested_since_s = 0.0
        self._err_init = math.nan
        self._fuse_kernel = None  # `use_kernel`: the compiled in-air step, if any
        self.set_params(param)
        self.reset()

    def set_params(self, param) -> None:  # noqa: ANN001
        """Re-read the parameters (an HTE_HT_ERR_INIT change resets the uncertainty)."""
        self.thr_hover = param("MPC_THR_HOVER")
        self.vxy_thr = param("HTE_VXY_THR")
        self.vz_thr = param("HTE_VZ_THR")
        ekf = self.ekf
        ekf.set_process_noise_std_dev(param("HTE_HT_NOISE"))
        err = param("HTE_HT_ERR_INIT")
        if err != self._err_init:
            if self._err_init == self._err_init:  # not the first read: PX4 applies the change
                ekf.set_hover_thrust_std_dev(err)
            self._err_init = err
        ekf.set_accel_innov_gate(param("HTE_ACC_GATE"))
        rng = param("HTE_THR_RANGE")
        ekf.set_hover_thrust_bounds(_clamp(self.thr_hover - rng, 0.0, 0.8),
                                    _clamp(self.thr_hover + rng, 0.2, 0.9))

    def reset(self) -> None:
        """Back to MPC_THR_HOVER with the initial uncertainty (PX4 does this disarmed)."""
        self.ekf.set_hover_thrust(self.thr_hover)
        self.ekf.set_hover_thrust_std_dev(self._err_init)
        self.ekf.reset_accel_noise()

    @property
    def hover_thrust(self) -> float:
        return self.ekf.hover_thrust

    def _set_valid(self, valid: bool) -> None:
        # PX4's hysteresis: false -> true only after VALID_HYSTERESIS_S, true -> false at once
        if valid == self.valid:
            self._requested_valid = valid
            return
        if valid != self._requested_valid:
            self._requested_valid = valid
            self._requested_since_s = self._t_s
        if not valid or self._t_s - self._requested_since_s >= VALID_HYSTERESIS_S:
            self.valid = valid

    def use_kernel(self, hover_thrust_fuse) -> None:  # noqa: ANN001 - the kernel
        """Run the in-air filter step through its compiled twin (`fuse_python`'s;
        `sim_bridge._hotloop.hover_thrust_fuse`, which the simulator passes); where it
        declines (an argument not a float, a division Python would refuse) the Python runs."""
        self._fuse_kernel = hover_thrust_fuse

    def fuse_python(self, dt_s: float, vel_ned_m_s: tuple[float, float, float],
                    acc_down_m_s2: float, thrust_up: float) -> None:
        """The in-air filter step: the prediction, the measurement noise scaled by the speeds
        above HTE_VZ_THR / HTE_VXY_THR, and the fusion (units as `update`'s)."""
        ekf = self.ekf
        ekf.state_var += ekf.process_var * dt_s * dt_s  # ekf.predict(dt_s), written out
        ekf.dt_s = dt_s
        vx, vy, vz = vel_ned_m_s
        # max() written as the builtin compares (max(a, b) = b if b > a else a)
        coeff_z = abs(vz) - self.vz_thr + 1.0
        coeff_z = 1.0 if coeff_z < 1.0 else coeff_z
        coeff_xy = math.hypot(vx, vy) - self.vxy_thr + 1.0
        coeff_xy = 1.0 if coeff_xy < 1.0 else coeff_xy
        scale = coeff_z if coeff_z > coeff_xy else coeff_xy
        ekf.acc_var_scale = scale * scale  # ekf.set_measurement_noise_scale(scale)
        ekf.fuse_acc_z(-acc_down_m_s2, thrust_up)

    def update(self, dt_s: float, armed: bool, landed: bool, height_m: float,
               vel_ned_m_s: tuple[float, float, float], acc_down_m_s2: float,
               thrust_up: float) -> bool:
        """One estimator step at the local-position rate; True when the estimate is valid.

        height_m: distance to the ground [m]; vel_ned_m_s: velocity estimate [m/s NED];
        acc_down_m_s2: measured vertical acceleration [m/s^2, DOWN, without gravity];
        thrust_up: allocated collective times the body z axis's vertical component (actual
        attitude) [normalised, up]."""
        self._t_s += dt_s
        if landed:
            self.in_air = False
        elif height_m > IN_AIR_HEIGHT_M:
            self.in_air = True
        if (armed and self.in_air and 0.001 < dt_s < 1.0 and math.isfinite(acc_down_m_s2)
                and math.isfinite(thrust_up)):
            ekf = self.ekf
            k = self._fuse_kernel
            out = None if k is None else k(
                dt_s, vel_ned_m_s, self.vz_thr, self.vxy_thr, -acc_down_m_s2, thrust_up,
                ekf.state_var, ekf.process_var, ekf.hover_thrust, ekf.acc_var, ekf.gate_size,
                ekf.hover_thrust_min, ekf.hover_thrust_max, ekf._residual_lpf,
                ekf._signed_ratio_lpf)
            if out is None:
                self.fuse_python(dt_s, vel_ned_m_s, acc_down_m_s2, thrust_up)
            else:
                ekf.dt_s = dt_s
                (ekf.state_var, ekf.acc_var_scale, ekf.hover_thrust, ekf.acc_var,
                 ekf._residual_lpf, ekf._signed_ratio_lpf, ekf.innov, ekf.innov_var,
                 ekf.innov_test_ratio) = out
            valid = ekf.state_var < VALID_VARIANCE
            if not self.valid:
                valid = valid and ekf.innov_test_ratio < 1.0
            self._set_valid(valid)
        else:
            self._set_valid(False)
            if not armed:
                self.reset()
        return self.valid
