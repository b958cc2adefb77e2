"""PX4's stream rate multiplier on a link that cannot carry every stream at its set rate.

Facts from PX4 ``Mavlink::update_rate_mult()`` (mavlink_main.cpp) and
``MavlinkStream::update()`` (mavlink_stream.cpp): the multiplier is (data rate - constant-rate
streams' bytes/s) / the other streams' bytes/s, at most 1 without flow control, at least 0.05;
HEARTBEAT is constant-rate; a stream's size is its full frame (payload + 12 B) and counts
only while its source is advertised; a non-constant stream is due every interval / mult. A
57600-baud link with MAV_x_RATE 0 runs at baud / 20 = 2880 B/s.
"""

from __future__ import annotations

import pytest

from sim_bridge.mavlink import NORMAL_RATES_HZ, ONBOARD_RATES_HZ, STREAM_IDS
from sim_bridge.mavlink.streams import FRAME_BYTES, MIN_RATE_MULT, StreamSchedule

SERIAL_57600_B_S = 57600 / 20
HB = STREAM_IDS["HEARTBEAT"]


def _serial_schedule() -> StreamSchedule:
    s = StreamSchedule(NORMAL_RATES_HZ)
    s.set_data_rate(SERIAL_57600_B_S)
    return s


def _sent_over(s: StreamSchedule, seconds: float, dt_s: float = 0.001) -> dict[int, int]:
    """How many times each stream is due in ``seconds`` of a 1 kHz loop."""
    counts: dict[int, int] = {}
    for k in range(int(seconds / dt_s)):
        for msg_id in s.due(k * dt_s):
            counts[msg_id] = counts.get(msg_id, 0) + 1
    return counts


def test_frame_sizes_are_the_full_payload_plus_the_header():
    # MAVLINK_MSG_ID_*_LEN + MAVLINK_NUM_NON_PAYLOAD_BYTES (common.xml, extensions included)
    assert FRAME_BYTES[HB] == 9 + 12
    assert FRAME_BYTES[STREAM_IDS["ATTITUDE"]] == 28 + 12
    assert FRAME_BYTES[STREAM_IDS["ATTITUDE_QUATERNION"]] == 48 + 12
    assert FRAME_BYTES[STREAM_IDS["GLOBAL_POSITION_INT"]] == 28 + 12
    assert FRAME_BYTES[STREAM_IDS["ODOMETRY"]] == 233 + 12


def test_the_normal_profile_fits_a_57600_link_and_is_not_stretched():
    s = _serial_schedule()
    const, other = s.load_b_s()
    assert const == pytest.approx(21.0)  # HEARTBEAT at 1 Hz
    assert other == pytest.approx(2251.7)  # ATTITUDE 15 Hz x 40 B is the largest part
    assert s.rate_mult == 1.0
    counts = _sent_over(s, 20.0)
    assert counts[STREAM_IDS["ATTITUDE"]] == pytest.approx(15 * 20, abs=1)
    assert counts[STREAM_IDS["GLOBAL_POSITION_INT"]] == pytest.approx(5 * 20, abs=1)


def test_asking_for_more_than_the_link_carries_stretches_every_stream_but_heartbeat():
    s = _serial_schedule()
    for name in ("ODOMETRY", "GLOBAL_POSITION_INT", "ATTITUDE_QUATERNION"):  # MAVSDK at 10 Hz
        s.set_rate(STREAM_IDS[name], 10.0, now_s=0.0)
    const, other = s.load_b_s()
    assert other == pytest.approx(2251.7 + 10 * 245 + 5 * 40)  # 4901.7 B/s asked
    mult = (SERIAL_57600_B_S - 21.0) / other
    assert s.rate_mult == pytest.approx(mult)
    assert mult == pytest.approx(0.5833, abs=1e-4)
    counts = _sent_over(s, 60.0)
    assert counts[HB] == pytest.approx(60, abs=1)  # constant rate
    for name, hz in (("GLOBAL_POSITION_INT", 10.0), ("ODOMETRY", 10.0), ("ATTITUDE", 15.0),
                     ("VFR_HUD", 4.0)):
        assert counts[STREAM_IDS[name]] == pytest.approx(60 * hz * mult, abs=2), name
    sent_b_s = sum(FRAME_BYTES[m] * n for m, n in counts.items()) / 60.0
    assert sent_b_s == pytest.approx(SERIAL_57600_B_S, rel=0.02)  # the line, not more
    # MESSAGE_INTERVAL reports the set interval, as PX4's get_interval() does
    assert s.interval_us(STREAM_IDS["ODOMETRY"]) == 100_000


def test_the_multiplier_comes_back_to_one_and_never_drops_below_five_percent():
    s = _serial_schedule()
    odo = STREAM_IDS["ODOMETRY"]
    s.set_rate(odo, 30.0, now_s=0.0)
    assert s.rate_mult < 0.4
    s.set_rate(odo, None, now_s=1.0)
    assert s.rate_mult == 1.0
    s.set_data_rate(10.0)  # 10 B/s: less than the heartbeat's share left
    assert s.rate_mult == MIN_RATE_MULT


def test_a_stream_whose_source_is_not_advertised_costs_nothing():
    s = _serial_schedule()
    od = STREAM_IDS["OBSTACLE_DISTANCE"]
    s.set_rate(od, 10.0, now_s=0.0)  # 1790 B/s while the scanner publishes
    assert s.rate_mult < 1.0
    s.set_advertised(od, False)
    assert s.load_b_s()[1] == pytest.approx(2251.7 - 179.0)
    assert s.rate_mult == 1.0
    s.set_advertised(od, True)
    assert s.rate_mult < 1.0


def test_the_onboard_profile_on_a_4_mb_s_udp_link_is_not_stretched():
    s = StreamSchedule(ONBOARD_RATES_HZ)
    s.set_data_rate(4_000_000)
    assert s.rate_mult == 1.0
