"""Telemetry streams: PX4's stream-rate profiles, each link's schedule, message intervals.

Rates [Hz] are PX4's: "Normal" on the ground-station and serial links, "Onboard" on the
offboard API link. A schedule sends each stream on its own wall-clock deadline; a stream that
falls behind skips to the next interval instead of bursting. MAV_CMD_SET_MESSAGE_INTERVAL
changes one stream as PX4's ``MavlinkReceiver::set_message_interval`` does: HEARTBEAT is refused
(its rate is fixed), an interval within +-10 us means the profile rate, a negative one stops
that one stream, and no stream goes faster than once per PX4 main-loop iteration
(``main_loop_interval_us``: 10 ms x 1000 B/s / data rate, clamped to 1.5..10 ms; on SITL's
4 MB/s UDP links that is the 1.5 ms floor, ~667 Hz).

When the streams would send more than the link's data rate, every stream but HEARTBEAT is
stretched by one common factor, PX4's ``Mavlink::update_rate_mult()`` (mavlink_main.cpp) and
``MavlinkStream::update()`` (mavlink_stream.cpp): ``rate_mult`` = (data rate - what the
constant-rate streams send) / what the others send, at most 1 (no flow control) and at least
0.05; a stream's size is its full frame (payload + 12 B, ``get_size()``), counted only while
its source exists (PX4: the uORB topic is advertised); a non-constant stream is then due every
``interval / rate_mult``. A due message is sent later, never dropped. The multiplier changes
with the schedule (a new interval, a source appearing); the next interval of each stream uses
it. PX4's hardware multiplier (the TX-error ratio, RADIO_STATUS txbuf with software
throttling) is not simulated.
"""

from __future__ import annotations

import math

from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.range_streams import RANGE_NORMAL_RATES_HZ, RANGE_ONBOARD_RATES_HZ

# PX4 stream rates [Hz]: "Normal" (GCS link; px4-stand-in reference) and "Onboard" (API link;
# PX4 mavlink_main.cpp MAVLINK_MODE_ONBOARD). GPS_RAW_INT "unlimited" there = the 10 Hz GNSS.
NORMAL_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "ATTITUDE": 15.0,
    "ATTITUDE_QUATERNION": 10.0,
    "GLOBAL_POSITION_INT": 5.0,
    "GPS_RAW_INT": 5.0,
    "VFR_HUD": 4.0,
    "LOCAL_POSITION_NED": 1.0,
    "HOME_POSITION": 0.5,
    "BATTERY_STATUS": 0.5,
    "GPS_GLOBAL_ORIGIN": 0.1,
    "MISSION_CURRENT": 1.0,
    "ODOMETRY": 0.0,
    "HIL_STATE_QUATERNION": 0.0,
    "HIGHRES_IMU": 0.0,
    **RANGE_NORMAL_RATES_HZ,
}
ONBOARD_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 5.0,
    "EXTENDED_SYS_STATE": 5.0,
    "ATTITUDE": 100.0,
    "ATTITUDE_QUATERNION": 50.0,
    "GLOBAL_POSITION_INT": 50.0,
    "GPS_RAW_INT": 10.0,
    "VFR_HUD": 10.0,
    "LOCAL_POSITION_NED": 30.0,
    "HOME_POSITION": 0.5,
    "BATTERY_STATUS": 0.5,
    "GPS_GLOBAL_ORIGIN": 1.0,
    "MISSION_CURRENT": 1.0,
    "ODOMETRY": 30.0,
    "HIL_STATE_QUATERNION": 25.0,
    "HIGHRES_IMU": 50.0,
    **RANGE_ONBOARD_RATES_HZ,
}
STREAM_IDS: dict[str, int] = {
    name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in NORMAL_RATES_HZ
}
STREAM_NAMES: dict[int, str] = {v: k for k, v in STREAM_IDS.items()}

MAIN_LOOP_DELAY_US = 10_000
"""PX4 mavlink_main.cpp MAIN_LOOP_DELAY: the loop period at 1000 bytes/s [us]."""
MAVLINK_MIN_INTERVAL_US = 1_500
"""PX4 mavlink_main.h MAVLINK_MIN_INTERVAL: the shortest main loop [us] (~667 Hz)."""
MAVLINK_MAX_INTERVAL_US = 10_000
"""PX4's hard limit on the main loop: at least 100 Hz [us]."""
MAVLINK_NUM_NON_PAYLOAD_BYTES = 12
"""A MAVLink 2 frame's header and checksum [bytes] (signing adds 13 more, not counted)."""
MIN_RATE_MULT = 0.05
"""PX4: the rate multiplier never drops below 5 %, "so that something is always sent"."""
CONST_RATE_STREAMS = frozenset({"HEARTBEAT"})
"""Streams PX4 never stretches (``const_rate()`` true)."""
FRAME_BYTES: dict[int, int] = {
    msg_id: MAVLINK_NUM_NON_PAYLOAD_BYTES + mavlink.mavlink_map[msg_id].unpacker.size
    for msg_id in STREAM_NAMES
}
"""A stream's size as PX4 counts it (``get_size()``: full payload + header) [bytes]."""


def main_loop_interval_us(data_rate_b_s: float) -> float:
    """PX4's main-loop period for a link's data rate [bytes/s] -> [us]: a stream's floor."""
    delay = MAIN_LOOP_DELAY_US * 1000.0 / max(data_rate_b_s, 1.0)
    return min(max(delay, MAVLINK_MIN_INTERVAL_US), MAVLINK_MAX_INTERVAL_US)


class StreamSchedule:
    """Which streams one link sends, at what interval, and when each is next due [s wall]."""

    def __init__(self, rates_hz: dict[str, float]):
        self.default_rates_hz = dict(rates_hz)
        self.data_rate_b_s = 4_000_000.0
        """The link's PX4 data rate [bytes/s]: the fastest interval a stream may have, and
        the budget ``rate_mult`` keeps the streams within (set it with ``set_data_rate``)."""
        self.intervals_s: dict[int, float | None] = {}
        self.next_due: dict[int, float] = {}
        self.rate_mult = 1.0
        """PX4's rate multiplier: non-constant streams are sent every interval / rate_mult."""
        self._unadvertised: set[int] = set()
        self._const_ids = frozenset(STREAM_IDS[n] for n in CONST_RATE_STREAMS)
        for msg_name, hz in rates_hz.items():
            self.set_rate(STREAM_IDS[msg_name], hz if hz > 0 else None, now_s=0.0)

    def set_data_rate(self, data_rate_b_s: float) -> None:
        """The link's data rate [bytes/s] (PX4 ``mavlink start -r``, MAV_x_RATE, or baud/20)."""
        self.data_rate_b_s = float(data_rate_b_s)
        self._update_rate_mult()

    def set_advertised(self, msg_id: int, advertised: bool) -> None:
        """Whether ``msg_id``'s source exists (counts towards the link's load when it does)."""
        was_advertised = msg_id not in self._unadvertised
        if advertised == was_advertised:
            return
        if advertised:
            self._unadvertised.discard(msg_id)
        else:
            self._unadvertised.add(msg_id)
        self._update_rate_mult()

    def load_b_s(self) -> tuple[float, float]:
        """What the streams would send at their set intervals [bytes/s]: (constant, others)."""
        const = other = 0.0
        for msg_id, iv in self.intervals_s.items():
            if iv is None or msg_id in self._unadvertised:
                continue
            b_s = FRAME_BYTES[msg_id] / iv
            if msg_id in self._const_ids:
                const += b_s
            else:
                other += b_s
        return const, other

    def _update_rate_mult(self) -> None:
        """PX4 ``update_rate_mult()``'s bandwidth term, clamped to [MIN_RATE_MULT, 1]."""
        const, other = self.load_b_s()
        mult = 1.0 if other <= 0.0 else (self.data_rate_b_s - const) / other
        self.rate_mult = min(max(mult, MIN_RATE_MULT), 1.0)

    def set_rate(self, msg_id: int, hz: float | None, now_s: float) -> None:
        """Stream ``msg_id`` at ``hz`` (None or <= 0 stops it); the first send is due now."""
        if hz is None or hz <= 0:
            self.intervals_s[msg_id] = None
            self.next_due.pop(msg_id, None)
        else:
            self.intervals_s[msg_id] = 1.0 / hz
            self.next_due[msg_id] = now_s
        self._update_rate_mult()

    def default_rate_hz(self, msg_id: int) -> float:
        """The profile rate of ``msg_id`` on this link [Hz] (0 = off)."""
        return self.default_rates_hz.get(STREAM_NAMES.get(msg_id, ""), 0.0)

    def interval_us(self, msg_id: int) -> int:
        """Current interval for MESSAGE_INTERVAL: us, -1 when not streamed."""
        iv = self.intervals_s.get(msg_id)
        return -1 if iv is None else int(round(iv * 1e6))

    def due(self, now_s: float) -> list[int]:
        """Message ids whose turn has come; advances their schedule (stretched by rate_mult)."""
        out = []
        for msg_id, t_due in self.next_due.items():
            if now_s >= t_due:
                out.append(msg_id)
                iv = self.intervals_s[msg_id]
                if msg_id not in self._const_ids:
                    iv /= self.rate_mult
                nxt = t_due + iv
                self.next_due[msg_id] = nxt if nxt > now_s - iv else now_s + iv
        return out

    def next_deadline(self) -> float:
        """Earliest scheduled send time (inf if nothing is streamed)."""
        return min(self.next_due.values(), default=math.inf)

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL [us]: |x| <= 10 us = profile rate, < 0 = off, else x.

        As PX4's ``MavlinkReceiver::set_message_interval`` (mavlink_receiver.cpp): HEARTBEAT
        cannot be changed (PX4_ERROR), an interval that is neither < -1e-5 nor > 1e-5 (within
        +-10 us, NaN included: both comparisons are false) sets the default rate, a shorter
        interval than the main loop's is clamped to it. Returns False (and changes nothing)
        for HEARTBEAT or a ``msg_id`` that is not a stream of this vehicle; the command
        handler ACKs that MAV_RESULT_FAILED, as PX4.
        """
        if msg_id not in STREAM_NAMES or msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            return False
        if interval_us < -1e-5:
            self.set_rate(msg_id, None, now_s)
        elif interval_us > 1e-5:
            floor_us = main_loop_interval_us(self.data_rate_b_s)
            self.set_rate(msg_id, 1e6 / max(interval_us, floor_us), now_s)
        else:
            self.set_rate(msg_id, self.default_rate_hz(msg_id), now_s)
        return True
