"""Offboard setpoint messages -> ``contract.setpoints`` kinds for the autopilot.

SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED/BODY_OFFSET_NED/BODY_FRD:
rotated by the current heading), SET_POSITION_TARGET_GLOBAL_INT (AMSL or relative to home),
SET_ATTITUDE_TARGET (attitude + thrust, or body rates + thrust) and the legacy
SET_ACTUATOR_CONTROL_TARGET.

Thrust and torque setpoints: PX4 removed SET_ACTUATOR_CONTROL_TARGET in v1.14 (PX4-Autopilot
PR 20837) and takes thrust/torque offboard setpoints only over uXRCE-DDS. Here the legacy
message is the thrust + torque route: group 0, controls[0..2] = roll, pitch, yaw torque
normalised to -1..1 of the airframe's full-scale moments, controls[3] = collective thrust
0..1 of the maximum total thrust; it becomes a ``ThrustMomentSetpoint`` (N, N m). MAVSDK's
``Offboard.set_actuator_control`` sends exactly this message.

A message that names an unsupported frame or type mask, or carries values that are not
finite, is refused and counted (``LinkStats.bad_setpoints``); nothing reaches the autopilot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from contract.frames import yaw_of
from contract.geodetic import GeodeticError, GeodeticOrigin, geodetic_to_ned
from contract.setpoints import (
    AttitudeSetpoint,
    PositionSetpoint,
    RateSetpoint,
    Setpoint,
    ThrustMomentSetpoint,
    VelocitySetpoint,
)
from sim_bridge.autopilot import Autopilot
from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link

_POS_IGNORE = 0b111
_VEL_IGNORE = 0b111 << 3
_ACC_IGNORE = 0b111 << 6
_YAW_IGNORE = mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
_YAW_RATE_IGNORE = mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
_RATES_IGNORE = 0b111
_ATT_IGNORE = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE

Handler = Callable[[Link, Any, float], None]


def body_yaw_to_ned(
    vec_frd: tuple[float, float, float], yaw_rad: float
) -> tuple[float, float, float]:
    """Rotate a vector given in MAVLink's BODY_NED frame (heading-aligned, z down) into NED."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    x, y, z = vec_frd
    return (c * x - s * y, s * x + c * y, z)


def full_scale_moments_nm(spec: Any) -> tuple[float, float, float]:
    """Largest roll, pitch, yaw moments [N m] the rotors can make (half of them at full thrust).

    The normalisation of SET_ACTUATOR_CONTROL_TARGET torques: +-1 maps to these values.
    """
    t = spec.max_thrust_n
    roll = 0.5 * sum(abs(r.y_m) for r in spec.rotors) * t
    pitch = 0.5 * sum(abs(r.x_m) for r in spec.rotors) * t
    yaw = 0.5 * len(spec.rotors) * spec.km_m * t
    return roll, pitch, yaw


def _finite(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _yaw_now(core: Any) -> float:
    w, x, y, z = (float(v) for v in core.estimate.q_wxyz)
    return yaw_of((w, x, y, z))


class OffboardDecoder:
    """Decodes the offboard setpoint messages and hands each setpoint to the autopilot.

    core: the SimCore (estimate for body frames and offsets, spec for actuator scaling);
    autopilot: receives ``offboard_setpoint(now, sp)``; origin: the local frame's geodetic
    origin; warn: a rate-limited warning sink for refused setpoints.
    """

    def __init__(self, core: Any, autopilot: Autopilot, origin: GeodeticOrigin,
                 warn: Callable[[str], None]):
        self.core = core
        self.autopilot = autopilot
        self.origin = origin
        self.warn = warn

    def handlers(self) -> dict[int, Handler]:
        """Message id -> handler for the setpoint messages."""
        m = mavlink
        return {
            m.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self.on_local,
            m.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: self.on_global,
            m.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: self.on_attitude,
            m.MAVLINK_MSG_ID_SET_ACTUATOR_CONTROL_TARGET: self.on_actuator,
        }

    def _reject(self, link: Link, why: str) -> None:
        link.stats.bad_setpoints += 1
        self.warn(f"{link.name}: setpoint ignored: {why}")

    def _setpoint(self, sp: Setpoint | None, now: float) -> None:
        if sp is None:
            return
        self.autopilot.offboard_setpoint(now, sp)

    def on_local(self, link: Link, msg: Any, now: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED."""
        mask = msg.type_mask
        frame = msg.coordinate_frame
        yaw_now = _yaw_now(self.core)
        if frame == mavlink.MAV_FRAME_LOCAL_NED:
            def rot(v):
                return v
            offset = None
        elif frame in (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED,
                       mavlink.MAV_FRAME_BODY_FRD):
            def rot(v):
                return body_yaw_to_ned(v, yaw_now)
            offset = tuple(float(x) for x in self.core.estimate.pos_ned_m)
        elif frame == mavlink.MAV_FRAME_LOCAL_OFFSET_NED:
            def rot(v):
                return v
            offset = tuple(float(x) for x in self.core.estimate.pos_ned_m)
        else:
            self._reject(link, f"SET_POSITION_TARGET_LOCAL_NED frame {frame} unsupported")
            return
        pos = (msg.x, msg.y, msg.z)
        vel = (msg.vx, msg.vy, msg.vz)
        acc = (msg.afx, msg.afy, msg.afz)
        yaw = None if mask & _YAW_IGNORE else _finite(msg.yaw)
        yaw_rate = None if mask & _YAW_RATE_IGNORE else _finite(msg.yaw_rate)
        if frame != mavlink.MAV_FRAME_LOCAL_NED and yaw is not None:
            yaw = yaw + yaw_now if frame != mavlink.MAV_FRAME_LOCAL_OFFSET_NED else yaw
        sp = _local_setpoint(mask, pos, vel, acc, yaw, yaw_rate, rot, offset)
        if sp is None:
            self._reject(
                link, f"SET_POSITION_TARGET_LOCAL_NED type_mask {mask} unsupported or not finite")
            return
        self._setpoint(sp, now)

    def on_global(self, link: Link, msg: Any, now: float) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT."""
        mask = msg.type_mask
        frame = msg.coordinate_frame
        offset = None
        pos = (0.0, 0.0, 0.0)
        if (mask & _POS_IGNORE) == 0:
            try:
                n, e, _ = geodetic_to_ned(self.origin, msg.lat_int * 1e-7,
                                          msg.lon_int * 1e-7, 0.0)
            except GeodeticError as exc:
                self._reject(link, f"SET_POSITION_TARGET_GLOBAL_INT: {exc}")
                return
            if frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                         mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT):
                down = float(self.autopilot.home_ned_m[2]) - msg.alt
            elif frame in (mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL):
                down = self.origin.alt_m - msg.alt
            else:
                self._reject(link, f"SET_POSITION_TARGET_GLOBAL_INT frame {frame} unsupported")
                return
            pos = (n, e, down)
        yaw = None if mask & _YAW_IGNORE else _finite(msg.yaw)
        yaw_rate = None if mask & _YAW_RATE_IGNORE else _finite(msg.yaw_rate)
        sp = _local_setpoint(mask, pos, (msg.vx, msg.vy, msg.vz), (msg.afx, msg.afy, msg.afz),
                             yaw, yaw_rate, lambda v: v, offset)
        if sp is None:
            self._reject(link, f"{msg.get_type()}: unusable values")
            return
        self._setpoint(sp, now)

    def on_attitude(self, link: Link, msg: Any, now: float) -> None:
        """SET_ATTITUDE_TARGET: attitude + thrust, or (attitude ignored) body rates + thrust."""
        mask = msg.type_mask
        thrust = float(msg.thrust)
        if not math.isfinite(thrust):
            self._reject(link, f"{msg.get_type()}: unusable values")
            return
        thrust = min(max(thrust, 0.0), 1.0)
        if mask & _ATT_IGNORE:
            rates = (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate)
            if (mask & _RATES_IGNORE) == _RATES_IGNORE or not all(map(math.isfinite, rates)):
                self._reject(link, f"{msg.get_type()}: unusable values")
                return
            sp: Setpoint = RateSetpoint(rates_frd_rad_s=tuple(float(r) for r in rates),
                                        thrust_norm=thrust)
        else:
            q = np.array(msg.q, dtype=float)
            n = float(np.linalg.norm(q))
            if not (math.isfinite(n) and n > 1e-6):
                self._reject(link, f"{msg.get_type()}: unusable values")
                return
            q = q / n
            sp = AttitudeSetpoint(q_wxyz=tuple(float(v) for v in q), thrust_norm=thrust)
        self._setpoint(sp, now)

    def on_actuator(self, link: Link, msg: Any, now: float) -> None:
        """SET_ACTUATOR_CONTROL_TARGET group 0 -> ThrustMomentSetpoint (see the module doc)."""
        if msg.group_mlx != 0:
            return
        c = [float(v) for v in msg.controls[:4]]
        if not all(math.isfinite(v) for v in c):
            self._reject(link, f"{msg.get_type()}: unusable values")
            return
        spec = self.core.spec
        full = full_scale_moments_nm(spec)
        moment = tuple(max(-1.0, min(1.0, c[i])) * full[i] for i in range(3))
        thrust = spec.thrust_norm_to_n(max(0.0, min(1.0, c[3])))
        self._setpoint(ThrustMomentSetpoint(thrust_n=thrust, moment_frd_nm=moment), now)


def _local_setpoint(mask, pos, vel, acc, yaw, yaw_rate, rot, offset) -> Setpoint | None:
    """The setpoint a POSITION_TARGET type mask selects (position wins over velocity)."""
    use_pos = (mask & _POS_IGNORE) == 0
    use_vel = (mask & _VEL_IGNORE) == 0
    force = mask & mavlink.POSITION_TARGET_TYPEMASK_FORCE_SET
    use_acc = (mask & _ACC_IGNORE) == 0 and not force
    vals = [*pos] if use_pos else []
    vals += [*vel] if use_vel else []
    vals += [*acc] if use_acc else []
    if not all(math.isfinite(v) for v in vals):
        return None
    if use_pos:
        p = rot(pos)
        if offset is not None:
            p = tuple(o + d for o, d in zip(offset, p, strict=True))
        return PositionSetpoint(
            pos_ned_m=tuple(float(v) for v in p),
            vel_ned_m_s=tuple(float(v) for v in rot(vel)) if use_vel else None,
            acc_ned_m_s2=tuple(float(v) for v in rot(acc)) if use_acc else None,
            yaw_rad=yaw,
            yaw_rate_rad_s=yaw_rate,
        )
    if use_vel:
        return VelocitySetpoint(
            vel_ned_m_s=tuple(float(v) for v in rot(vel)), yaw_rad=yaw,
            yaw_rate_rad_s=yaw_rate,
        )
    return None
