"""The vehicle part of the telemetry frame: state plus what the flight instruments show.

Pure (no I/O): built from a ``VehicleSnapshot`` once per frame. Frames and units as the rest
of the frame: local NED metres and m/s, radians; altitude is up-positive metres above the
local origin (home on PX4 SITL and the simulator). Added for the instruments (issue 16):
roll / pitch from the attitude quaternion (ZYX Euler, ``contract.frames.quat_to_euler``),
vertical speed (up-positive), ground speed, course, distance and bearing from the vehicle to
home (the local origin), GNSS fix / satellites / HDOP, a telemetry radio's RSSI and noise,
the local frame's geodetic origin and a flight timer (time since the motors armed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from contract.frames import quat_to_euler
from contract.telemetry import VehicleSnapshot

DIGITS = 4  # 0.1 mm / 0.1 mm/s / 0.1 mrad
GPS_FIX_NAMES = {0: "no GPS", 1: "no fix", 2: "2D", 3: "3D", 4: "DGPS", 5: "RTK float",
                 6: "RTK fixed", 7: "static", 8: "PPP"}
"""MAVLink GPS_FIX_TYPE names, as QGroundControl's GPS indicator spells them."""


def vec(v: Any) -> list[float] | None:
    """A finite vector rounded to DIGITS, else None."""
    if v is None:
        return None
    out = [round(float(x), DIGITS) for x in v]
    return out if all(math.isfinite(x) for x in out) else None


def num(v: Any, digits: int = DIGITS) -> float | None:
    """A finite number rounded to ``digits``, else None."""
    if v is None:
        return None
    f = float(v)
    return round(f, digits) if math.isfinite(f) else None


@dataclass
class FlightTimer:
    """Seconds since the motors armed (QGC's flight time): runs while armed, keeps the last
    flight's time once disarmed, restarts at the next arming. Times on the vehicle clock [s]."""

    armed_at_s: float | None = None
    last_s: float = 0.0

    def update(self, t_s: float, armed: bool) -> float:
        """The flight time [s] at t_s given whether the vehicle is armed now."""
        if armed:
            if self.armed_at_s is None:
                self.armed_at_s = t_s
            self.last_s = max(0.0, t_s - self.armed_at_s)
        else:
            self.armed_at_s = None
        return self.last_s


def home_range_bearing(pos_ned_m: Any) -> tuple[float | None, float | None]:
    """(horizontal distance [m], bearing [rad, 0 = north, clockwise, 0..2pi]) from the vehicle
    to home at the local origin; (None, None) without a position."""
    if pos_ned_m is None:
        return None, None
    n, e = -float(pos_ned_m[0]), -float(pos_ned_m[1])
    dist = math.hypot(n, e)
    return dist, (math.atan2(e, n) % (2.0 * math.pi)) if dist > 1e-6 else None


def instruments(snap: VehicleSnapshot, flight_time_s: float | None = None) -> dict[str, Any]:
    """What the instrument panel draws (see the module docstring); unknowns are None."""
    roll = pitch = None
    if snap.q_wxyz is not None:
        roll, pitch, _ = quat_to_euler(snap.q_wxyz)
    vel = snap.vel_ned_m_s
    ground = course = climb = None
    if vel is not None:
        ground = math.hypot(vel[0], vel[1])
        climb = -float(vel[2])
        course = math.atan2(vel[1], vel[0]) % (2.0 * math.pi) if ground > 0.2 else None
    dist, bearing = home_range_bearing(snap.pos_ned_m)
    g = snap.gps
    radio = None
    if snap.radio is not None:
        r = snap.radio
        radio = {"rssi": r.rssi, "remrssi": r.remrssi, "noise": r.noise, "remnoise": r.remnoise,
                 "rxerrors": r.rxerrors, "fixed": r.fixed, "txbuf": r.txbuf,
                 "age_s": num(snap.t_s - snap.radio_t_s, 2) if snap.radio_t_s else None}
    return {
        "roll_rad": num(roll),
        "pitch_rad": num(pitch),
        "alt_m": num(-snap.pos_ned_m[2]) if snap.pos_ned_m is not None else None,
        "climb_m_s": num(climb),
        "ground_speed_m_s": num(ground),
        "course_rad": num(course),
        "home_distance_m": num(dist, 2),
        "home_bearing_rad": num(bearing),
        "flight_time_s": num(flight_time_s, 1),
        "gps": {
            "fix_type": g.fix_type,
            "fix": GPS_FIX_NAMES.get(g.fix_type, str(g.fix_type)),
            "satellites": g.satellites,
            "hdop": num(g.hdop, 2),
            "vdop": num(g.vdop, 2),
            "age_s": num(snap.t_s - snap.gps_t_s, 2) if snap.gps_t_s is not None else None,
        },
        "radio": radio,
    }


def vehicle_part(snap: VehicleSnapshot | None, flight_time_s: float | None = None
                 ) -> dict[str, Any] | None:
    """The frame's ``vehicle`` object (None before the first snapshot)."""
    if snap is None:
        return None
    h, b = snap.health, snap.battery
    origin = None
    if snap.origin_lla is not None:
        lat, lon, alt = snap.origin_lla
        origin = {"lat_deg": round(lat, 8), "lon_deg": round(lon, 8), "alt_m": round(alt, 3)}
    return {
        "connected": snap.connected,
        "pos_ned_m": vec(snap.pos_ned_m),
        "vel_ned_m_s": vec(snap.vel_ned_m_s),
        "position_age_s": num(snap.position_age_s(snap.t_s)) if snap.pos_t_s else None,
        "yaw_rad": num(snap.yaw_rad),
        "armed": snap.armed,
        "mode": snap.flight_mode.label,
        "landed_state": snap.landed_state.label,
        "health": {
            "local_position_ok": h.local_position_ok,
            "global_position_ok": h.global_position_ok,
            "home_position_ok": h.home_position_ok,
            "armable": h.armable,
            "sensors_ok": h.sensors_ok,
        },
        "battery": {"voltage_v": num(b.voltage_v), "remaining_frac": num(b.remaining_frac)},
        "truth_pos_ned_m": vec(snap.truth_pos_ned_m),
        "origin": origin,
        "instruments": instruments(snap, flight_time_s),
    }
