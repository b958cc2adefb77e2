"""PX4's multicopter rate controller and its adaptive gain compression (behaviour re-derived).

RateControl: torque = P * e + integral - D * angular acceleration + FF * rate setpoint (e =
rate setpoint - rate, body FRD [rad/s], torque normalised); the integral is not updated while
landed, never grows in a direction the allocator reported saturated, its gain fades as
1 - (e / 400 deg/s)^2 for large errors, it stays within +-limit, and a non-finite result is
dropped.

GainCompression (per axis, after Orr & Van Zwieten 2012 as PX4 applies it): the input's
high-passed signal squared is low-passed into an oscillation energy; the gain k in
[k_min, 1] decays at rate 200 * (k - k_min) * energy and leaks back to 1 at 0.1 / s; a
non-finite input leaves k unchanged. `GainCompression3d` runs one per axis with the low-pass
at 5 Hz and the high-pass at 10 Hz for the rate loop's sample time; disabled, it reports 1.

Pure floats, no I/O.
"""

from __future__ import annotations

import math

Vec = tuple[float, float, float]
I_FACTOR_RATE_RAD_S = math.radians(400.0)
SPECTRAL_DAMPER_GAIN = 200.0
LEAKAGE_GAIN_PER_S = 0.1
GC_LPF_CUTOFF_HZ = 5.0
GC_HPF_CUTOFF_HZ = 2.0 * GC_LPF_CUTOFF_HZ


class RateControl:
    """Body-rate PID with feed-forward and saturation-aware integral (one vehicle)."""

    def __init__(self) -> None:
        self.gain_p: Vec = (0.0, 0.0, 0.0)
        self.gain_i: Vec = (0.0, 0.0, 0.0)
        self.gain_d: Vec = (0.0, 0.0, 0.0)
        self.gain_ff: Vec = (0.0, 0.0, 0.0)
        self.int_lim: Vec = (0.0, 0.0, 0.0)
        self.sat_pos = [False, False, False]
        self.sat_neg = [False, False, False]
        self.rate_int = [0.0, 0.0, 0.0]

    def set_pid_gains(self, p: Vec, i: Vec, d: Vec) -> None:
        self.gain_p, self.gain_i, self.gain_d = tuple(p), tuple(i), tuple(d)

    def set_feed_forward_gain(self, ff: Vec) -> None:
        self.gain_ff = tuple(ff)

    def set_integrator_limit(self, lim: Vec) -> None:
        self.int_lim = tuple(lim)

    def set_saturation_status(self, positive, negative) -> None:
        self.sat_pos, self.sat_neg = list(positive), list(negative)

    def reset_integral(self) -> None:
        self.rate_int = [0.0, 0.0, 0.0]

    def update(self, rate: Vec, rate_sp: Vec, angular_accel: Vec, dt_s: float,
               landed: bool) -> Vec:
        """Normalised torque (roll, pitch, yaw) for the rate error."""
        err = [rate_sp[i] - rate[i] for i in range(3)]
        torque = tuple(self.gain_p[i] * err[i] + self.rate_int[i]
                       - self.gain_d[i] * angular_accel[i] + self.gain_ff[i] * rate_sp[i]
                       for i in range(3))
        if not landed:
            for i in range(3):
                e = err[i]
                if self.sat_pos[i]:
                    e = min(e, 0.0)
                if self.sat_neg[i]:
                    e = max(e, 0.0)
                f = e / I_FACTOR_RATE_RAD_S
                f = max(0.0, 1.0 - f * f)
                v = self.rate_int[i] + f * self.gain_i[i] * e * dt_s
                if math.isfinite(v):
                    m = self.int_lim[i]
                    self.rate_int[i] = min(max(v, -m), m)
        return torque


class GainCompression:
    """Multiplicative loop gain in [gain_min, 1] that drops when the input oscillates."""

    def __init__(self) -> None:
        self.gain_min = 0.3
        self._alpha_hpf = 0.0
        self._alpha_lpf = 1.0
        self.reset()

    def reset(self) -> None:
        self.gain = 1.0
        self._hpf = 0.0
        self._lpf = 0.0
        self._prev: float | None = None

    def set_compression_gain_min(self, gain_min: float) -> None:
        self.gain_min = gain_min

    def set_lpf_cutoff_frequency(self, sample_hz: float, cutoff_hz: float) -> None:
        """First-order low-pass on the oscillation energy."""
        if cutoff_hz <= 0.0 or sample_hz <= 0.0:
            self._alpha_lpf = 1.0
            return
        dt = 1.0 / sample_hz
        rc = 1.0 / (2.0 * math.pi * cutoff_hz)
        self._alpha_lpf = dt / (dt + rc)

    def set_hpf_cutoff_frequency(self, sample_hz: float, cutoff_hz: float) -> None:
        """First-order high-pass on the input."""
        self._alpha_hpf = sample_hz / (sample_hz + 2.0 * math.pi * cutoff_hz)

    def update(self, u: float, dt_s: float) -> float:
        """Advance by dt_s with input u; returns the gain."""
        if not math.isfinite(u):
            return self.gain
        if self._prev is None:
            self._prev = u  # no step on the first sample after a reset
        self._hpf = self._alpha_hpf * (self._hpf + u - self._prev)
        self._prev = u
        self._lpf += self._alpha_lpf * (self._hpf * self._hpf - self._lpf)
        ka = max(self.gain - self.gain_min, 0.0)
        k_dot = -SPECTRAL_DAMPER_GAIN * ka * self._lpf + LEAKAGE_GAIN_PER_S * (1.0 - self.gain)
        self.gain = min(max(self.gain + k_dot * dt_s, self.gain_min), 1.0)
        return self.gain


class GainCompression3d:
    """One GainCompression per body axis at PX4's fixed filter frequencies."""

    def __init__(self, enabled: bool = False, gain_min: float = 0.3) -> None:
        self.enabled = enabled
        self.axes = [GainCompression() for _ in range(3)]
        for a in self.axes:
            a.set_compression_gain_min(gain_min)
        self.gains: Vec = (1.0, 1.0, 1.0)

    def reset(self) -> None:
        for a in self.axes:
            a.reset()
        self.gains = (1.0, 1.0, 1.0)

    def update(self, u: Vec, dt_s: float) -> Vec:
        if not self.enabled:
            self.reset()
            return self.gains
        fs = 1.0 / min(max(dt_s, 0.125e-3), 100e-3)
        out = []
        for a, v in zip(self.axes, u, strict=True):
            a.set_lpf_cutoff_frequency(fs, GC_LPF_CUTOFF_HZ)
            a.set_hpf_cutoff_frequency(fs, GC_HPF_CUTOFF_HZ)
            out.append(a.update(v, dt_s))
        self.gains = tuple(out)
        return self.gains
