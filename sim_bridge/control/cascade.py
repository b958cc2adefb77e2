"""PX4-like multicopter loops: position -> velocity -> thrust vector -> attitude -> rates.

The loops are PX4's PositionControl, AttitudeControl and RateControl libraries (re-derived
from their behaviour, not copied; PX4's own unit tests run against them in
tests/px4_conformance); every gain and limit is a PX4 parameter read from a ParamSet
(`cascade_gains.CascadeGains.from_params`):

- `update_position` runs `position_control.PositionControl` on per-axis setpoints (None/NaN
  = not controlled on that axis): position P (MPC_XY_P, MPC_Z_P) -> velocity setpoint with
  the position correction's priority within MPC_XY_VEL_MAX and MPC_Z_VEL_MAX_UP/_DN; velocity
  PID in acceleration units (MPC_*_VEL_{P,I,D}_ACC, D on the MPC_VELD_LP low-passed velocity
  derivative) plus acceleration feed-forward; acceleration -> thrust with the hover thrust
  (MPC_USE_HTE: PX4's hover-thrust Kalman filter, `hover_thrust_estimator`, taken when valid
  with PX4's integrator shift), horizontal/vertical decoupled, tilt within
  MPC_TILTMAX_AIR, collective in [MPC_THR_MIN, MPC_THR_MAX] with vertical priority and the
  horizontal margin MPC_THR_XY_MARG, PX4's anti-windup. A combination PX4 rejects (an axis
  without setpoint, x/y of different kinds, a needed state not finite) sets
  `setpoint_valid = False` and flies PX4's failsafe setpoint instead;
- thrust vector + yaw -> attitude setpoint (PX4's construction); quaternion attitude P
  (MC_ROLL_P, MC_PITCH_P, MC_YAW_P) with roll/pitch priority by MC_YAW_WEIGHT, rate limits
  MC_*RATE_MAX;
- body-rate PID with feed-forward (MC_*RATE_{P,I,D,K,FF}), D on the low-passed angular
  acceleration (IMU_DGYRO_CUTOFF), integrator limits MC_*_INT_LIM, integrator gain reduced for
  large errors, frozen in the direction the allocator could not deliver, and not integrating
  while landed;
- normalised torque + collective -> HexaMixer (PX4's sequential desaturation, MC_AIRMODE).

Rates: the caller runs `update_position` at the outer rate (SimCore: 100 Hz), `update_attitude`
at the attitude rate (200 Hz) and `update_rates` every physics step (400 Hz). Pure: no I/O, no
simulator imports.
"""

from __future__ import annotations

import math

from airframe.params import ParamSet
from contract.frames import Quat, Vec, attitude_from_body_z
from sim_bridge.control.attitude_control import attitude_p_rates
from sim_bridge.control.cascade_gains import CascadeGains, param_value
from sim_bridge.control.control_math import constrain_xy
from sim_bridge.control.hover_thrust_estimator import HoverThrustEstimator
from sim_bridge.control.mixer import HexaMixer
from sim_bridge.control.position_control import (
    PositionControl,
    TrajectorySetpoint,
    _vec,
    failsafe_setpoint,
)

GRAVITY_M_S2 = 9.80665
_I_FACTOR_RATE_RAD_S = math.radians(400.0)  # PX4: integrator gain fades out for large errors
_I_FACTOR_INV = 1.0 / _I_FACTOR_RATE_RAD_S
_SAT_EPS = 1e-9  # unallocated torque below this is rounding, not saturation


def _lp_alpha(cutoff_hz: float, dt_s: float) -> float:
    """First-order low-pass blend factor for a cutoff [Hz] at sample time dt (1 = no filter)."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (dt_s + rc)


def limit_xy_priority(v0x: float, v0y: float, v1x: float, v1y: float,
                      vmax: float) -> tuple[float, float]:
    """PX4's horizontal velocity priority (ControlMath constrainXY): v0 (the position-error
    correction) first, the feed-forward v1 gets what is left of vmax."""
    return constrain_xy((v0x, v0y), (v1x, v1y), vmax)


class Cascade:
    """State (integrators, filters) and loops of the PX4-like controller for one vehicle."""

    def __init__(self, mixer: HexaMixer, params: ParamSet, hover_thrust_model: float):
        """hover_thrust_model: normalised collective that balances gravity in still air, the
        controller's starting hover thrust with MPC_USE_HTE (what a previous flight would have
        left in PX4's position controller); the estimator itself starts, as PX4's, from
        MPC_THR_HOVER and is taken once valid. `hover_thrust_estimate` is the hover thrust the
        controller has taken from it."""
        self.mixer = mixer
        self.hover_thrust_model = hover_thrust_model
        self.hover_thrust_estimate = hover_thrust_model
        self.pc = PositionControl()
        self.setpoint_valid = True
        self.allocated_thrust_norm = 0.0
        self._dgyro_dt = -1.0
        self._dgyro_alpha = 1.0
        self._rate_kernel = None  # `use_rate_kernel`: the compiled rate loop + mix, if any
        self._mix6: tuple[float, ...] = ()
        self._torque_out = [0.0, 0.0, 0.0]  # the compiled path's torques when saturated
        self.hte: HoverThrustEstimator | None = None
        self.set_params(params)
        self.reset()

    def set_params(self, params: ParamSet) -> None:
        """Re-read gains and limits (takes effect at the next update)."""
        self.gains = g = CascadeGains.from_params(params)
        self._gains15: tuple[float, ...] | None = None  # the compiled rate loop's, repacked
        self._dgyro_dt = -1.0
        self._veld_dt = -1.0
        self._veld_alpha = 1.0
        pc = self.pc
        pc.set_position_gains(g.pos_p)
        pc.set_velocity_gains(g.vel_p, g.vel_i, g.vel_d)
        pc.set_velocity_limits(g.vel_max_xy, g.vel_max_up, g.vel_max_down)
        pc.set_thrust_limits(g.thr_min, g.thr_max)
        pc.set_horizontal_thrust_margin(g.thr_xy_margin)
        pc.set_tilt_limit(g.tilt_max_rad)
        self.mixer.airmode = g.airmode
        if self.hte is None:
            self.hte = HoverThrustEstimator(lambda name: param_value(params, name))
        else:
            self.hte.set_params(lambda name: param_value(params, name))

    @property
    def hover_thrust(self) -> float:
        """Normalised hover thrust the acceleration-to-thrust mapping uses: the estimate with
        MPC_USE_HTE = 1 (PX4 default), else MPC_THR_HOVER."""
        g = self.gains
        return self.hover_thrust_estimate if g.use_hover_estimate else g.thr_hover_param

    # PositionControl's state, seen as the cascade's (NED; the integral in m/s^2)
    @property
    def vel_int(self) -> list[float]:
        return self.pc.vel_int

    @vel_int.setter
    def vel_int(self, v: list[float]) -> None:
        self.pc.vel_int = list(v)

    @property
    def vel_sp(self) -> Vec:
        return tuple(self.pc.vel_sp)

    @property
    def acc_sp(self) -> Vec:
        return tuple(self.pc.acc_sp)

    @property
    def thrust_sp(self) -> Vec:
        return self.pc.thr_sp

    def update_hover_estimate(
        self,
        dt_s: float,
        acc_down_m_s2: float,
        landed: bool,
        thrust_up: float,
        vel_ned_m_s: Vec = (0.0, 0.0, 0.0),
        height_m: float = math.inf,
        armed: bool = True,
    ) -> None:
        """One step of PX4's hover-thrust estimator (MPC_USE_HTE = 1) at the outer rate.

        acc_down_m_s2: measured vertical acceleration [m/s^2, NED, without gravity];
        thrust_up: the allocated collective's vertical component with the actual attitude
        [normalised, up]; vel_ned_m_s: velocity estimate (the measurement noise grows above
        HTE_VXY_THR / HTE_VZ_THR); height_m: distance to the ground (in air above 1 m).
        A valid estimate becomes the controller's hover thrust as PX4's position module
        takes it (`PositionControl.update_hover_thrust`: vertical integrator shifted by
        (new - old) g / new); an invalid one leaves it unchanged. Disarmed, the estimator
        resets to MPC_THR_HOVER."""
        if not self.gains.use_hover_estimate or dt_s <= 0.0:
            return
        hte = self.hte
        if hte.update(dt_s, armed, landed, height_m, vel_ned_m_s, acc_down_m_s2, thrust_up):
            pc = self.pc
            pc.hover_thrust = self.hover_thrust_estimate
            pc.update_hover_thrust(hte.hover_thrust)
            self.hover_thrust_estimate = pc.hover_thrust

    def reset(self) -> None:
        """Zero all integrators and filter states."""
        self.pc.reset()
        self.rate_int = [0.0, 0.0, 0.0]
        self._vel_prev: Vec | None = None
        self.vel_dot = [0.0, 0.0, 0.0]
        self._rate_prev: Vec | None = None
        self._ang_acc = [0.0, 0.0, 0.0]
        self._sat_pos = [False, False, False]
        self._sat_neg = [False, False, False]

    def reset_velocity_integrators(self) -> None:
        """Zero the velocity integrators (e.g. while landed)."""
        self.pc.reset_integral()

    # -- outer loops ----------------------------------------------------------------------
    def use_position_kernel(self, position_update) -> None:  # noqa: ANN001 - the kernel
        """Route `update_position` through the compiled twin of `update_position_python` (the
        simulator passes `sim_bridge.hotloop.kernels().position_update`)."""
        self._position_kernel = position_update
        self.update_position = self._update_position_compiled  # this instance's path

    def _update_position_compiled(self, dt_s: float, pos: Vec, vel: Vec, pos_sp: Vec | None,
                                  vel_ff: Vec | None, acc_ff: Vec | None, yaw_sp_rad: float,
                                  landed: bool) -> tuple[Quat, float]:
        """`update_position_python` with the arithmetic of its common case in C
        (`sim_bridge/_hotloop_outer.c`: a position and/or velocity setpoint of finite floats,
        no acceleration setpoint, finite states); any other input, and a thrust that comes
        out non-finite (PX4's failsafe setpoint follows), runs the Python, which the kernel
        leaves untouched when it declines. What is done here before the kernel runs the
        Python does first too, and doing it twice changes nothing."""
        if acc_ff is not None:
            return self.update_position_python(dt_s, pos, vel, pos_sp, vel_ff, acc_ff,
                                               yaw_sp_rad, landed)
        g = self.gains
        prev = self._vel_prev
        if prev is not None and dt_s > 0.0 and self._veld_dt != dt_s:
            self._veld_dt = dt_s
            self._veld_alpha = _lp_alpha(g.veld_lp_hz, dt_s)
        pc = self.pc
        pc.hover_thrust = hover = (self.hover_thrust_estimate if g.use_hover_estimate
                                   else g.thr_hover_param)
        if landed:
            pc.reset_integral()
        out = self._position_kernel(
            dt_s, self._veld_alpha, prev, pos, vel, self.vel_dot, pos_sp, vel_ff, yaw_sp_rad,
            hover, pc.pos_p, pc.vel_p, pc.vel_i, pc.vel_d, pc.vel_max_xy, pc.vel_max_up,
            pc.vel_max_down, pc.tilt_max_rad, pc.thr_min, pc.thr_max, pc.thr_xy_margin,
            pc.vel_int)
        if out is None:
            return self.update_position_python(dt_s, pos, vel, pos_sp, vel_ff, acc_ff,
                                               yaw_sp_rad, landed)
        self._vel_prev = vel
        states = pc.states
        states.position, states.velocity, states.acceleration = pos, vel, self.vel_dot
        states.yaw = yaw_sp_rad
        pc.pos_sp, pc.vel_sp, pc.acc_sp, pc.thr_sp, q_sp, collective = out
        pc.yaw_sp = yaw_sp_rad
        pc.yawspeed_sp = 0.0
        self.setpoint_valid = True
        if landed:
            pc.reset_integral()
        return q_sp, collective

    def update_position_python(
        self,
        dt_s: float,
        pos: Vec,
        vel: Vec,
        pos_sp: Vec | None,
        vel_ff: Vec | None,
        acc_ff: Vec | None,
        yaw_sp_rad: float,
        landed: bool,
    ) -> tuple[Quat, float]:
        """PX4 PositionControl on per-axis setpoints -> (attitude sp, collective [0, 1]).

        Frames: NED [m, m/s, m/s^2]. Any of pos_sp / vel_ff / acc_ff, or any of their
        components, may be None or NaN ("not controlled" on that axis, PX4's convention);
        vel_ff is the velocity setpoint itself where no position is set. When PX4 would
        reject the combination (an axis without any setpoint, x and y of different kinds, a
        needed state not finite) the failsafe setpoint PX4's position module flies is used
        instead and `setpoint_valid` is False.
        """
        g = self.gains
        # velocity derivative for the D term (low-passed finite difference)
        prev = self._vel_prev
        if prev is not None and dt_s > 0.0:
            if self._veld_dt != dt_s:
                self._veld_dt = dt_s
                self._veld_alpha = _lp_alpha(g.veld_lp_hz, dt_s)
            a = self._veld_alpha
            vd = self.vel_dot
            vd[0] += a * ((vel[0] - prev[0]) / dt_s - vd[0])
            vd[1] += a * ((vel[1] - prev[1]) / dt_s - vd[1])
            vd[2] += a * ((vel[2] - prev[2]) / dt_s - vd[2])
        self._vel_prev = vel

        pc = self.pc
        pc.hover_thrust = self.hover_thrust_estimate if g.use_hover_estimate else (
            g.thr_hover_param)  # (the `hover_thrust` property, inlined)
        states = pc.states  # updated in place (read only by PositionControl)
        states.position, states.velocity, states.acceleration = pos, vel, self.vel_dot
        states.yaw = yaw_sp_rad
        if pos_sp is None and vel_ff is None and acc_ff is None:
            vel_ff = (0.0, 0.0, 0.0)
        if landed:
            pc.reset_integral()
        # the common case (position and/or velocity given in full, no acceleration, finite
        # states) skips building PX4's trajectory setpoint and its per-axis input check:
        # `update_checked`, the same control on the same values (a sum of three floats is
        # finite only when all three are)
        fast = False
        if acc_ff is None:
            isf = math.isfinite
            ps = None if pos_sp is None else _vec(pos_sp)
            vs = None if vel_ff is None else _vec(vel_ff)
            vd = self.vel_dot
            fast = ((ps is None or (isf(ps[0] + ps[1] + ps[2])
                                    and isf(pos[0] + pos[1] + pos[2])))
                    and (vs is None or isf(vs[0] + vs[1] + vs[2]))
                    and isf(vel[0] + vel[1] + vel[2]) and isf(vd[0] + vd[1] + vd[2]))
        if fast:
            self.setpoint_valid = pc.update_checked(dt_s, ps, vs, yaw_sp_rad)
        else:
            pc.set_input_setpoint(TrajectorySetpoint.of(pos_sp, vel_ff, acc_ff, yaw_sp_rad))
            self.setpoint_valid = pc.update(dt_s)
        if not self.setpoint_valid:
            fs = failsafe_setpoint(states)
            fs.yaw = yaw_sp_rad
            pc.set_input_setpoint(fs)
            pc.update(dt_s)
        if landed:
            pc.reset_integral()

        tx, ty, tz = pc.thr_sp
        tn = math.sqrt(tx * tx + ty * ty + tz * tz)
        if tn > 1e-9:
            body_z = (-tx / tn, -ty / tn, -tz / tn)
        else:
            body_z = (0.0, 0.0, 1.0)
        return attitude_from_body_z(body_z, yaw_sp_rad), tn

    update_position = update_position_python  # the reference; `use_position_kernel` swaps it

    # -- attitude ---------------------------------------------------------------------------
    def use_attitude_kernel(self, attitude_p) -> None:  # noqa: ANN001 - sim_bridge._hotloop's
        """Route `update_attitude` through the compiled twin of `update_attitude_python` (the
        simulator passes `sim_bridge.hotloop.kernels().attitude_p`)."""
        self._attitude_kernel = attitude_p
        self.update_attitude = self._update_attitude_compiled  # this instance's path

    def _update_attitude_compiled(self, q: Quat, q_sp: Quat,
                                  yaw_rate_ff_rad_s: float = 0.0) -> Vec:
        """`update_attitude_python` with its arithmetic in C (`sim_bridge/_hotloop.c`)."""
        g = self.gains
        return self._attitude_kernel(q, q_sp, yaw_rate_ff_rad_s, g.att_p, g.yaw_weight,
                                     g.rate_max)

    def update_attitude_python(self, q: Quat, q_sp: Quat,
                               yaw_rate_ff_rad_s: float = 0.0) -> Vec:
        """Quaternion attitude P with roll/pitch priority -> body rate setpoint [rad/s].

        PX4's law (`attitude_control.attitude_p_rates`): the reduced attitude turns the body z
        axis onto the desired one by the shortest rotation, the remaining yaw rotation is
        applied scaled by MC_YAW_WEIGHT, the error quaternion times the gains (yaw gain
        divided by the weight) gives the rates, plus the yaw-rate feed-forward about the world
        z axis, limited to MC_*RATE_MAX. (The reference model of `AttitudeControl` is not
        used here: the cascade's setpoints come from its own position loop.)
        """
        g = self.gains
        r0, r1, r2 = attitude_p_rates(q, q_sp, g.att_p, g.yaw_weight)
        if yaw_rate_ff_rad_s != 0.0:
            w, x, y, z = q
            # world z axis expressed in the body frame, times the yaw-rate feed-forward
            r0 += 2.0 * (x * z - w * y) * yaw_rate_ff_rad_s
            r1 += 2.0 * (y * z + w * x) * yaw_rate_ff_rad_s
            r2 += (w * w - x * x - y * y + z * z) * yaw_rate_ff_rad_s
        m0, m1, m2 = g.rate_max
        return (
            -m0 if r0 < -m0 else (m0 if r0 > m0 else r0),
            -m1 if r1 < -m1 else (m1 if r1 > m1 else r1),
            -m2 if r2 < -m2 else (m2 if r2 > m2 else r2),
        )

    update_attitude = update_attitude_python  # the reference; `use_attitude_kernel` swaps it

    # -- rates ------------------------------------------------------------------------------
    def rate_torque(self, dt_s: float, rates: Vec, rate_sp: Vec, landed: bool) -> Vec:
        """Body-rate PID -> normalised torque (roll, pitch, yaw) in PX4 units.

        (Every physics step: written with locals, axis by axis.)"""
        g = self.gains
        acc = self._ang_acc
        prev = self._rate_prev
        p0, p1, p2 = rates
        if prev is not None and dt_s > 0.0:
            a = self._dgyro_alpha if self._dgyro_dt == dt_s else self._set_dgyro_alpha(dt_s)
            q0, q1, q2 = prev
            d0, d1, d2 = acc
            acc[0] = d0 = d0 + a * ((p0 - q0) / dt_s - d0)
            acc[1] = d1 = d1 + a * ((p1 - q1) / dt_s - d1)
            acc[2] = d2 = d2 + a * ((p2 - q2) / dt_s - d2)
        else:
            d0, d1, d2 = acc
        self._rate_prev = rates
        ri = self.rate_int
        i0, i1, i2 = ri
        kp0, kp1, kp2 = g.rate_p
        kd0, kd1, kd2 = g.rate_d
        s0, s1, s2 = rate_sp
        e0 = s0 - p0
        e1 = s1 - p1
        e2 = s2 - p2
        out = (kp0 * e0 + i0 - kd0 * d0,
               kp1 * e1 + i1 - kd1 * d1,
               kp2 * e2 + i2 - kd2 * d2)
        f0, f1, f2 = g.rate_ff
        if f0 != 0.0 or f1 != 0.0 or f2 != 0.0:
            out = (out[0] + f0 * s0, out[1] + f1 * s1, out[2] + f2 * s2)
        if not landed:
            ki, lim = g.rate_i, g.rate_int_lim
            sp_, sn = self._sat_pos, self._sat_neg
            c = _I_FACTOR_INV
            if not ((sp_[0] and e0 > 0.0) or (sn[0] and e0 < 0.0)):
                x = e0 * c
                f = 1.0 - x * x
                if f > 0.0:
                    v = i0 + f * ki[0] * e0 * dt_s
                    m = lim[0]
                    ri[0] = -m if v < -m else (m if v > m else v)
            if not ((sp_[1] and e1 > 0.0) or (sn[1] and e1 < 0.0)):
                x = e1 * c
                f = 1.0 - x * x
                if f > 0.0:
                    v = i1 + f * ki[1] * e1 * dt_s
                    m = lim[1]
                    ri[1] = -m if v < -m else (m if v > m else v)
            if not ((sp_[2] and e2 > 0.0) or (sn[2] and e2 < 0.0)):
                x = e2 * c
                f = 1.0 - x * x
                if f > 0.0:
                    v = i2 + f * ki[2] * e2 * dt_s
                    m = lim[2]
                    ri[2] = -m if v < -m else (m if v > m else v)
        return out

    def _set_dgyro_alpha(self, dt_s: float) -> float:
        self._dgyro_dt = dt_s
        self._dgyro_alpha = _lp_alpha(self.gains.dgyro_cutoff_hz, dt_s)
        return self._dgyro_alpha

    def use_rate_kernel(self, rate_mix6) -> bool:  # noqa: ANN001 - sim_bridge._hotloop's
        """Route `update_rates` through the compiled twin of `update_rates_python` (the
        simulator passes `sim_bridge.hotloop.kernels().rate_mix6`); True when taken (six
        rotors, uniform thrust column), False leaves the Python path."""
        m = self.mixer
        if not m._fast6:
            return False
        self._rate_kernel = rate_mix6
        self._mix6 = (m._uniform_c, *m._r6, *m._p6, *m._y6, m.max_thrust_n)
        self.update_rates = self._update_rates_compiled  # this instance's per-step path
        return True

    def _update_rates_compiled(
        self, dt_s: float, rates: Vec, rate_sp: Vec, thrust_norm: float, landed: bool
    ) -> list[float]:
        """`update_rates_python` with its arithmetic in C (`sim_bridge/_hotloop.c`,
        `rate_mix6`); the desaturating mix stays here."""
        if self._gains15 is None:  # packed once per set_params
            g = self.gains
            self._gains15 = (*g.rate_p, *g.rate_d, *g.rate_ff, *g.rate_i, *g.rate_int_lim)
        prev = self._rate_prev
        alpha = 0.0
        if prev is not None and dt_s > 0.0:
            alpha = self._dgyro_alpha if self._dgyro_dt == dt_s else self._set_dgyro_alpha(dt_s)
        torque = self._torque_out
        out = self._rate_kernel(dt_s, rates, rate_sp, thrust_norm, landed, prev, alpha,
                                self._ang_acc, self.rate_int, self._sat_pos, self._sat_neg,
                                self._gains15, _I_FACTOR_INV, self._mix6, torque)
        self._rate_prev = rates
        if out is not None:
            self.allocated_thrust_norm = thrust_norm
            return out
        return self._saturated_mix(torque[0], torque[1], torque[2], thrust_norm)

    def update_rates_python(
        self, dt_s: float, rates: Vec, rate_sp: Vec, thrust_norm: float, landed: bool
    ) -> list[float]:
        """Rate loop + mixer: rotor thrusts [N] for a rate setpoint and collective [0, 1].

        The per-step path: `rate_torque` and, for six rotors, `HexaMixer.mix_unsaturated`
        written out here with the same operations in the same order; when no rotor saturates
        every axis got what it asked for and no saturation is flagged, otherwise the full
        desaturation (`_saturated_mix`). Bit-identical to `update_rates_reference`
        (tests/test_sim_perf_equivalence.py) and to its compiled twin
        (tests/test_sim_hotloop_compiled.py)."""
        mixer = self.mixer
        if not mixer._fast6:
            tr, tp, ty = self.rate_torque(dt_s, rates, rate_sp, landed)
            return self._saturated_mix(tr, tp, ty, thrust_norm)
        # -- rate_torque, inlined
        g = self.gains
        acc = self._ang_acc
        prev = self._rate_prev
        p0, p1, p2 = rates
        if prev is not None and dt_s > 0.0:
            a = self._dgyro_alpha if self._dgyro_dt == dt_s else self._set_dgyro_alpha(dt_s)
            q0, q1, q2 = prev
            d0, d1, d2 = acc
            acc[0] = d0 = d0 + a * ((p0 - q0) / dt_s - d0)
            acc[1] = d1 = d1 + a * ((p1 - q1) / dt_s - d1)
            acc[2] = d2 = d2 + a * ((p2 - q2) / dt_s - d2)
        else:
            d0, d1, d2 = acc
        self._rate_prev = rates
        ri = self.rate_int
        i0, i1, i2 = ri
        kp0, kp1, kp2 = g.rate_p
        kd0, kd1, kd2 = g.rate_d
        s0, s1, s2 = rate_sp
        e0 = s0 - p0
        e1 = s1 - p1
        e2 = s2 - p2
        tr = kp0 * e0 + i0 - kd0 * d0
        tp = kp1 * e1 + i1 - kd1 * d1
        ty = kp2 * e2 + i2 - kd2 * d2
        f0, f1, f2 = g.rate_ff
        if f0 != 0.0 or f1 != 0.0 or f2 != 0.0:
            tr, tp, ty = tr + f0 * s0, tp + f1 * s1, ty + f2 * s2
        sp_, sn = self._sat_pos, self._sat_neg
        if not landed:
            ki, lim = g.rate_i, g.rate_int_lim
            c = _I_FACTOR_INV
            if not ((sp_[0] and e0 > 0.0) or (sn[0] and e0 < 0.0)):
                x = e0 * c
                f = 1.0 - x * x
                if f > 0.0:
                    v = i0 + f * ki[0] * e0 * dt_s
                    m = lim[0]
                    ri[0] = -m if v < -m else (m if v > m else v)
            if not ((sp_[1] and e1 > 0.0) or (sn[1] and e1 < 0.0)):
                x = e1 * c
                f = 1.0 - x * x
                if f > 0.0:
                    v = i1 + f * ki[1] * e1 * dt_s
                    m = lim[1]
                    ri[1] = -m if v < -m else (m if v > m else v)
            if not ((sp_[2] and e2 > 0.0) or (sn[2] and e2 < 0.0)):
                x = e2 * c
                f = 1.0 - x * x
                if f > 0.0:
                    v = i2 + f * ki[2] * e2 * dt_s
                    m = lim[2]
                    ri[2] = -m if v < -m else (m if v > m else v)
        # -- HexaMixer.mix_unsaturated, inlined
        tc = thrust_norm * mixer._uniform_c
        cr0, cr1, cr2, cr3, cr4, cr5 = mixer._r6
        cp0, cp1, cp2, cp3, cp4, cp5 = mixer._p6
        a0 = tc + (tr * cr0 + tp * cp0)
        a1 = tc + (tr * cr1 + tp * cp1)
        a2 = tc + (tr * cr2 + tp * cp2)
        a3 = tc + (tr * cr3 + tp * cp3)
        a4 = tc + (tr * cr4 + tp * cp4)
        a5 = tc + (tr * cr5 + tp * cp5)
        if (0.0 <= a0 <= 1.0 and 0.0 <= a1 <= 1.0 and 0.0 <= a2 <= 1.0
                and 0.0 <= a3 <= 1.0 and 0.0 <= a4 <= 1.0 and 0.0 <= a5 <= 1.0):
            cy0, cy1, cy2, cy3, cy4, cy5 = mixer._y6
            a0 += ty * cy0
            a1 += ty * cy1
            a2 += ty * cy2
            a3 += ty * cy3
            a4 += ty * cy4
            a5 += ty * cy5
            if (0.0 <= a0 <= 1.0 and 0.0 <= a1 <= 1.0 and 0.0 <= a2 <= 1.0
                    and 0.0 <= a3 <= 1.0 and 0.0 <= a4 <= 1.0 and 0.0 <= a5 <= 1.0):
                self.allocated_thrust_norm = thrust_norm
                sp_[0] = sp_[1] = sp_[2] = sn[0] = sn[1] = sn[2] = False
                m = mixer.max_thrust_n
                return [a0 * m, a1 * m, a2 * m, a3 * m, a4 * m, a5 * m]
        return self._saturated_mix(tr, tp, ty, thrust_norm)

    # the class's per-step rate loop; `use_rate_kernel` rebinds it on an instance
    update_rates = update_rates_python

    def update_rates_reference(
        self, dt_s: float, rates: Vec, rate_sp: Vec, thrust_norm: float, landed: bool
    ) -> list[float]:
        """`update_rates` written plainly (rate PID, then `HexaMixer.mix_axes`): the
        reference the per-step path is tested against."""
        tr, tp, ty = self.rate_torque(dt_s, rates, rate_sp, landed)
        return self._saturated_mix(tr, tp, ty, thrust_norm)

    def _saturated_mix(self, tr: float, tp: float, ty: float, thrust_norm: float
                       ) -> list[float]:
        thrusts, (delivered, dr, dp, dy) = self.mixer.mix_axes(tr, tp, ty, thrust_norm)
        self.allocated_thrust_norm = delivered  # the collective the allocator delivered
        # PX4: an axis whose demand the allocator could not deliver is saturated in the
        # direction of the shortfall; no further integration that way
        sp_, sn = self._sat_pos, self._sat_neg
        s0, s1, s2 = tr - dr, tp - dp, ty - dy
        sp_[0], sn[0] = s0 > _SAT_EPS, s0 < -_SAT_EPS
        sp_[1], sn[1] = s1 > _SAT_EPS, s1 < -_SAT_EPS
        sp_[2], sn[2] = s2 > _SAT_EPS, s2 < -_SAT_EPS
        return thrusts
