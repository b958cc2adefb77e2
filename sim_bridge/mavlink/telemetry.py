"""Telemetry message builders: the vehicle's state as the MAVLink messages PX4 sends.

Positions and velocities are the estimator's (local NED about the geodetic origin), except
GPS_RAW_INT and HIL_STATE_QUATERNION, which carry ground truth. Timestamps (time_boot_ms,
time_usec) are simulation time, the vehicle's boot clock. Geodetic conversions go through
``contract.geodetic`` with the endpoint's origin.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from contract.frames import quat_to_euler, yaw_of
from contract.geodetic import GeodeticOrigin, ned_to_geodetic
from contract.modes import FlightMode
from contract.setpoints import RateSetpoint, ThrustMomentSetpoint
from sim_bridge.autopilot import Autopilot
from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link
from sim_bridge.mavlink.protocol_version import ProtocolVersionMessage

GRAVITY_M_S2 = 9.80665
MAG_NED_GAUSS = (0.218, 0.011, 0.428)
"""Earth's field at PX4 SITL's Zurich home (WMM: ~0.48 G, inclination ~63 deg) [gauss]."""

SENSOR_BITS: dict[str, int] = {
    "gyro": mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO,
    "accel": mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
    "mag": mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG,
    "baro": mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
    "gps": mavlink.MAV_SYS_STATUS_SENSOR_GPS,
}
RC_BIT = mavlink.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
PREARM_BIT = mavlink.MAV_SYS_STATUS_PREARM_CHECK
BATTERY_BIT = mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
GEOFENCE_BIT = mavlink.MAV_SYS_STATUS_GEOFENCE
CONTROL_BITS = (
    mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mavlink.MAV_PROTOCOL_CAPABILITY_FTP
)
"""What PX4's ``mavlink_main.cpp`` announces (QGC enables rally only with MAVLINK2)."""
GIT_HASH = bytes.fromhex("5354524d4c474353")
"""flight/middleware/os custom version: 8 bytes of a git hash in PX4 (non-zero; ours is a
fixed tag, "STRMLGCS", since the simulator is not built from PX4's tree)."""
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # reported as PX4 v1.15.0 release


def rotation_body_to_ned(q_wxyz: np.ndarray) -> np.ndarray:
    """3x3 matrix rotating body FRD vectors into NED for a unit quaternion (w, x, y, z).

    Unlike ``contract.so3.quat_to_rot`` it does not normalise first: the estimator's
    quaternion is used as it is (the floats of ODOMETRY and HIL_STATE_QUATERNION stay put).
    """
    w, x, y, z = (float(v) for v in q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _q(q_wxyz: Any) -> tuple[float, float, float, float]:
    w, x, y, z = (float(v) for v in q_wxyz)
    return w, x, y, z


def _clamp_int(x: float, lo: int, hi: int) -> int:
    if not math.isfinite(x):
        return 0
    return int(max(lo, min(hi, round(x))))


def _u16(x: int) -> int:
    return max(0, min(65535, int(x)))


def _control_mode_flags(mode: FlightMode, offboard_sp: object) -> int:
    """HEARTBEAT base_mode flags from the control mode (PX4 ``HEARTBEAT.hpp``).

    MANUAL_INPUT when sticks drive the mode; STABILIZE when attitude is controlled; AUTO
    (with GUIDED and STABILIZE) for AUTO_* modes only. Offboard is not auto: 145 armed
    with attitude control (position, velocity, attitude setpoints), 129 for rates or
    thrust/torque.
    """
    m = mavlink
    main = mode.main_mode
    if main == 4:  # AUTO_*
        return (m.MAV_MODE_FLAG_AUTO_ENABLED | m.MAV_MODE_FLAG_GUIDED_ENABLED
                | m.MAV_MODE_FLAG_STABILIZE_ENABLED)
    if mode is FlightMode.OFFBOARD:
        if isinstance(offboard_sp, RateSetpoint | ThrustMomentSetpoint):
            return 0
        return m.MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode is FlightMode.ORBIT:
        return m.MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode is FlightMode.ACRO:
        return m.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if main in (1, 2, 3, 7):  # MANUAL, ALTCTL, POSCTL, STABILIZED
        return m.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | m.MAV_MODE_FLAG_STABILIZE_ENABLED
    return 0


class TelemetryBuilder:
    """Builds each streamed message from the core, the autopilot and the endpoint's counters.

    core: the SimCore; autopilot: its Autopilot; origin: the local frame's geodetic origin;
    sysid: the vehicle's system id; links: the endpoint's links (their bad-frame counts go
    into SYS_STATUS); load_window: (wall time [s], busy [s]) of recent loop iterations.
    """

    def __init__(self, core: Any, autopilot: Autopilot, origin: GeodeticOrigin, sysid: int,
                 links: list[Link], load_window: deque[tuple[float, float]]):
        self.core = core
        self.autopilot = autopilot
        self.origin = origin
        self.sysid = sysid
        self.links = links
        self.load_window = load_window
        self._consumed_mah = 0.0
        self._last_battery_t: float | None = None

    def build(self, name: str) -> Any:
        """The message named ``name`` (a key of the stream profiles) as of now."""
        return getattr(self, f"_msg_{name.lower()}")()

    # -- clocks (simulation time)
    def time_boot_ms(self) -> int:
        """Milliseconds since boot, wrapped to 32 bits."""
        return int(self.core.t_s * 1000.0) & 0xFFFFFFFF

    def time_us(self) -> int:
        """Microseconds since boot."""
        return int(self.core.t_s * 1e6)

    def time_ns(self) -> int:
        """Nanoseconds since boot (TIMESYNC)."""
        return int(self.core.t_s * 1e9)

    # -- messages
    def _msg_heartbeat(self):
        ap = self.autopilot
        m = mavlink
        base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if ap.armed:
            base |= m.MAV_MODE_FLAG_SAFETY_ARMED
        base |= _control_mode_flags(ap.mode, ap.last_offboard_setpoint)
        if ap.in_failsafe:
            status = m.MAV_STATE_CRITICAL
        elif ap.armed:
            status = m.MAV_STATE_ACTIVE
        else:
            status = m.MAV_STATE_STANDBY
        return m.MAVLink_heartbeat_message(self._mav_type(), m.MAV_AUTOPILOT_PX4, base,
                                           ap.custom_mode, status, 3)

    def _mav_type(self) -> int:
        params = self.core.params
        if "MAV_TYPE" in params and int(params.get("MAV_TYPE")) > 0:
            return int(params.get("MAV_TYPE"))
        n = len(self.core.spec.rotors)
        return {4: mavlink.MAV_TYPE_QUADROTOR, 6: mavlink.MAV_TYPE_HEXAROTOR,
                8: mavlink.MAV_TYPE_OCTOROTOR}.get(n, mavlink.MAV_TYPE_GENERIC)

    def _msg_sys_status(self):
        core = self.core
        present = RC_BIT | PREARM_BIT | BATTERY_BIT | CONTROL_BITS | GEOFENCE_BIT
        health = RC_BIT | BATTERY_BIT | CONTROL_BITS
        if not self.autopilot.geofence_breached:
            health |= GEOFENCE_BIT  # PX4 SYS_STATUS.hpp: the geofence health component
        for bit in SENSOR_BITS.values():
            present |= bit
        sensors = core.sensors_healthy
        for name, bit in SENSOR_BITS.items():
            if sensors.get(name, True):
                health |= bit
        if not core.estimate_valid:
            health &= ~mavlink.MAV_SYS_STATUS_SENSOR_GPS
        if self.autopilot.armable or self.autopilot.armed:
            health |= PREARM_BIT
        bat = core.battery
        load = 0
        if self.load_window:
            t_first = self.load_window[0][0]
            span = max(1e-3, self.load_window[-1][0] - t_first)
            load = int(1000 * sum(b for _, b in self.load_window) / span)
        errors = sum(link.stats.bad_frames for link in self.links)
        return mavlink.MAVLink_sys_status_message(
            present, present, health, min(load, 1000),
            _clamp_int(bat.voltage_v * 1000, 0, 65534),
            _clamp_int(bat.current_a * 100, -1, 32767),
            _clamp_int(bat.remaining * 100, -1, 100), 0, _u16(errors), 0, 0, 0, 0)

    def _msg_extended_sys_state(self):
        return mavlink.MAVLink_extended_sys_state_message(
            mavlink.MAV_VTOL_STATE_UNDEFINED, int(self.autopilot.landed_state))

    def _msg_local_position_ned(self):
        est = self.core.estimate
        p, v = est.pos_ned_m, est.vel_ned_m_s
        return mavlink.MAVLink_local_position_ned_message(
            self.time_boot_ms(), float(p[0]), float(p[1]), float(p[2]),
            float(v[0]), float(v[1]), float(v[2]))

    def _msg_global_position_int(self):
        est = self.core.estimate
        p, v = est.pos_ned_m, est.vel_ned_m_s
        lat, lon, alt = ned_to_geodetic(self.origin, float(p[0]), float(p[1]), float(p[2]))
        rel = -(float(p[2]) - float(self.autopilot.home_ned_m[2]))
        hdg = math.degrees(yaw_of(_q(est.q_wxyz))) % 360.0
        return mavlink.MAVLink_global_position_int_message(
            self.time_boot_ms(), int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round(alt * 1000)), int(round(rel * 1000)),
            _clamp_int(v[0] * 100, -32768, 32767), _clamp_int(v[1] * 100, -32768, 32767),
            _clamp_int(v[2] * 100, -32768, 32767), _clamp_int(hdg * 100, 0, 35999))

    def _msg_attitude(self):
        est = self.core.estimate
        roll, pitch, yaw = quat_to_euler(_q(est.q_wxyz))
        w = est.omega_frd_rad_s
        return mavlink.MAVLink_attitude_message(
            self.time_boot_ms(), roll, pitch, yaw, float(w[0]), float(w[1]), float(w[2]))

    def _msg_attitude_quaternion(self):
        est = self.core.estimate
        q = est.q_wxyz
        w = est.omega_frd_rad_s
        return mavlink.MAVLink_attitude_quaternion_message(
            self.time_boot_ms(), float(q[0]), float(q[1]), float(q[2]), float(q[3]),
            float(w[0]), float(w[1]), float(w[2]), (0.0, 0.0, 0.0, 0.0))

    def _msg_home_position(self):
        home = self.autopilot.home_ned_m
        lat, lon, alt = self.autopilot.home_geodetic
        return mavlink.MAVLink_home_position_message(
            int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
            float(home[0]), float(home[1]), float(home[2]), (1.0, 0.0, 0.0, 0.0),
            0.0, 0.0, 0.0, self.time_us())

    def _msg_gps_global_origin(self):
        o = self.origin
        return mavlink.MAVLink_gps_global_origin_message(
            int(round(o.lat_deg * 1e7)), int(round(o.lon_deg * 1e7)), int(round(o.alt_m * 1000)),
            self.time_us())

    def _msg_gps_raw_int(self):
        truth = self.core.truth
        p, v = truth.pos_ned_m, truth.vel_ned_m_s
        ok = self.core.sensors_healthy.get("gps", True)
        lat, lon, alt = ned_to_geodetic(self.origin, float(p[0]), float(p[1]), float(p[2]))
        speed = math.hypot(float(v[0]), float(v[1]))
        cog = math.degrees(math.atan2(float(v[1]), float(v[0]))) % 360.0 if speed > 0.2 else 0.0
        return mavlink.MAVLink_gps_raw_int_message(
            self.time_us(), mavlink.GPS_FIX_TYPE_3D_FIX if ok else mavlink.GPS_FIX_TYPE_NO_FIX,
            int(round(lat * 1e7)) if ok else 0, int(round(lon * 1e7)) if ok else 0,
            int(round(alt * 1000)) if ok else 0, 80 if ok else 65535, 120 if ok else 65535,
            _clamp_int(speed * 100, 0, 65534), _clamp_int(cog * 100, 0, 35999),
            12 if ok else 0, int(round(alt * 1000)) if ok else 0, 500, 800, 300, 0, 0)

    def _msg_battery_status(self):
        bat = self.core.battery
        voltages = [65535] * 10
        voltages[0] = _clamp_int(bat.voltage_v * 1000, 0, 65534)
        return mavlink.MAVLink_battery_status_message(
            0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
            _clamp_int(bat.current_a * 100, -1, 32767), _clamp_int(self._consumed(), 0, 2**31 - 1),
            -1, _clamp_int(bat.remaining * 100, -1, 100))

    def _consumed(self) -> float:
        """Charge drawn so far [mAh], integrated from the simulated current."""
        t = self.core.t_s
        if self._last_battery_t is not None:
            self._consumed_mah += self.core.battery.current_a * (t - self._last_battery_t) / 3.6
        self._last_battery_t = t
        return self._consumed_mah

    def _msg_vfr_hud(self):
        core = self.core
        est = core.estimate
        v = np.asarray(est.vel_ned_m_s, dtype=float)
        wind = np.asarray(getattr(core, "wind_ned_m_s", np.zeros(3)), dtype=float)
        air = float(np.linalg.norm(v - wind))
        thrusts = np.asarray(core.rotor_thrusts_n, dtype=float)
        throttle = 100.0 * core.spec.thrust_n_to_norm(float(thrusts.sum())) if core.armed else 0.0
        _, _, alt = ned_to_geodetic(self.origin, 0.0, 0.0, float(est.pos_ned_m[2]))
        hdg = math.degrees(yaw_of(_q(est.q_wxyz))) % 360.0
        return mavlink.MAVLink_vfr_hud_message(
            air, float(math.hypot(v[0], v[1])), _clamp_int(hdg, 0, 359),
            _clamp_int(throttle, 0, 100), alt, float(-v[2]))

    def _msg_mission_current(self):
        ap = self.autopilot
        return mavlink.MAVLink_mission_current_message(
            ap.mission_current, len(ap.mission_items), int(ap.mission_state), 0)

    def _msg_odometry(self):
        core = self.core
        est = core.estimate
        q = est.q_wxyz
        r = rotation_body_to_ned(q)
        v_body = r.T @ np.asarray(est.vel_ned_m_s, dtype=float)
        w = est.omega_frd_rad_s
        p = est.pos_ned_m
        nan21 = [math.nan] + [0.0] * 20
        return mavlink.MAVLink_odometry_message(
            self.time_us(), mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD,
            float(p[0]), float(p[1]), float(p[2]), [float(x) for x in q],
            float(v_body[0]), float(v_body[1]), float(v_body[2]),
            float(w[0]), float(w[1]), float(w[2]), nan21, nan21,
            int(getattr(core, "estimate_reset_counter", 0)) & 0xFF,
            mavlink.MAV_ESTIMATOR_TYPE_GPS_INS, 100 if core.estimate_valid else 0)

    def _msg_highres_imu(self):
        """HIGHRES_IMU (PX4's onboard profile, 50 Hz): the simulated IMU, mag and baro.

        Specific force [m/s^2] and body rates [rad/s] in FRD from the true state; the
        magnetic field [gauss] is a fixed Zurich field (0.218 N, 0.011 E, 0.428 D) turned
        into the body; pressure [hPa] and pressure altitude [m] from the ISA at the true
        altitude; temperature from the ISA lapse rate.
        """
        truth = self.core.truth
        q = truth.q_wxyz
        r = rotation_body_to_ned(q)
        f_body = r.T @ (np.asarray(truth.acc_ned_m_s2, dtype=float)
                        - np.array([0.0, 0.0, GRAVITY_M_S2]))
        mag = r.T @ np.array(MAG_NED_GAUSS)
        w = truth.omega_frd_rad_s
        p = truth.pos_ned_m
        _, _, alt = ned_to_geodetic(self.origin, float(p[0]), float(p[1]), float(p[2]))
        pressure_hpa = 1013.25 * (1.0 - 2.25577e-5 * alt) ** 5.25588
        return mavlink.MAVLink_highres_imu_message(
            self.time_us(), float(f_body[0]), float(f_body[1]), float(f_body[2]),
            float(w[0]), float(w[1]), float(w[2]), float(mag[0]), float(mag[1]),
            float(mag[2]), float(pressure_hpa), 0.0, float(alt), 15.0 - 0.0065 * alt,
            0x1FFF, 0)

    def _msg_hil_state_quaternion(self):
        core = self.core
        truth = core.truth
        q = truth.q_wxyz
        p, v = truth.pos_ned_m, truth.vel_ned_m_s
        lat, lon, alt = ned_to_geodetic(self.origin, float(p[0]), float(p[1]), float(p[2]))
        r = rotation_body_to_ned(q)
        f_body = r.T @ (np.asarray(truth.acc_ned_m_s2, dtype=float)
                        - np.array([0.0, 0.0, GRAVITY_M_S2]))
        mg = f_body / GRAVITY_M_S2 * 1000.0
        wind = np.asarray(getattr(core, "wind_ned_m_s", np.zeros(3)), dtype=float)
        air = float(np.linalg.norm(np.asarray(v, dtype=float) - wind))
        w = truth.omega_frd_rad_s
        return mavlink.MAVLink_hil_state_quaternion_message(
            self.time_us(), [float(x) for x in q], float(w[0]), float(w[1]), float(w[2]),
            int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
            _clamp_int(v[0] * 100, -32768, 32767), _clamp_int(v[1] * 100, -32768, 32767),
            _clamp_int(v[2] * 100, -32768, 32767), _clamp_int(air * 100, 0, 65535),
            _clamp_int(air * 100, 0, 65535), _clamp_int(mg[0], -32768, 32767),
            _clamp_int(mg[1], -32768, 32767), _clamp_int(mg[2], -32768, 32767))

    def autopilot_version(self):
        """AUTOPILOT_VERSION (capabilities, PX4 v1.15.0, a uid from the sysid)."""
        uid = 0x5354524D4C000000 | self.sysid
        return mavlink.MAVLink_autopilot_version_message(
            CAPABILITIES, FLIGHT_SW_VERSION, FLIGHT_SW_VERSION, FLIGHT_SW_VERSION, 0,
            list(GIT_HASH), list(GIT_HASH), list(GIT_HASH), 0, 0, uid, [0] * 18)

    def protocol_version(self):
        """PROTOCOL_VERSION: MAVLink 2.0 (version 200, min 100, max 200), as PX4 answers."""
        return ProtocolVersionMessage(200, 100, 200, bytes(8), GIT_HASH)
