"""sim_bridge.land_detector: PX4-like landing and take-off detection, COM_DISARM_LAND."""

from __future__ import annotations

from sim_bridge.land_detector import LandDetector

STILL = (0.0, 0.0, 0.0)
DT = 0.01  # the outer loop's 100 Hz


def _armed_tick(d: LandDetector, t: float, ground: bool, thrust: float = 0.05,
                vel=STILL) -> str | None:
    return d.update(t, DT, True, False, ground, vel, vel, thrust, 0.5, 0.1, False)


def test_armed_lift_off_is_a_takeoff_then_landing_needs_lndmc_trig_time_of_low_thrust():
    d = LandDetector(z_vel_max_m_s=0.5, xy_vel_max_m_s=1.5, trig_time_s=1.0)
    d.on_arm(0.0)
    assert _armed_tick(d, 0.0, ground=False) == "takeoff" and not d.landed and d.has_flown
    # on the ground, slow, thrust at 0.05 <= 0.1 + 0.3 (0.5 - 0.1) = 0.22: low
    events = [_armed_tick(d, 1.0 + i * DT, ground=True) for i in range(100)]
    assert events[:99] == [None] * 99 and events[99] == "landed" and d.landed
    assert d.landed_since_s == 1.0 + 99 * DT


def test_high_thrust_or_speed_on_the_ground_is_not_landed():
    d = LandDetector(0.5, 1.5, 1.0)
    d.on_arm(0.0)
    _armed_tick(d, 0.0, ground=False)
    for i in range(300):
        assert _armed_tick(d, 0.1 + i * DT, ground=True, thrust=0.3) is None  # > 0.22
        assert _armed_tick(d, 0.1 + i * DT, ground=True, vel=(0.0, 2.0, 0.0)) is None
    assert not d.landed


def test_com_disarm_land_counts_from_the_landing_of_this_flight_only():
    d = LandDetector(0.5, 1.5, 0.5)
    assert d.landed and not d.disarm_due(100.0, 2.0)  # never flew: no landed-disarm
    d.on_arm(100.0)
    assert not d.disarm_due(103.0, 2.0)
    _armed_tick(d, 103.0, ground=False)
    for i in range(50):
        _armed_tick(d, 104.0 + i * DT, ground=True)
    assert d.landed
    t_land = d.landed_since_s
    assert not d.disarm_due(t_land + 1.9, 2.0) and d.disarm_due(t_land + 2.0, 2.0)
    assert not d.disarm_due(t_land + 10.0, 0.0)  # <= 0: off
    d.on_arm(t_land + 3.0)  # re-armed on the ground: a new flight
    assert not d.has_flown and not d.disarm_due(t_land + 30.0, 2.0)


def test_disarmed_landed_means_on_the_ground_and_still():
    d = LandDetector(0.5, 1.5, 1.0, landed=False, landed_since_s=None)
    assert d.update(0.0, DT, False, False, True, (0.0, 0.0, 0.6), STILL, 0.0, 0.5, 0.1,
                    True) is None and not d.landed
    assert d.update(0.0, DT, False, False, True, (0.0, 0.0, 0.4), STILL, 0.0, 0.5, 0.1,
                    True) is None and d.landed  # not this flight's landing: no event
