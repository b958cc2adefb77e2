"""PX4-like multicopter inner loops: position -> velocity -> thrust vector -> attitude -> rates.

Structure and anti-windup follow PX4's PositionControl, AttitudeControl and RateControl
libraries (re-derived here, not copied); every gain and limit is a PX4 parameter read from a
ParamSet (`CascadeGains.from_params`):

- position P (MPC_XY_P, MPC_Z_P) -> velocity setpoint, horizontal speed limited to
  MPC_XY_VEL_MAX giving the position correction priority over the feed-forward, vertical to
  MPC_Z_VEL_MAX_UP / MPC_Z_VEL_MAX_DN;
- velocity PID in acceleration units (MPC_*_VEL_{P,I,D}_ACC), D on the low-passed velocity
  derivative (MPC_VELD_LP), plus acceleration feed-forward;
- acceleration -> thrust vector with the hover thrust (estimated online, MPC_USE_HTE),
  horizontal/vertical decoupled, tilt limited to MPC_TILTMAX_AIR, collective within
  [MPC_THR_MIN, MPC_THR_MAX] with vertical priority and a horizontal margin MPC_THR_XY_MARG;
  vertical integrator frozen at a thrust limit, horizontal tracking anti-reset-windup;
- thrust vector + yaw -> attitude setpoint; quaternion attitude P (MC_ROLL_P, MC_PITCH_P,
  MC_YAW_P) with roll/pitch priority by the yaw weight MC_YAW_WEIGHT, rate limits MC_*RATE_MAX;
- body-rate PID (MC_*RATE_{P,I,D,K}), D on the low-passed angular acceleration
  (IMU_DGYRO_CUTOFF), integrator limits MC_*_INT_LIM, integrator gain reduced for large errors,
  frozen in the direction the mixer saturated, and not integrating while landed;
- normalised torque + collective -> HexaMixer.

Rates: the caller runs `update_position` at the outer rate (SimCore: 100 Hz), `update_attitude`
at the attitude rate (200 Hz) and `update_rates` every physics step (400 Hz). Everything is
plain float arithmetic on tuples. Pure: no I/O, no simulator imports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from airframe.param_meta import PARAM_META
from airframe.params import ParamSet
from contract.frames import Quat, Vec, attitude_from_body_z
from sim_bridge.mixer import HexaMixer

GRAVITY_M_S2 = 9.80665
_I_FACTOR_RATE_RAD_S = math.radians(400.0)  # PX4: integrator gain fades out for large errors
HOVER_ESTIMATE_TAU_S = 2.0  # convergence time of the hover-thrust estimator (PX4's converges
# in a few seconds)


def param_value(params: ParamSet, name: str) -> float:
    """Value of a PX4 parameter: from `params`, else PX4's firmware default (param_meta)."""
    if name in params:
        return float(params.get(name))
    meta = PARAM_META.get(name)
    if meta is None:
        raise KeyError(f"parameter {name!r} is neither in the parameter set nor in param_meta")
    return float(meta.default)


@dataclass(frozen=True, slots=True)
class CascadeGains:
    """Gains and limits of the cascade in SI units / radians (built from PX4 parameters)."""

    pos_p: Vec
    vel_p: Vec
    vel_i: Vec
    vel_d: Vec
    vel_max_xy: float
    vel_max_up: float
    vel_max_down: float
    veld_lp_hz: float
    tilt_max_rad: float
    thr_min: float
    thr_max: float
    thr_xy_margin: float
    use_hover_estimate: bool
    thr_hover_param: float
    att_p: Vec
    yaw_weight: float
    rate_max: Vec
    rate_p: Vec
    rate_i: Vec
    rate_d: Vec
    rate_int_lim: Vec
    dgyro_cutoff_hz: float

    @classmethod
    def from_params(cls, params: ParamSet) -> CascadeGains:
        """Read every gain and limit from PX4 parameter names (degrees converted to radians)."""

        def p(name: str) -> float:
            return param_value(params, name)

        k = (p("MC_ROLLRATE_K"), p("MC_PITCHRATE_K"), p("MC_YAWRATE_K"))
        return cls(
            pos_p=(p("MPC_XY_P"), p("MPC_XY_P"), p("MPC_Z_P")),
            vel_p=(p("MPC_XY_VEL_P_ACC"), p("MPC_XY_VEL_P_ACC"), p("MPC_Z_VEL_P_ACC")),
            vel_i=(p("MPC_XY_VEL_I_ACC"), p("MPC_XY_VEL_I_ACC"), p("MPC_Z_VEL_I_ACC")),
            vel_d=(p("MPC_XY_VEL_D_ACC"), p("MPC_XY_VEL_D_ACC"), p("MPC_Z_VEL_D_ACC")),
            vel_max_xy=p("MPC_XY_VEL_MAX"),
            vel_max_up=p("MPC_Z_VEL_MAX_UP"),
            vel_max_down=p("MPC_Z_VEL_MAX_DN"),
            veld_lp_hz=p("MPC_VELD_LP"),
            tilt_max_rad=math.radians(p("MPC_TILTMAX_AIR")),
            thr_min=p("MPC_THR_MIN"),
            thr_max=p("MPC_THR_MAX"),
            thr_xy_margin=p("MPC_THR_XY_MARG"),
            use_hover_estimate=p("MPC_USE_HTE") >= 0.5,
            thr_hover_param=p("MPC_THR_HOVER"),
            att_p=(p("MC_ROLL_P"), p("MC_PITCH_P"), p("MC_YAW_P")),
            yaw_weight=min(max(p("MC_YAW_WEIGHT"), 0.0), 1.0),
            rate_max=(math.radians(p("MC_ROLLRATE_MAX")), math.radians(p("MC_PITCHRATE_MAX")),
                      math.radians(p("MC_YAWRATE_MAX"))),
            rate_p=(k[0] * p("MC_ROLLRATE_P"), k[1] * p("MC_PITCHRATE_P"),
                    k[2] * p("MC_YAWRATE_P")),
            rate_i=(k[0] * p("MC_ROLLRATE_I"), k[1] * p("MC_PITCHRATE_I"),
                    k[2] * p("MC_YAWRATE_I")),
            rate_d=(k[0] * p("MC_ROLLRATE_D"), k[1] * p("MC_PITCHRATE_D"),
                    k[2] * p("MC_YAWRATE_D")),
            rate_int_lim=(p("MC_RR_INT_LIM"), p("MC_PR_INT_LIM"), p("MC_YR_INT_LIM")),
            dgyro_cutoff_hz=p("IMU_DGYRO_CUTOFF"),
        )


def _lp_alpha(cutoff_hz: float, dt_s: float) -> float:
    """First-order low-pass blend factor for a cutoff [Hz] at sample time dt (1 = no filter)."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (dt_s + rc)


def limit_xy_priority(v0x: float, v0y: float, v1x: float, v1y: float,
                      vmax: float) -> tuple[float, float]:
    """v0 + s * v1 with the largest s in [0, 1] keeping the norm <= vmax; v0 alone is clipped.

    PX4's priority rule for horizontal velocity: the position-error correction v0 comes first,
    the feed-forward v1 gets what is left.
    """
    sx, sy = v0x + v1x, v0y + v1y
    if sx * sx + sy * sy <= vmax * vmax:
        return sx, sy
    n0 = math.hypot(v0x, v0y)
    if n0 >= vmax:
        return v0x / n0 * vmax, v0y / n0 * vmax
    # |v0 + s v1| = vmax, s in [0, 1]: a s^2 + b s + c = 0
    a = v1x * v1x + v1y * v1y
    b = 2.0 * (v0x * v1x + v0y * v1y)
    c = n0 * n0 - vmax * vmax
    s = (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
    return v0x + s * v1x, v0y + s * v1y


class Cascade:
    """State (integrators, filters) and loops of the PX4-like controller for one vehicle."""

    def __init__(self, mixer: HexaMixer, params: ParamSet, hover_thrust_model: float):
        """hover_thrust_model: normalised collective that balances gravity in still air, the
        hover-thrust estimator's starting value (what a previous flight would have learnt)."""
        self.mixer = mixer
        self.hover_thrust_model = hover_thrust_model
        self.hover_thrust_estimate = hover_thrust_model
        self._dgyro_dt = -1.0
        self._dgyro_alpha = 1.0
        self.set_params(params)
        self.reset()

    def set_params(self, params: ParamSet) -> None:
        """Re-read gains and limits (takes effect at the next update)."""
        self.gains = CascadeGains.from_params(params)
        self._dgyro_dt = -1.0
        self._veld_dt = -1.0
        self._veld_alpha = 1.0
        self._cos_tilt_max = math.cos(self.gains.tilt_max_rad)

    @property
    def hover_thrust(self) -> float:
        """Normalised hover thrust the acceleration-to-thrust mapping uses: the estimate with
        MPC_USE_HTE = 1 (PX4 default), else MPC_THR_HOVER."""
        g = self.gains
        return self.hover_thrust_estimate if g.use_hover_estimate else g.thr_hover_param

    def update_hover_estimate(self, dt_s: float, acc_down_m_s2: float, landed: bool) -> None:
        """Hover-thrust estimator (PX4 MPC_USE_HTE): from the vertical thrust setpoint and the
        measured vertical acceleration [m/s^2, NED, without gravity], the collective that would
        hold altitude, low-passed with HOVER_ESTIMATE_TAU_S. The vertical integrator is
        shifted so the thrust stays continuous when the estimate moves (as PX4 does)."""
        if landed or not self.gains.use_hover_estimate or dt_s <= 0.0:
            return
        tz = -self.thrust_sp[2]
        denom = 1.0 - acc_down_m_s2 / GRAVITY_M_S2
        if tz <= 0.0 or denom < 0.5 or denom > 1.5:
            return
        measured = tz / denom
        old = self.hover_thrust_estimate
        new = old + (measured - old) * min(dt_s / HOVER_ESTIMATE_TAU_S, 1.0)
        lo, hi = self.gains.thr_min, self.gains.thr_max
        new = lo if new < lo else (hi if new > hi else new)
        if new != old:
            az = self.acc_sp[2]
            az_new = GRAVITY_M_S2 * (old / new * (az / GRAVITY_M_S2 - 1.0) + 1.0)
            self.vel_int[2] += az_new - az
            self.hover_thrust_estimate = new

    def reset(self) -> None:
        """Zero all integrators and filter states."""
        self.vel_int = [0.0, 0.0, 0.0]
        self.rate_int = [0.0, 0.0, 0.0]
        self._vel_prev: Vec | None = None
        self.vel_dot = [0.0, 0.0, 0.0]
        self._rate_prev: Vec | None = None
        self._ang_acc = [0.0, 0.0, 0.0]
        self._sat_pos = [False, False, False]
        self._sat_neg = [False, False, False]
        self.vel_sp: Vec = (0.0, 0.0, 0.0)
        self.acc_sp: Vec = (0.0, 0.0, 0.0)
        self.thrust_sp: Vec = (0.0, 0.0, 0.0)

    def reset_velocity_integrators(self) -> None:
        """Zero the velocity integrators (e.g. while landed)."""
        self.vel_int = [0.0, 0.0, 0.0]

    # -- outer loops ----------------------------------------------------------------------
    def update_position(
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
        """Position (or pure velocity when pos_sp is None) control -> (attitude sp, thrust).

        Frames: NED [m, m/s, m/s^2]; vel_ff is the velocity setpoint itself when pos_sp is
        None. Returns the attitude setpoint quaternion and the normalised collective [0, 1].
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

        # position P -> velocity setpoint with PX4's priorities and limits
        if pos_sp is not None:
            c0 = g.pos_p[0] * (pos_sp[0] - pos[0])
            c1 = g.pos_p[1] * (pos_sp[1] - pos[1])
            c2 = g.pos_p[2] * (pos_sp[2] - pos[2])
        else:
            c0 = c1 = c2 = 0.0
        f0, f1, f2 = vel_ff if vel_ff is not None else (0.0, 0.0, 0.0)
        vx, vy = c0 + f0, c1 + f1
        if vx * vx + vy * vy > g.vel_max_xy * g.vel_max_xy:
            vx, vy = limit_xy_priority(c0, c1, f0, f1, g.vel_max_xy)
        vz = c2 + f2
        if vz < -g.vel_max_up:
            vz = -g.vel_max_up
        elif vz > g.vel_max_down:
            vz = g.vel_max_down
        self.vel_sp = (vx, vy, vz)

        if landed:
            self.reset_velocity_integrators()

        # velocity PID -> acceleration setpoint
        e0, e1, e2 = vx - vel[0], vy - vel[1], vz - vel[2]
        vi = self.vel_int
        vd = self.vel_dot
        ax = g.vel_p[0] * e0 + vi[0] - g.vel_d[0] * vd[0]
        ay = g.vel_p[1] * e1 + vi[1] - g.vel_d[1] * vd[1]
        az = g.vel_p[2] * e2 + vi[2] - g.vel_d[2] * vd[2]
        if acc_ff is not None:
            ax += acc_ff[0]
            ay += acc_ff[1]
            az += acc_ff[2]
        self.acc_sp = (ax, ay, az)

        # acceleration -> thrust vector (normalised, NED), horizontal/vertical decoupled
        hover = self.hover_thrust
        bzx, bzy, bzz = -ax, -ay, GRAVITY_M_S2
        n = math.sqrt(bzx * bzx + bzy * bzy + bzz * bzz)
        bzx, bzy, bzz = bzx / n, bzy / n, bzz / n
        if bzz < self._cos_tilt_max:
            h = math.hypot(bzx, bzy)
            s = math.sin(g.tilt_max_rad) / h
            bzx, bzy, bzz = bzx * s, bzy * s, math.cos(g.tilt_max_rad)
        thrust_ned_z = az * (hover / GRAVITY_M_S2) - hover
        collective = thrust_ned_z / bzz
        if collective > -g.thr_min:
            collective = -g.thr_min
        tx, ty, tz = bzx * collective, bzy * collective, bzz * collective

        # vertical integrator anti-windup at the thrust limits
        if (tz >= -g.thr_min and e2 >= 0.0) or (tz <= -g.thr_max and e2 <= 0.0):
            e2 = 0.0
        # vertical priority with a horizontal margin
        txy = math.hypot(tx, ty)
        thr_max2 = g.thr_max * g.thr_max
        margin = min(txy, g.thr_xy_margin)
        tz_min = -math.sqrt(max(thr_max2 - margin * margin, 0.0))
        if tz < tz_min:
            tz = tz_min
        txy_max = math.sqrt(max(thr_max2 - tz * tz, 0.0))
        if txy > txy_max:
            tx, ty = tx / txy * txy_max, ty / txy * txy_max
        # horizontal tracking anti-reset-windup (gain 2 / P)
        scale = GRAVITY_M_S2 / hover
        px, py = tx * scale, ty * scale
        if ax * ax + ay * ay > px * px + py * py:
            arw = 2.0 / g.vel_p[0] if g.vel_p[0] > 0 else 0.0
            e0 -= arw * (ax - px)
            e1 -= arw * (ay - py)
        if not landed:
            vi[0] += g.vel_i[0] * e0 * dt_s
            vi[1] += g.vel_i[1] * e1 * dt_s
            vi[2] += g.vel_i[2] * e2 * dt_s
            if vi[2] > GRAVITY_M_S2:
                vi[2] = GRAVITY_M_S2
            elif vi[2] < -GRAVITY_M_S2:
                vi[2] = -GRAVITY_M_S2
        self.thrust_sp = (tx, ty, tz)

        tn = math.sqrt(tx * tx + ty * ty + tz * tz)
        if tn > 1e-9:
            body_z = (-tx / tn, -ty / tn, -tz / tn)
        else:
            body_z = (0.0, 0.0, 1.0)
        return attitude_from_body_z(body_z, yaw_sp_rad), tn

    # -- attitude ---------------------------------------------------------------------------
    def update_attitude(self, q: Quat, q_sp: Quat, yaw_rate_ff_rad_s: float = 0.0) -> Vec:
        """Quaternion attitude P with roll/pitch priority -> body rate setpoint [rad/s].

        As PX4: the reduced attitude turns the body z axis onto the desired one by the
        shortest rotation; the remaining yaw rotation is applied scaled by MC_YAW_WEIGHT; the
        error quaternion times the gains (yaw gain divided by the weight) gives the rates,
        plus the yaw-rate feed-forward about the world z axis, limited to MC_*RATE_MAX.
        (Quaternion products written out: this runs at 200 Hz in Python.)
        """
        g = self.gains
        w, x, y, z = q
        dw, dx, dy, dz = q_sp
        # body z axes in NED
        ezx, ezy, ezz = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z
        edx = 2.0 * (dx * dz + dw * dy)
        edy = 2.0 * (dy * dz - dw * dx)
        edz = dw * dw - dx * dx - dy * dy + dz * dz
        # shortest rotation e_z -> e_z_d (world frame)
        cw = 1.0 + ezx * edx + ezy * edy + ezz * edz
        cx = ezy * edz - ezz * edy
        cy = ezz * edx - ezx * edz
        cz = ezx * edy - ezy * edx
        nrm = math.sqrt(cw * cw + cx * cx + cy * cy + cz * cz)
        if nrm < 1e-9 or abs(cx / nrm) > 1.0 - 1e-5 or abs(cy / nrm) > 1.0 - 1e-5:
            rw, rx, ry, rz = dw, dx, dy, dz
        else:
            cw, cx, cy, cz = cw / nrm, cx / nrm, cy / nrm, cz / nrm
            # q_red = c * q
            rw = cw * w - cx * x - cy * y - cz * z
            rx = cw * x + cx * w + cy * z - cz * y
            ry = cw * y - cx * z + cy * w + cz * x
            rz = cw * z + cx * y - cy * x + cz * w
        # q_mix = conj(q_red) * q_sp
        mw = rw * dw + rx * dx + ry * dy + rz * dz
        mz = rw * dz - rx * dy + ry * dx - rz * dw
        if mw < 0.0:
            mw, mz = -mw, -mz
        mw = 1.0 if mw > 1.0 else mw
        mz = -1.0 if mz < -1.0 else (1.0 if mz > 1.0 else mz)
        yw = g.yaw_weight
        pw = math.cos(yw * math.acos(mw))
        pz = math.sin(yw * math.asin(mz))
        # q_d = q_red * (pw, 0, 0, pz)
        qw = rw * pw - rz * pz
        qx = rx * pw + ry * pz
        qy = ry * pw - rx * pz
        qz = rz * pw + rw * pz
        # q_e = conj(q) * q_d
        ew = w * qw + x * qx + y * qy + z * qz
        ex = w * qx - x * qw - y * qz + z * qy
        ey = w * qy + x * qz - y * qw - z * qx
        ez = w * qz - x * qy + y * qx - z * qw
        sgn = 2.0 if ew >= 0.0 else -2.0
        kz = g.att_p[2] / yw if yw > 1e-4 else g.att_p[2]
        r0 = sgn * ex * g.att_p[0]
        r1 = sgn * ey * g.att_p[1]
        r2 = sgn * ez * kz
        if yaw_rate_ff_rad_s != 0.0:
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

    # -- rates ------------------------------------------------------------------------------
    def rate_torque(self, dt_s: float, rates: Vec, rate_sp: Vec, landed: bool) -> Vec:
        """Body-rate PID -> normalised torque (roll, pitch, yaw) in PX4 units."""
        g = self.gains
        acc = self._ang_acc
        prev = self._rate_prev
        p0, p1, p2 = rates
        if prev is not None and dt_s > 0.0:
            a = self._dgyro_alpha if self._dgyro_dt == dt_s else self._set_dgyro_alpha(dt_s)
            acc[0] += a * ((p0 - prev[0]) / dt_s - acc[0])
            acc[1] += a * ((p1 - prev[1]) / dt_s - acc[1])
            acc[2] += a * ((p2 - prev[2]) / dt_s - acc[2])
        self._rate_prev = rates
        ri = self.rate_int
        kp, kd = g.rate_p, g.rate_d
        e0 = rate_sp[0] - p0
        e1 = rate_sp[1] - p1
        e2 = rate_sp[2] - p2
        out = (kp[0] * e0 + ri[0] - kd[0] * acc[0],
               kp[1] * e1 + ri[1] - kd[1] * acc[1],
               kp[2] * e2 + ri[2] - kd[2] * acc[2])
        if not landed:
            ki, lim = g.rate_i, g.rate_int_lim
            sp_, sn = self._sat_pos, self._sat_neg
            c = 1.0 / _I_FACTOR_RATE_RAD_S
            if not ((sp_[0] and e0 > 0.0) or (sn[0] and e0 < 0.0)):
                f = 1.0 - (e0 * c) * (e0 * c)
                if f > 0.0:
                    v = ri[0] + f * ki[0] * e0 * dt_s
                    m = lim[0]
                    ri[0] = -m if v < -m else (m if v > m else v)
            if not ((sp_[1] and e1 > 0.0) or (sn[1] and e1 < 0.0)):
                f = 1.0 - (e1 * c) * (e1 * c)
                if f > 0.0:
                    v = ri[1] + f * ki[1] * e1 * dt_s
                    m = lim[1]
                    ri[1] = -m if v < -m else (m if v > m else v)
            if not ((sp_[2] and e2 > 0.0) or (sn[2] and e2 < 0.0)):
                f = 1.0 - (e2 * c) * (e2 * c)
                if f > 0.0:
                    v = ri[2] + f * ki[2] * e2 * dt_s
                    m = lim[2]
                    ri[2] = -m if v < -m else (m if v > m else v)
        return out

    def _set_dgyro_alpha(self, dt_s: float) -> float:
        self._dgyro_dt = dt_s
        self._dgyro_alpha = _lp_alpha(self.gains.dgyro_cutoff_hz, dt_s)
        return self._dgyro_alpha

    def update_rates(
        self, dt_s: float, rates: Vec, rate_sp: Vec, thrust_norm: float, landed: bool
    ) -> list[float]:
        """Rate loop + mixer: rotor thrusts [N] for a rate setpoint and collective [0, 1]."""
        tr, tp, ty = self.rate_torque(dt_s, rates, rate_sp, landed)
        thrusts, rp_s, yaw_s, _ = self.mixer.mix_normalized_tuple(tr, tp, ty, thrust_norm)
        # directions the mixer could not deliver: no further integration that way
        sp_, sn = self._sat_pos, self._sat_neg
        if rp_s < 1.0:
            sp_[0], sn[0], sp_[1], sn[1] = tr > 0.0, tr < 0.0, tp > 0.0, tp < 0.0
        else:
            sp_[0] = sn[0] = sp_[1] = sn[1] = False
        if yaw_s < 1.0:
            sp_[2], sn[2] = ty > 0.0, ty < 0.0
        else:
            sp_[2] = sn[2] = False
        return thrusts
