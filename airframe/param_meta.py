"""Metadata of the PX4 parameters our parameter files use: type, PX4 default, range, unit.

Values checked against PX4's parameter definitions (src/modules/*/...params.yaml and
module.yaml in PX4-Autopilot main, 2025). `default` is the value compiled into the firmware,
before any airframe script (rc.mc_defaults, for example, sets RTL_RETURN_ALT 30 and
RTL_DESCEND_ALT 10 with `param set-default`). `min`/`max` are None where PX4 gives no bound.
`values` lists the accepted codes of enum parameters; `bitmask_max` bounds bitmask parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class ParamType(IntEnum):
    """MAVLink MAV_PARAM_TYPE codes PX4 uses (also the last column of a QGC .params file)."""

    INT32 = 6
    REAL32 = 9


@dataclass(frozen=True)
class ParamMeta:
    """One PX4 parameter: name, MAVLink type, firmware default, bounds, unit, one-line meaning."""

    name: str
    type: ParamType
    default: float | int
    min: float | None
    max: float | None
    unit: str
    description: str
    values: tuple[int, ...] | None = None

    @property
    def is_int(self) -> bool:
        """True for INT32 parameters (enums, bitmasks, counts, integer seconds)."""
        return self.type is ParamType.INT32


def _f(name: str, default: float, lo: float | None, hi: float | None, unit: str, desc: str):
    return ParamMeta(name, ParamType.REAL32, float(default), lo, hi, unit, desc)


def _i(
    name: str,
    default: int,
    lo: int | None,
    hi: int | None,
    unit: str,
    desc: str,
    values: tuple[int, ...] | None = None,
):
    return ParamMeta(name, ParamType.INT32, int(default), lo, hi, unit, desc, values)


_TABLE: list[ParamMeta] = [
    # Multicopter position control: velocity and position loop gains.
    _f("MPC_XY_VEL_P_ACC", 1.8, 1.2, 5.0, "(m/s^2)/(m/s)", "Horizontal velocity error P gain"),
    _f("MPC_XY_VEL_I_ACC", 0.4, 0.0, 60.0, "(m/s^2)/m", "Horizontal velocity error I gain"),
    _f("MPC_XY_VEL_D_ACC", 0.2, 0.1, 2.0, "(m/s^2)/(m/s^2)", "Horizontal velocity error D gain"),
    _f("MPC_Z_VEL_P_ACC", 4.0, 2.0, 15.0, "(m/s^2)/(m/s)", "Vertical velocity error P gain"),
    _f("MPC_Z_VEL_I_ACC", 2.0, 0.2, 3.0, "(m/s^2)/m", "Vertical velocity error I gain"),
    _f("MPC_Z_VEL_D_ACC", 0.0, 0.0, 2.0, "(m/s^2)/(m/s^2)", "Vertical velocity error D gain"),
    _f("MPC_XY_P", 0.95, 0.0, 2.0, "1/s", "Horizontal position error P gain"),
    _f("MPC_Z_P", 1.0, 0.1, 1.5, "1/s", "Vertical position error P gain"),
    # Multicopter position control: limits.
    _f("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "m/s", "Maximum horizontal velocity, all modes"),
    _f("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s", "Maximum ascent velocity"),
    _f("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "m/s", "Maximum descent velocity"),
    _f("MPC_TILTMAX_AIR", 45.0, 20.0, 89.0, "deg", "Maximum tilt angle in air"),
    _f("MPC_THR_MIN", 0.12, 0.05, 0.5, "norm", "Minimum collective thrust in climb-rate modes"),
    _f("MPC_THR_MAX", 1.0, 0.0, 1.0, "norm", "Maximum collective thrust in climb-rate modes"),
    _f("MPC_THR_HOVER", 0.5, 0.1, 0.8, "norm", "Collective thrust to hover"),
    _f("MPC_ACC_HOR", 3.0, 2.0, 15.0, "m/s^2", "Horizontal acceleration, auto modes"),
    _f("MPC_ACC_HOR_MAX", 5.0, 2.0, 15.0, "m/s^2", "Maximum horizontal acceleration"),
    _f("MPC_ACC_UP_MAX", 4.0, 2.0, 15.0, "m/s^2", "Maximum upward acceleration"),
    _f("MPC_ACC_DOWN_MAX", 3.0, 2.0, 15.0, "m/s^2", "Maximum downward acceleration"),
    _f("MPC_JERK_MAX", 8.0, 0.5, 500.0, "m/s^3", "Maximum jerk in Position/Altitude mode"),
    _f("MPC_JERK_AUTO", 4.0, 1.0, 80.0, "m/s^3", "Jerk limit in autonomous modes"),
    _f("MPC_TKO_SPEED", 1.5, 1.0, 5.0, "m/s", "Takeoff climb rate"),
    _f("MPC_LAND_SPEED", 0.7, 0.6, None, "m/s", "Landing descent rate"),
    _f("MPC_LAND_ALT1", 10.0, 0.0, 122.0, "m", "Altitude below which landing descent slows"),
    _f("MPC_LAND_ALT2", 5.0, 0.0, 122.0, "m", "Altitude below which descent is MPC_LAND_SPEED"),
    _f("MPC_XY_CRUISE", 5.0, 3.0, 20.0, "m/s", "Default horizontal speed in autonomous modes"),
    _f("MPC_Z_V_AUTO_UP", 3.0, 0.5, 8.0, "m/s", "Ascent velocity in autonomous modes"),
    _f("MPC_Z_V_AUTO_DN", 1.5, 0.5, 4.0, "m/s", "Descent velocity in autonomous modes"),
    _f("MPC_YAWRAUTO_MAX", 60.0, 5.0, 360.0, "deg/s", "Maximum yaw rate in autonomous modes"),
    # Multicopter attitude control.
    _f("MC_ROLL_P", 4.0, 0.0, 12.0, "1/s", "Roll angle P gain (rad/s per rad)"),
    _f("MC_PITCH_P", 4.0, 0.0, 12.0, "1/s", "Pitch angle P gain (rad/s per rad)"),
    _f("MC_YAW_P", 2.8, 0.0, 5.0, "1/s", "Yaw angle P gain (rad/s per rad)"),
    _f("MC_YAW_WEIGHT", 0.4, 0.0, 1.0, "", "Yaw priority relative to roll/pitch"),
    _f("MC_ROLLRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Maximum roll rate"),
    _f("MC_PITCHRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Maximum pitch rate"),
    _f("MC_YAWRATE_MAX", 200.0, 0.0, 1800.0, "deg/s", "Maximum yaw rate"),
    # Multicopter rate control (torque output normalised, per rad/s of rate error).
    _f("MC_ROLLRATE_P", 0.15, 0.01, 0.5, "", "Roll rate P gain"),
    _f("MC_ROLLRATE_I", 0.2, 0.0, None, "", "Roll rate I gain"),
    _f("MC_ROLLRATE_D", 0.003, 0.0, 0.01, "", "Roll rate D gain"),
    _f("MC_ROLLRATE_K", 1.0, 0.01, 5.0, "", "Roll rate controller overall gain"),
    _f("MC_PITCHRATE_P", 0.15, 0.01, 0.6, "", "Pitch rate P gain"),
    _f("MC_PITCHRATE_I", 0.2, 0.0, None, "", "Pitch rate I gain"),
    _f("MC_PITCHRATE_D", 0.003, 0.0, None, "", "Pitch rate D gain"),
    _f("MC_PITCHRATE_K", 1.0, 0.01, 5.0, "", "Pitch rate controller overall gain"),
    _f("MC_YAWRATE_P", 0.2, 0.0, 0.6, "", "Yaw rate P gain"),
    _f("MC_YAWRATE_I", 0.1, 0.0, None, "", "Yaw rate I gain"),
    _f("MC_YAWRATE_D", 0.0, 0.0, None, "", "Yaw rate D gain"),
    _f("MC_YAWRATE_K", 1.0, 0.01, 5.0, "", "Yaw rate controller overall gain"),
    _f("MC_RR_INT_LIM", 0.3, 0.0, None, "", "Roll rate integrator limit"),
    _f("MC_PR_INT_LIM", 0.3, 0.0, None, "", "Pitch rate integrator limit"),
    _f("MC_YR_INT_LIM", 0.3, 0.0, None, "", "Yaw rate integrator limit"),
    # Also read by the simulator's PX4-like inner loops and flight tasks (sim_bridge).
    _f("MPC_THR_XY_MARG", 0.3, 0.0, 0.5, "norm", "Thrust kept for horizontal control"),
    _f("MPC_VELD_LP", 5.0, 0.0, 10.0, "Hz", "Velocity derivative low-pass cutoff (D term)"),
    _i("MPC_USE_HTE", 1, 0, 1, "", "Use the hover thrust estimate (else MPC_THR_HOVER)", (0, 1)),
    # Hover thrust estimator (mc_hover_thrust_estimator/hover_thrust_estimator_params.yaml).
    _f("HTE_HT_NOISE", 0.0036, 0.0001, 1.0, "normalized_thrust/s", "Hover thrust process noise"),
    _f("HTE_ACC_GATE", 3.0, 1.0, 10.0, "SD", "Gate size for acceleration fusion"),
    _f("HTE_HT_ERR_INIT", 0.1, 0.0, 1.0, "normalized_thrust",
       "1-sigma initial hover thrust uncertainty"),
    _f("HTE_VXY_THR", 10.0, 1.0, 20.0, "m/s", "Horizontal speed above which the noise grows"),
    _f("HTE_VZ_THR", 2.0, 1.0, 10.0, "m/s", "Vertical speed above which the noise grows"),
    _f("HTE_THR_RANGE", 0.2, 0.01, 0.4, "normalized_thrust", "Max deviation from MPC_THR_HOVER"),
    _f("IMU_DGYRO_CUTOFF", 30.0, 0.0, 1000.0, "Hz", "Angular acceleration low-pass (rate D)"),
    _f("LNDMC_TRIG_TIME", 1.0, 0.1, 10.0, "s", "Land detector trigger time"),
    _f("NAV_MC_ALT_RAD", 0.8, 0.05, 200.0, "m", "Multicopter altitude acceptance radius"),
    _f("NAV_ACC_RAD", 10.0, 0.05, 200.0, "m", "Waypoint acceptance radius"),
    # Mission, return, land detector.
    _f("MIS_TAKEOFF_ALT", 2.5, 0.0, None, "m", "Takeoff altitude above home"),
    _f("RTL_RETURN_ALT", 60.0, 0.0, None, "m", "Return altitude above home"),
    _f("RTL_DESCEND_ALT", 30.0, 2.0, None, "m", "Loiter altitude above home before landing"),
    _f("RTL_LAND_DELAY", 0.0, -1.0, 300.0, "s", "Hover time before landing (-1 = forever)"),
    _f("LNDMC_Z_VEL_MAX", 0.25, None, None, "m/s", "Land detector: max vertical speed"),
    _f("LNDMC_XY_VEL_MAX", 1.5, None, None, "m/s", "Land detector: max horizontal speed"),
    # Commander: offboard, datalink, manual control, arming.
    _f("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s", "Offboard setpoint loss timeout"),
    _i(
        "COM_OBL_RC_ACT", 0, 0, 7, "", "Offboard loss action (0 Pos 1 Alt 2 Stab 3 RTL "
        "4 Land 5 Hold 6 Term 7 Disarm)", tuple(range(8)),
    ),
    _i("COM_DL_LOSS_T", 10, 5, 300, "s", "GCS datalink loss timeout"),
    _i(
        "NAV_DLL_ACT", 0, 0, 6, "", "Datalink loss action (0 off 1 Hold 2 RTL 3 Land 5 Term "
        "6 Disarm)", (0, 1, 2, 3, 5, 6),
    ),
    _i(
        "COM_RC_IN_MODE", 3, 0, 8, "", "Manual control source (0 RC, 1 MAVLink, 3 first "
        "valid, 4 none, ...)", tuple(range(9)),
    ),
    _i(
        "NAV_RCL_ACT", 2, 1, 6, "", "Manual control loss action (1 Hold 2 RTL 3 Land 5 Term "
        "6 Disarm)", (1, 2, 3, 5, 6),
    ),
    _i("COM_RCL_EXCEPT", 0, 0, 31, "", "Modes ignoring manual control loss (bit 2 Offboard)"),
    _i("COM_DLL_EXCEPT", 0, 0, 31, "", "Modes ignoring datalink loss (bit 2 Offboard)"),
    _f("COM_DISARM_LAND", 2.0, None, None, "s", "Auto-disarm delay after landing (<=0 off)"),
    _f("COM_DISARM_PRFLT", 10.0, None, None, "s", "Auto-disarm if no takeoff after arming"),
    _i("COM_ARM_WO_GPS", 1, 0, 2, "", "Arming without GNSS (0 deny, 1 warn, 2 allow)", (0, 1, 2)),
    _i(
        "COM_LOW_BAT_ACT", 0, 0, 3, "", "Battery failsafe (0 warn, 2 Land, 3 RTL then Land)",
        (0, 2, 3),
    ),
    # Geofence.
    _i(
        "GF_ACTION", 2, 0, 5, "", "Geofence breach action (0 none 1 warn 2 Hold 3 RTL 4 Term "
        "5 Land)", tuple(range(6)),
    ),
    _f("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "Max horizontal distance from home (0 off)"),
    _f("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "Max height above home (0 off)"),
    _i("GF_SOURCE", 0, 0, 1, "", "Geofence position source (0 estimate, 1 GNSS)", (0, 1)),
    _i("GF_PREDICT", 0, 0, 1, "", "Geofence breach prediction (0 off: not simulated)", (0, 1)),
    _i("RTL_TYPE", 0, 0, 3, "", "Return type (0 closest safe point: home or rally point, direct)",
       tuple(range(4))),
    # Airframe, control allocation, identity.
    _i("SYS_AUTOSTART", 0, 0, 9999999, "", "Airframe script id run at boot"),
    _i("MAV_TYPE", 0, 0, 27, "", "MAVLink vehicle type (13 hexarotor)"),
    # Always present on PX4 (ground stations read them): identity, HITL, logging, failures.
    _i("MAV_SYS_ID", 1, 1, 250, "", "MAVLink system ID (SITL instance i: 1 + i)"),
    _i("SYS_HITL", 0, -1, 2, "", "HITL/SIH mode (-1 external HITL, 0 off, 1 HITL, 2 SIH)",
       (-1, 0, 1, 2)),
    _i("SDLOG_MODE", 0, -1, 4, "", "Logging mode (-1 off, 0 armed until disarm, 1 boot "
       "until disarm, 2 boot until shutdown, 3 AUX1, 4 first arm until shutdown)",
       (-1, 0, 1, 2, 3, 4)),
    _i("SYS_FAILURE_EN", 0, 0, 1, "", "Enable failure injection (MAV_CMD_INJECT_FAILURE)",
       (0, 1)),
    _i("SYS_HAS_MAG", 1, 0, 4, "", "Number of magnetometers required"),
    _i("CA_AIRFRAME", 0, 0, None, "", "Control allocation airframe (0 multirotor)"),
    _i("CA_ROTOR_COUNT", 0, 0, 12, "", "Number of rotors", tuple(range(13))),
    # Battery.
    _i("BAT1_N_CELLS", 0, 0, 16, "", "Battery 1 series cells (0 unknown)"),
    _f("BAT1_CAPACITY", -1.0, -1.0, 100000.0, "mAh", "Battery 1 capacity (-1 unknown)"),
    _f("BAT1_V_CHARGED", 4.05, None, None, "V", "Battery 1 full cell voltage (under load)"),
    _f("BAT1_V_EMPTY", 3.6, None, None, "V", "Battery 1 empty cell voltage (under load)"),
    _f("BAT_LOW_THR", 0.15, 0.12, 0.5, "norm", "Low battery threshold (warning)"),
    _f("BAT_CRIT_THR", 0.07, 0.05, 0.5, "norm", "Critical battery threshold (failsafe)"),
    _f("BAT_EMERGEN_THR", 0.05, 0.03, 0.5, "norm", "Emergency battery threshold (land)"),
]

# PX4 control allocation rotors are 0-based: CA_ROTOR0_PX ... CA_ROTOR11_PX. Body FRD metres.
for _k in range(6):
    _TABLE += [
        _f(f"CA_ROTOR{_k}_PX", 0.0, -100.0, 100.0, "m", f"Rotor {_k} x position (forward)"),
        _f(f"CA_ROTOR{_k}_PY", 0.0, -100.0, 100.0, "m", f"Rotor {_k} y position (right)"),
        _f(f"CA_ROTOR{_k}_PZ", 0.0, -100.0, 100.0, "m", f"Rotor {_k} z position (down)"),
        _f(f"CA_ROTOR{_k}_KM", 0.05, -1.0, 1.0, "", f"Rotor {_k} moment ratio (+CCW, -CW)"),
        _f(f"CA_ROTOR{_k}_CT", 6.5, 0.0, 100.0, "N", f"Rotor {_k} thrust coefficient (T=CT*u^2)"),
    ]
for _k in range(1, 7):
    _TABLE.append(
        _i(f"PWM_MAIN_FUNC{_k}", 0, 0, None, "", f"PWM main output {_k} function (10{_k} Motor)")
    )

PARAM_META: dict[str, ParamMeta] = {m.name: m for m in _TABLE}
if len(PARAM_META) != len(_TABLE):  # a duplicated definition above is a programming error
    raise RuntimeError("duplicate parameter in airframe.param_meta table")
del _k


def param_meta(name: str) -> ParamMeta | None:
    """Metadata of `name`, or None if the parameter is not described here."""
    return PARAM_META.get(name)
