"""The cascade's gains and limits from PX4 parameters, in SI units and radians.

`CascadeGains.from_params` reads every PX4 parameter `sim_bridge.control.cascade.Cascade`
uses (MPC_* position and velocity control, MC_* attitude and rate control, IMU_DGYRO_CUTOFF,
the hover-thrust estimator's HTE_*), degrees converted to radians and the rate gains scaled
by MC_*RATE_K as PX4 does; `param_value` gives one parameter, falling back to PX4's firmware
default (airframe.param_meta). Pure: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from airframe.param_meta import PARAM_META
from airframe.params import ParamSet
from contract.frames import Vec
from sim_bridge.control.hover_thrust_estimator import HTE_DEFAULTS

# PX4 parameters the cascade reads that param_meta does not list: PX4's firmware defaults
_EXTRA_DEFAULTS = {
    "MC_AIRMODE": 0.0,
    "MC_ROLLRATE_FF": 0.0,
    "MC_PITCHRATE_FF": 0.0,
    "MC_YAWRATE_FF": 0.0,
    **HTE_DEFAULTS,
}


def param_value(params: ParamSet, name: str) -> float:
    """Value of a PX4 parameter: from `params`, else PX4's firmware default (param_meta)."""
    if name in params:
        return float(params.get(name))
    meta = PARAM_META.get(name)
    if meta is None and name in _EXTRA_DEFAULTS:
        return _EXTRA_DEFAULTS[name]
    if meta is None:
        raise KeyError(f"parameter {name!r} is neither in the parameter set nor in param_meta")
    return float(meta.default)


@dataclass(frozen=True, slots=True)
class CascadeGains:
    """Gains and limits of the cascade in SI units / radians (built from PX4 parameters)."""

    pos_p: Vec
    vel_p: Vec
    vel_i: Vec
    vel_d: Vec
    vel_max_xy: float
    vel_max_up: float
    vel_max_down: float
    veld_lp_hz: float
    tilt_max_rad: float
    thr_min: float
    thr_max: float
    thr_xy_margin: float
    use_hover_estimate: bool
    thr_hover_param: float
    att_p: Vec
    yaw_weight: float
    rate_max: Vec
    rate_p: Vec
    rate_i: Vec
    rate_d: Vec
    rate_int_lim: Vec
    dgyro_cutoff_hz: float
    rate_ff: Vec = (0.0, 0.0, 0.0)
    airmode: int = 0

    @classmethod
    def from_params(cls, params: ParamSet) -> CascadeGains:
        """Read every gain and limit from PX4 parameter names (degrees converted to radians)."""

        def p(name: str) -> float:
            return param_value(params, name)

        k = (p("MC_ROLLRATE_K"), p("MC_PITCHRATE_K"), p("MC_YAWRATE_K"))
        return cls(
            pos_p=(p("MPC_XY_P"), p("MPC_XY_P"), p("MPC_Z_P")),
            vel_p=(p("MPC_XY_VEL_P_ACC"), p("MPC_XY_VEL_P_ACC"), p("MPC_Z_VEL_P_ACC")),
            vel_i=(p("MPC_XY_VEL_I_ACC"), p("MPC_XY_VEL_I_ACC"), p("MPC_Z_VEL_I_ACC")),
            vel_d=(p("MPC_XY_VEL_D_ACC"), p("MPC_XY_VEL_D_ACC"), p("MPC_Z_VEL_D_ACC")),
            vel_max_xy=p("MPC_XY_VEL_MAX"),
            vel_max_up=p("MPC_Z_VEL_MAX_UP"),
            vel_max_down=p("MPC_Z_VEL_MAX_DN"),
            veld_lp_hz=p("MPC_VELD_LP"),
            tilt_max_rad=math.radians(p("MPC_TILTMAX_AIR")),
            thr_min=p("MPC_THR_MIN"),
            thr_max=p("MPC_THR_MAX"),
            thr_xy_margin=p("MPC_THR_XY_MARG"),
            use_hover_estimate=p("MPC_USE_HTE") >= 0.5,
            thr_hover_param=p("MPC_THR_HOVER"),
            att_p=(p("MC_ROLL_P"), p("MC_PITCH_P"), p("MC_YAW_P")),
            yaw_weight=min(max(p("MC_YAW_WEIGHT"), 0.0), 1.0),
            rate_max=(math.radians(p("MC_ROLLRATE_MAX")), math.radians(p("MC_PITCHRATE_MAX")),
                      math.radians(p("MC_YAWRATE_MAX"))),
            rate_p=(k[0] * p("MC_ROLLRATE_P"), k[1] * p("MC_PITCHRATE_P"),
                    k[2] * p("MC_YAWRATE_P")),
            rate_i=(k[0] * p("MC_ROLLRATE_I"), k[1] * p("MC_PITCHRATE_I"),
                    k[2] * p("MC_YAWRATE_I")),
            rate_d=(k[0] * p("MC_ROLLRATE_D"), k[1] * p("MC_PITCHRATE_D"),
                    k[2] * p("MC_YAWRATE_D")),
            rate_int_lim=(p("MC_RR_INT_LIM"), p("MC_PR_INT_LIM"), p("MC_YR_INT_LIM")),
            dgyro_cutoff_hz=p("IMU_DGYRO_CUTOFF"),
            rate_ff=(p("MC_ROLLRATE_FF"), p("MC_PITCHRATE_FF"), p("MC_YAWRATE_FF")),
            airmode=int(p("MC_AIRMODE")),
        )
