"""PX4's multicopter AttitudeControl: quaternion P law with roll/pitch priority, plus an
optional attitude reference model whose body rate is fed forward.

P law (PX4's, re-derived): the shortest rotation turns the body z axis onto the target's; the
remaining rotation about z is applied scaled by the yaw weight; the error quaternion times the
gains (the yaw gain divided by the weight) gives body rates; a yaw-rate setpoint is added about
the world z axis expressed in the body frame; the result is limited per axis.

Reference model (`set_ref_model_frequency`, 0 = off: the target is the setpoint itself): a
critically damped second-order model on SO(3) follows the setpoint at the natural frequency;
its attitude is the P law's target and its body rate, times the feed-forward gain, is added.
When a yaw rate is commanded (|yawspeed| > float epsilon) the heading is "unlocked": the
model's heading is slaved to the setpoint's (no differentiation of a heading that merely
follows the vehicle), its rate about world z is dropped, and the commanded yaw rate is fed
forward at unity whatever the feed-forward gain.

Quaternions (w, x, y, z) body FRD -> NED; rates [rad/s] body FRD. Pure floats, no I/O.
"""

from __future__ import annotations

import math

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]
_FLT_EPSILON = 1.1920929e-07
REF_MODEL_DAMPING = 1.0  # critically damped: no overshoot of the reference


def qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qconj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def qexp(v: Vec) -> Quat:
    """Quaternion of the rotation vector v [rad] (axis * angle)."""
    a = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if a < 1e-12:
        return (1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2])
    s = math.sin(0.5 * a) / a
    return (math.cos(0.5 * a), v[0] * s, v[1] * s, v[2] * s)


def qlog(q: Quat) -> Vec:
    """Rotation vector [rad] of a unit quaternion (shortest, |angle| <= pi)."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(n, w) / n
    return (x * k, y * k, z * k)


def world_z_in_body(q: Quat) -> Vec:
    """The NED z axis expressed in the body frame of attitude q."""
    w, x, y, z = q
    return (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z)


def heading_twist(q: Quat) -> float:
    """Heading of q as its twist about world z (q = yaw(psi) * tilt, tilt about a horizontal
    axis)."""
    return 2.0 * math.atan2(q[3], q[0])


def attitude_p_rates(q: Quat, q_sp: Quat, att_p: Vec, yaw_weight: float) -> Vec:
    """PX4's attitude P law: body rates [rad/s] turning q onto q_sp, yaw de-prioritised."""
    w, x, y, z = q
    dw, dx, dy, dz = q_sp
    ezx, ezy, ezz = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z
    edx = 2.0 * (dx * dz + dw * dy)
    edy = 2.0 * (dy * dz - dw * dx)
    edz = dw * dw - dx * dx - dy * dy + dz * dz
    cw = 1.0 + ezx * edx + ezy * edy + ezz * edz
    cx = ezy * edz - ezz * edy
    cy = ezz * edx - ezx * edz
    cz = ezx * edy - ezy * edx
    nrm = math.sqrt(cw * cw + cx * cx + cy * cy + cz * cz)
    if nrm < 1e-9 or abs(cx / nrm) > 1.0 - 1e-5 or abs(cy / nrm) > 1.0 - 1e-5:
        rw, rx, ry, rz = dw, dx, dy, dz
    else:
        cw, cx, cy, cz = cw / nrm, cx / nrm, cy / nrm, cz / nrm
        rw = cw * w - cx * x - cy * y - cz * z
        rx = cw * x + cx * w + cy * z - cz * y
        ry = cw * y - cx * z + cy * w + cz * x
        rz = cw * z + cx * y - cy * x + cz * w
    mw = rw * dw + rx * dx + ry * dy + rz * dz
    mz = rw * dz - rx * dy + ry * dx - rz * dw
    if mw < 0.0:
        mw, mz = -mw, -mz
    mw = 1.0 if mw > 1.0 else mw
    mz = -1.0 if mz < -1.0 else (1.0 if mz > 1.0 else mz)
    yw = yaw_weight
    pw = math.cos(yw * math.acos(mw))
    pz = math.sin(yw * math.asin(mz))
    qw = rw * pw - rz * pz
    qx = rx * pw + ry * pz
    qy = ry * pw - rx * pz
    qz = rz * pw + rw * pz
    ew = w * qw + x * qx + y * qy + z * qz
    ex = w * qx - x * qw - y * qz + z * qy
    ey = w * qy + x * qz - y * qw - z * qx
    ez = w * qz - x * qy + y * qx - z * qw
    sgn = 2.0 if ew >= 0.0 else -2.0
    kz = att_p[2] / yw if yw > 1e-4 else att_p[2]
    return (sgn * ex * att_p[0], sgn * ey * att_p[1], sgn * ez * kz)


class AttitudeControl:
    """Attitude controller state: gains, limits, setpoint and the reference model."""

    def __init__(self) -> None:
        self.att_p: Vec = (0.0, 0.0, 0.0)
        self.yaw_weight = 0.0
        self.rate_limit: Vec = (0.0, 0.0, 0.0)
        self.ref_freq_hz = 0.0
        self.ff_gain = 1.0
        self.q_sp: Quat = (1.0, 0.0, 0.0, 0.0)
        self.yawspeed_sp = 0.0
        self.q_ref: Quat = (1.0, 0.0, 0.0, 0.0)
        self.omega_ref: Vec = (0.0, 0.0, 0.0)

    def set_proportional_gain(self, gain: Vec, yaw_weight: float) -> None:
        """Gains (roll, pitch, yaw) [1/s] and the yaw weight in [0, 1]."""
        self.att_p = tuple(gain)
        self.yaw_weight = min(max(yaw_weight, 0.0), 1.0)

    def set_rate_limit(self, limit: Vec) -> None:
        self.rate_limit = tuple(limit)

    def set_ref_model_frequency(self, hz: float) -> None:
        """Natural frequency of the reference model [Hz]; 0 disables it."""
        self.ref_freq_hz = max(hz, 0.0)

    def set_feed_forward_gain(self, gain: float) -> None:
        """Scale of the reference model's rate feed-forward (commanded yaw rate excluded)."""
        self.ff_gain = gain

    @property
    def reference_attitude(self) -> Quat:
        return self.q_ref

    def set_attitude_setpoint(self, q_sp: Quat, yawspeed_sp: float, dt_s: float = -1.0) -> None:
        """New setpoint; dt_s <= 0 (or the model off) resets the reference onto it."""
        self.q_sp = q_sp
        self.yawspeed_sp = yawspeed_sp
        if dt_s <= 0.0 or self.ref_freq_hz <= 0.0:
            self.q_ref = q_sp
            self.omega_ref = (0.0, 0.0, 0.0)
            return
        q_ref, om = self.q_ref, self.omega_ref
        if abs(yawspeed_sp) > _FLT_EPSILON:
            # unlocked heading: slave the model's heading to the setpoint's
            d = heading_twist(q_sp) - heading_twist(q_ref)
            q_ref = qmul((math.cos(0.5 * d), 0.0, 0.0, math.sin(0.5 * d)), q_ref)
            zb = world_z_in_body(q_ref)
            k = om[0] * zb[0] + om[1] * zb[1] + om[2] * zb[2]
            om = (om[0] - k * zb[0], om[1] - k * zb[1], om[2] - k * zb[2])
        e = qlog(qmul(qconj(q_ref), q_sp))
        wn = 2.0 * math.pi * self.ref_freq_hz
        a, b = wn * wn, 2.0 * REF_MODEL_DAMPING * wn
        om = tuple(om[i] + dt_s * (a * e[i] - b * om[i]) for i in range(3))
        q_ref = qmul(q_ref, qexp((om[0] * dt_s, om[1] * dt_s, om[2] * dt_s)))
        n = math.sqrt(sum(c * c for c in q_ref))
        self.q_ref = (q_ref[0] / n, q_ref[1] / n, q_ref[2] / n, q_ref[3] / n)
        self.omega_ref = om

    def update(self, q: Quat) -> Vec:
        """Body rate setpoint [rad/s] for the current attitude q."""
        r = list(attitude_p_rates(q, self.q_ref, self.att_p, self.yaw_weight))
        if self.ref_freq_hz > 0.0:
            g = self.ff_gain
            r = [r[i] + g * self.omega_ref[i] for i in range(3)]
        ys = self.yawspeed_sp
        if ys != 0.0 and math.isfinite(ys):
            zb = world_z_in_body(q)
            r = [r[i] + zb[i] * ys for i in range(3)]
        m = self.rate_limit
        return tuple(min(max(r[i], -m[i]), m[i]) for i in range(3))
