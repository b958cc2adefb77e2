"""Hexarotor control allocation: (collective thrust, body moment) -> six rotor thrusts.

Effectiveness (the thesis's eq. 3.3 written in rotor *thrusts* T_i instead of c_f * omega_i^2):

    f  = sum_i T_i                         (along body -z)
    M1 = sum_i -y_i T_i                    (roll,  body FRD)
    M2 = sum_i  x_i T_i                    (pitch)
    M3 = sum_i  km * spin_i * T_i          (yaw; spin +1 = CCW seen from above)

derived from the rotor positions (M = r x F with F = (0, 0, -T)) rather than copied from the
printed matrix: as printed, eq. 3.3 has the pitch row's sign and the yaw signs flipped relative
to body FRD with PX4's motor spin directions, and eq. 3.4 mixes c_f- and thrust-scaled forms.
The allocation is the Moore-Penrose pseudo-inverse (eq. 3.4), so Gamma @ pinv(Gamma) = I.

Normalised torques follow PX4's control allocation: roll and pitch share one scale (the larger
RMS norm of the two allocation columns over the rotors that act on the axis, divided by
sqrt(n_nonzero / 2)), yaw is scaled by its largest allocation entry; collective thrust 1 puts
every rotor at full thrust. `torque_scale_nm` gives the physical moment of a unit normalised
torque, so a rate controller with PX4 gains sees the same loop gain as on PX4.

Desaturation is PX4's sequential desaturation (`sim_bridge.control.allocation`): with MC_AIRMODE 0
(PX4's default) the collective is only ever reduced, roll then pitch are shifted along their
own columns to fit, yaw is added with a 15 % yaw margin above full thrust and shifted to fit,
and the collective is reduced again so yaw keeps authority at full thrust; airmode 1/2 let the
collective also rise. The result reports what was delivered per axis (from the clipped rotor
commands), which the rate controller uses for integrator anti-windup.

Pure: floats and numpy at construction, plain float lists in the per-step path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from airframe.spec import Rotor, VehicleSpec
from sim_bridge.control.allocation import sequential_mix


@dataclass(frozen=True, slots=True)
class MixResult:
    """Rotor thrusts [N] in PX4 motor order and what the desaturation kept.

    rp_scale: the smaller of the delivered fractions of the roll and the pitch demand (1 =
    all; PX4 desaturates roll and pitch separately, so the two may differ); yaw_scale:
    fraction of the yaw demand delivered; thrust_norm: collective actually used (normalised,
    reduced from the demand when PX4's desaturation lowers it).
    """

    thrusts_n: list[float]
    rp_scale: float
    yaw_scale: float
    thrust_norm: float


def effectiveness_matrix(rotors: Sequence[Rotor], km_m: float) -> np.ndarray:
    """Gamma (4 x n): rows f [N], M1, M2, M3 [N m] per unit rotor thrust [N], body FRD."""
    gamma = np.zeros((4, len(rotors)))
    for i, r in enumerate(rotors):
        gamma[0, i] = 1.0
        gamma[1, i] = -r.y_m
        gamma[2, i] = r.x_m
        gamma[3, i] = km_m * r.spin
    return gamma


def allocation_matrix(gamma: np.ndarray) -> np.ndarray:
    """pinv(Gamma) (n x 4): rotor thrusts [N] for (f, M1, M2, M3) (thesis eq. 3.4)."""
    return np.linalg.pinv(gamma)


class HexaMixer:
    """Allocation with PX4-style normalisation and PX4's sequential desaturation."""

    def __init__(self, rotors: Sequence[Rotor], km_m: float, max_thrust_n: float,
                 airmode: int = 0, disable_thrust_reduction: bool = False):
        if max_thrust_n <= 0:
            raise ValueError(f"max_thrust_n must be > 0, got {max_thrust_n}")
        self.rotors = tuple(rotors)
        self.n = len(self.rotors)
        self.max_thrust_n = float(max_thrust_n)
        self.gamma = effectiveness_matrix(self.rotors, km_m)
        self.pinv = allocation_matrix(self.gamma)
        if not np.allclose(self.gamma @ self.pinv, np.eye(4), atol=1e-9):
            raise ValueError("rotor geometry cannot produce independent thrust, roll, pitch, yaw")
        per_u = self.pinv / self.max_thrust_n  # rotor command u = T / T_max per (N, N m)
        scales = []
        for axis in (1, 2):
            col = per_u[:, axis]
            n_nonzero = int(np.sum(np.abs(col) * self.max_thrust_n > 1e-6))
            scales.append(math.sqrt(float(col @ col) / (n_nonzero / 2.0)))
        rp_scale = max(scales)
        yaw_scale = float(np.max(per_u[:, 3]))
        # physical moment of a unit normalised torque [N m]
        self.torque_scale_nm = (1.0 / rp_scale, 1.0 / rp_scale, 1.0 / yaw_scale)
        self.thrust_scale_n = self.n * self.max_thrust_n
        # u-space columns for normalised inputs (plain floats for the per-step path)
        self._col_t = [float(v) * self.thrust_scale_n for v in per_u[:, 0]]
        self._col_r = [float(v) / rp_scale for v in per_u[:, 1]]
        self._col_p = [float(v) / rp_scale for v in per_u[:, 2]]
        self._col_y = [float(v) / yaw_scale for v in per_u[:, 3]]
        if min(self._col_t) <= 0:
            raise ValueError("every rotor must contribute positive collective thrust")
        # normalised effectiveness: (collective, roll, pitch, yaw) delivered by rotor commands
        cols = np.array([self._col_t, self._col_r, self._col_p, self._col_y]).T
        self._rows = [list(map(float, r)) for r in np.linalg.pinv(cols)]
        uniform = max(self._col_t) - min(self._col_t) < 1e-12
        self._uniform_c = self._col_t[0] if uniform else None
        self._rp_cols = list(zip(self._col_r, self._col_p, strict=True))
        # six-rotor unrolled fast path (`mix_unsaturated`): the columns as flat tuples
        self._fast6 = (uniform and self.n == 6)
        self._r6 = tuple(self._col_r)
        self._p6 = tuple(self._col_p)
        self._y6 = tuple(self._col_y)
        self.airmode = int(airmode)  # PX4 MC_AIRMODE: 0 off, 1 roll/pitch, 2 roll/pitch/yaw
        self.disable_thrust_reduction = bool(disable_thrust_reduction)

    @classmethod
    def from_spec(cls, spec: VehicleSpec) -> HexaMixer:
        """Mixer for a vehicle spec's rotors, moment ratio and max thrust."""
        return cls(spec.rotors, spec.km_m, spec.max_thrust_n)

    # -- per-step entry points
    def mix_normalized(
        self, roll: float, pitch: float, yaw: float, thrust_norm: float
    ) -> MixResult:
        """Normalised torques (PX4 units, about [-1, 1]) and collective [0, 1] -> thrusts."""
        return MixResult(*self.mix_normalized_tuple(roll, pitch, yaw, thrust_norm))

    def mix_normalized_tuple(
        self, roll: float, pitch: float, yaw: float, thrust_norm: float
    ) -> tuple[list[float], float, float, float]:
        """As mix_normalized, as a plain tuple (thrusts_n, rp_scale, yaw_scale, thrust_norm)
        for the per-step path. rp_scale is the smaller delivered fraction of roll and pitch."""
        thrusts, (t, r, p, y) = self.mix_axes(roll, pitch, yaw, thrust_norm)
        fr = r / roll if abs(roll) > 1e-9 else 1.0
        fp = p / pitch if abs(pitch) > 1e-9 else 1.0
        fy = y / yaw if abs(yaw) > 1e-9 else 1.0
        # fractions in [0, 1]: a fully desaturated axis may come back as -1e-15 from rounding
        rp = max(0.0, min(fr, fp, 1.0))
        return thrusts, rp, (0.0 if fy < 0.0 else (1.0 if fy > 1.0 else fy)), t

    def mix_axes(
        self, roll: float, pitch: float, yaw: float, thrust_norm: float
    ) -> tuple[list[float], tuple[float, float, float, float]]:
        """PX4's sequential desaturation (MC_AIRMODE in `airmode`, thrust reduction unless
        `disable_thrust_reduction`) -> (rotor thrusts [N], delivered (collective, roll,
        pitch, yaw) in normalised units, from the clipped rotor commands)."""
        m = self.max_thrust_n
        if self._uniform_c is not None:
            # fast path: nothing saturates -> the plain allocation (same result as below)
            tc = thrust_norm * self._uniform_c
            u_rp = [tc + (roll * r + pitch * p) for r, p in self._rp_cols]
            if min(u_rp) >= 0.0 and max(u_rp) <= 1.0:
                u = [a + yaw * y for a, y in zip(u_rp, self._col_y, strict=False)]
                if min(u) >= 0.0 and max(u) <= 1.0:
                    return [a * m for a in u], (thrust_norm, roll, pitch, yaw)
        base = [thrust_norm * c for c in self._col_t]
        u, shift = sequential_mix(self._col_t, self._col_r, self._col_p, self._col_y, base,
                                  roll, pitch, yaw, self.airmode,
                                  not self.disable_thrust_reduction, clip=False)
        if min(u) >= 0.0 and max(u) <= 1.0:
            # within range: delivered = demand + the shift along each axis' column
            return [a * m for a in u], (thrust_norm + shift[0], roll + shift[1],
                                        pitch + shift[2], yaw + shift[3])
        u = [0.0 if a < 0.0 else (1.0 if a > 1.0 else a) for a in u]
        rt, rr, rp, ry = self._rows
        delivered = (sum(a * b for a, b in zip(rt, u, strict=True)),
                     sum(a * b for a, b in zip(rr, u, strict=True)),
                     sum(a * b for a, b in zip(rp, u, strict=True)),
                     sum(a * b for a, b in zip(ry, u, strict=True)))
        return [a * m for a in u], delivered

    def mix_unsaturated(
        self, roll: float, pitch: float, yaw: float, thrust_norm: float
    ) -> list[float] | None:
        """Rotor thrusts [N] when no rotor saturates at any desaturation stage (then
        delivered = demanded on every axis), else None: the common case of `mix_axes`,
        unrolled for six rotors with the same arithmetic in the same order, so the result is
        bit-identical to `mix_axes`'s (tests/test_sim_perf_equivalence.py). None also for
        other rotor counts, a non-uniform collective column or non-finite inputs."""
        if not self._fast6:
            return None
        tc = thrust_norm * self._uniform_c
        r0, r1, r2, r3, r4, r5 = self._r6
        p0, p1, p2, p3, p4, p5 = self._p6
        a0 = tc + (roll * r0 + pitch * p0)
        a1 = tc + (roll * r1 + pitch * p1)
        a2 = tc + (roll * r2 + pitch * p2)
        a3 = tc + (roll * r3 + pitch * p3)
        a4 = tc + (roll * r4 + pitch * p4)
        a5 = tc + (roll * r5 + pitch * p5)
        if not (0.0 <= a0 <= 1.0 and 0.0 <= a1 <= 1.0 and 0.0 <= a2 <= 1.0
                and 0.0 <= a3 <= 1.0 and 0.0 <= a4 <= 1.0 and 0.0 <= a5 <= 1.0):
            return None
        y0, y1, y2, y3, y4, y5 = self._y6
        a0 += yaw * y0
        a1 += yaw * y1
        a2 += yaw * y2
        a3 += yaw * y3
        a4 += yaw * y4
        a5 += yaw * y5
        if not (0.0 <= a0 <= 1.0 and 0.0 <= a1 <= 1.0 and 0.0 <= a2 <= 1.0
                and 0.0 <= a3 <= 1.0 and 0.0 <= a4 <= 1.0 and 0.0 <= a5 <= 1.0):
            return None
        m = self.max_thrust_n
        return [a0 * m, a1 * m, a2 * m, a3 * m, a4 * m, a5 * m]

    def mix_physical(
        self, thrust_n: float, mx_nm: float, my_nm: float, mz_nm: float
    ) -> MixResult:
        """Collective thrust [N] and body moment FRD [N m] -> rotor thrusts (same policy)."""
        sr, sp, sy = self.torque_scale_nm
        return self.mix_normalized(mx_nm / sr, my_nm / sp, mz_nm / sy,
                                   thrust_n / self.thrust_scale_n)

    def wrench(self, thrusts_n: Sequence[float]) -> tuple[float, float, float, float]:
        """(f [N], M1, M2, M3 [N m]) produced by rotor thrusts (Gamma @ T)."""
        f, m1, m2, m3 = (self.gamma @ np.asarray(thrusts_n, dtype=float)).tolist()
        return f, m1, m2, m3
