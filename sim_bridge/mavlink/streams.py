"""Telemetry streams: PX4's stream-rate profiles, each link's schedule, message intervals.

Rates [Hz] are PX4's: "Normal" on the ground-station and serial links, "Onboard" on the
offboard API link. A schedule sends each stream on its own wall-clock deadline; a stream that
falls behind skips to the next interval instead of bursting. MAV_CMD_SET_MESSAGE_INTERVAL
changes one stream (0 = back to the profile rate, < 0 = off).
"""

from __future__ import annotations

import math

from sim_bridge.mavlink.dialect import mavlink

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
}
STREAM_IDS: dict[str, int] = {
    name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in NORMAL_RATES_HZ
}
STREAM_NAMES: dict[int, str] = {v: k for k, v in STREAM_IDS.items()}


class StreamSchedule:
    """Which streams one link sends, at what interval, and when each is next due [s wall]."""

    def __init__(self, rates_hz: dict[str, float]):
        self.default_rates_hz = dict(rates_hz)
        self.intervals_s: dict[int, float | None] = {}
        self.next_due: dict[int, float] = {}
        for msg_name, hz in rates_hz.items():
            self.set_rate(STREAM_IDS[msg_name], hz if hz > 0 else None, now_s=0.0)

    def set_rate(self, msg_id: int, hz: float | None, now_s: float) -> None:
        """Stream ``msg_id`` at ``hz`` (None or <= 0 stops it); the first send is due now."""
        if hz is None or hz <= 0:
            self.intervals_s[msg_id] = None
            self.next_due.pop(msg_id, None)
        else:
            self.intervals_s[msg_id] = 1.0 / hz
            self.next_due[msg_id] = now_s

    def default_rate_hz(self, msg_id: int) -> float:
        """The profile rate of ``msg_id`` on this link [Hz] (0 = off)."""
        return self.default_rates_hz.get(STREAM_NAMES.get(msg_id, ""), 0.0)

    def interval_us(self, msg_id: int) -> int:
        """Current interval for MESSAGE_INTERVAL: us, -1 when not streamed."""
        iv = self.intervals_s.get(msg_id)
        return -1 if iv is None else int(round(iv * 1e6))

    def due(self, now_s: float) -> list[int]:
        """Message ids whose turn has come; advances their schedule."""
        out = []
        for msg_id, t_due in self.next_due.items():
            if now_s >= t_due:
                out.append(msg_id)
                iv = self.intervals_s[msg_id]
                nxt = t_due + iv
                self.next_due[msg_id] = nxt if nxt > now_s - iv else now_s + iv
        return out

    def next_deadline(self) -> float:
        """Earliest scheduled send time (inf if nothing is streamed)."""
        return min(self.next_due.values(), default=math.inf)

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: 0 = profile rate, < 0 = off, else the interval [us].

        Returns False (and changes nothing) when ``msg_id`` is not a stream of this vehicle.
        """
        if msg_id not in STREAM_NAMES:
            return False
        if interval_us == 0:
            self.set_rate(msg_id, self.default_rate_hz(msg_id), now_s)
        elif interval_us < 0:
            self.set_rate(msg_id, None, now_s)
        else:
            self.set_rate(msg_id, 1e6 / interval_us, now_s)
        return True
