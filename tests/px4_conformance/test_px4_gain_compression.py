"""PX4 gain_compression_test.cpp (src/lib/rate_control/), translated case by case (gain
minimum, filter cut-offs and sample rates, inputs, bounds), run on
sim_bridge.control.rate_control.GainCompression. Version: PX4/PX4-Autopilot commit 0c5c0261, the
one stored version of the test."""

from __future__ import annotations

import math

from px4_expect import float_eq, near

from sim_bridge.control.rate_control import GainCompression


def test_ResetStartsAtUnity():
    gc = GainCompression()
    gc.reset()
    gc.set_compression_gain_min(0.3)
    gc.set_lpf_cutoff_frequency(100.0, 5.0)
    gc.set_hpf_cutoff_frequency(100.0, 10.0)
    g = 1.0
    for _ in range(20):  # quiescent input leaves the gain near 1
        g = gc.update(0.0, 0.01)
    assert near(g, 1.0, 0.05)


def test_NonFiniteInputKeepsGain():
    gc = GainCompression()
    gc.reset()
    gc.set_compression_gain_min(0.25)
    gc.set_lpf_cutoff_frequency(200.0, 5.0)
    gc.set_hpf_cutoff_frequency(200.0, 20.0)
    before = gc.update(0.1, 0.01)
    assert float_eq(gc.update(math.nan, 0.01), before)
    assert float_eq(gc.update(math.inf, 0.01), before)


def test_GainBoundedByMinAndOne():
    gc = GainCompression()
    gc.reset()
    gmin = 0.4
    gc.set_compression_gain_min(gmin)
    gc.set_lpf_cutoff_frequency(100.0, 2.0)
    gc.set_hpf_cutoff_frequency(100.0, 5.0)
    for i in range(500):  # vigorous oscillation encourages compression
        g = gc.update(10.0 if i % 2 == 0 else -10.0, 0.01)
        assert gmin - 1e-5 <= g <= 1.0 + 1e-5
