"""PX4's multicopter control allocation: pseudo-inverse and sequential desaturation.

Axes in PX4's order: roll, pitch, yaw torque, then thrust x, y, z (body FRD, z down, so an
upward thrust is negative). Effectiveness B (6 x n) maps actuator setpoints to those axes; the
pseudo-inverse allocation is u = pinv(B) @ control.

Sequential desaturation (behaviour as PX4's tests pin it down; written here from that):
`desaturate` shifts u along one allocation column by the sum of the most negative and most
positive gains that would bring each out-of-range actuator back to its limit, then once more
by half of the recomputed sum. The order, by MC_AIRMODE:

- 0 (disabled): thrust + roll + pitch; thrust only reduced; then roll, then pitch shifted;
  then yaw added and shifted with an upper limit raised by the yaw margin (15 % of the range)
  so yaw keeps some authority at full thrust, then thrust reduced again to fit;
- 1 (roll/pitch): thrust + roll + pitch with the thrust shifted either way; yaw as above;
- 2 (roll/pitch/yaw): everything mixed, thrust shifted either way, then yaw, then thrust.

With thrust reduction disabled, thrust is never shifted and the yaw margin is not used: the
attitude axes get only what is left above the commanded thrust. The result is clipped to the
actuator range.

Pure: numpy at construction only, plain float lists per call.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

FLT_EPSILON = 1.1920929e-07
MINIMUM_YAW_MARGIN = 0.15
ROLL, PITCH, YAW, THRUST_X, THRUST_Y, THRUST_Z = range(6)


def rotor_effectiveness(positions: Sequence[Sequence[float]], axes: Sequence[Sequence[float]],
                        thrust_coefs: Sequence[float], moment_ratios: Sequence[float],
                        n_actuators: int | None = None) -> np.ndarray:
    """B (6 x n) for rotors: thrust = c * axis, torque = c * (position x axis) - c * km * axis
    (km > 0 for a rotor whose drag torque turns the body positively about -axis)."""
    n = n_actuators or len(positions)
    b = np.zeros((6, n))
    for i, (p, a, c, km) in enumerate(zip(positions, axes, thrust_coefs, moment_ratios,
                                          strict=True)):
        a = np.asarray(a, dtype=float)
        a = a / np.linalg.norm(a)
        thrust = c * a
        torque = c * np.cross(np.asarray(p, dtype=float), a) - c * km * a
        b[0:3, i] = torque
        b[3:6, i] = thrust
    return b


def desaturation_gain(u: list[float], vec: Sequence[float], lo: float, hi: float) -> float:
    """Sum of the most negative and the most positive shift along vec that would bring each
    actuator outside [lo, hi] back to the limit it crossed (0 when none is outside)."""
    k_min = 0.0
    k_max = 0.0
    for a, v in zip(u, vec, strict=False):
        if -FLT_EPSILON < v < FLT_EPSILON:
            continue
        if a < lo:
            k = (lo - a) / v
        elif a > hi:
            k = (hi - a) / v
        else:
            continue
        if k < k_min:
            k_min = k
        if k > k_max:
            k_max = k
    return k_min + k_max


def desaturate(u: list[float], vec: Sequence[float], lo: float, hi: float,
               sign: int = 0) -> float:
    """Shift u in place along vec (two passes, the second at half gain); sign -1 allows only
    negative shifts, +1 only positive, 0 both. Returns the total shift applied."""
    total = 0.0
    for factor in (1.0, 0.5):
        if min(u) >= lo and max(u) <= hi:  # nothing outside: no shift (the common case)
            break
        g = factor * desaturation_gain(u, vec, lo, hi)
        if (sign < 0 and g > 0.0) or (sign > 0 and g < 0.0):
            g = 0.0
        if g == 0.0:
            break
        u[:] = [a + g * v for a, v in zip(u, vec, strict=False)]
        total += g
    return total


def sequential_mix(t_col: Sequence[float], r_col: Sequence[float], p_col: Sequence[float],
                   y_col: Sequence[float], base: list[float], roll: float, pitch: float,
                   yaw: float, airmode: int = 0, reduce_thrust: bool = True,
                   lo: float = 0.0, hi: float = 1.0, clip: bool = True
                   ) -> tuple[list[float], list[float]]:
    """Sequential desaturation of `base` (the thrust part of u) plus roll,
    pitch and yaw along their columns; t_col is u per unit *upward* thrust.

    Returns (u, shifts [thrust, roll, pitch, yaw] applied along each column); u is clipped
    to [lo, hi] unless clip is False.
    """
    shift = [0.0, 0.0, 0.0, 0.0]
    u_rp = [b + (roll * r + pitch * p) for b, r, p in zip(base, r_col, p_col, strict=False)]
    if min(u_rp) >= lo and max(u_rp) <= hi:
        u = [a + yaw * y for a, y in zip(u_rp, y_col, strict=False)] if yaw != 0.0 else u_rp
        if min(u) >= lo and max(u) <= hi:
            return u, shift  # nothing saturates at any stage: the plain pseudo-inverse
    with_yaw = airmode >= 2
    u = [a + yaw * y for a, y in zip(u_rp, y_col, strict=False)] if with_yaw else u_rp
    if airmode == 0:
        if reduce_thrust:
            shift[0] += desaturate(u, t_col, lo, hi, -1)
        shift[1] += desaturate(u, r_col, lo, hi)
        shift[2] += desaturate(u, p_col, lo, hi)
    else:
        shift[0] += desaturate(u, t_col, lo, hi)
    if not with_yaw and yaw != 0.0:
        u = [a + yaw * y for a, y in zip(u, y_col, strict=False)]
    hi_yaw = hi + (hi - lo) * MINIMUM_YAW_MARGIN if reduce_thrust else hi
    shift[3] += desaturate(u, y_col, lo, hi_yaw)
    if reduce_thrust:
        shift[0] += desaturate(u, t_col, lo, hi, -1 if airmode < 2 else 0)
    if clip:
        u = [lo if a < lo else (hi if a > hi else a) for a in u]
    return u, shift


class ControlAllocationPseudoInverse:
    """u = trim + pinv(B) @ (control - B @ trim) for an arbitrary effectiveness matrix."""

    def __init__(self) -> None:
        self.set_effectiveness_matrix(np.zeros((6, 16)))

    def set_effectiveness_matrix(self, b: np.ndarray, trim: np.ndarray | None = None) -> None:
        self.b = np.asarray(b, dtype=float)
        self.n = self.b.shape[1]
        self.trim = np.zeros(self.n) if trim is None else np.asarray(trim, dtype=float)
        self.mix = np.linalg.pinv(self.b)
        self.control_sp = np.zeros(6)
        self.actuator_sp = np.zeros(self.n)

    def set_control_setpoint(self, control: Sequence[float]) -> None:
        self.control_sp = np.asarray(control, dtype=float)

    def allocate(self) -> None:
        control_trim = self.b @ self.trim
        self.actuator_sp = self.trim + self.mix @ (self.control_sp - control_trim)

    @property
    def allocated_control(self) -> np.ndarray:
        return self.b @ self.actuator_sp


class ControlAllocationSequentialDesaturation(ControlAllocationPseudoInverse):
    """Pseudo-inverse plus PX4's sequential desaturation (actuators in [0, 1])."""

    def __init__(self, airmode: int = 0, disable_thrust_reduction: bool = False) -> None:
        super().__init__()
        self.airmode = airmode
        self.disable_thrust_reduction = disable_thrust_reduction

    def allocate(self) -> None:
        c = self.control_sp
        m = self.mix
        cols = [m[:, k].tolist() for k in range(6)]
        base = (m[:, THRUST_X] * c[THRUST_X] + m[:, THRUST_Y] * c[THRUST_Y]
                + m[:, THRUST_Z] * c[THRUST_Z]).tolist()
        up = [-v for v in cols[THRUST_Z]]
        u, _ = sequential_mix(up, cols[ROLL], cols[PITCH], cols[YAW], base, float(c[ROLL]),
                              float(c[PITCH]), float(c[YAW]), self.airmode,
                              not self.disable_thrust_reduction)
        self.actuator_sp = np.asarray(u)
