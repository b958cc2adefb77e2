"""(ours) ParamSet(validate=False) takes any finite value, so PX4's test parameters (velocity
P 20, tilt 10 deg) can drive the cascade; types stay checked, non-finite values stay refused."""

from __future__ import annotations

import math

import pytest

from airframe.params import ParamError, ParamSet, load_vehicle_params
from sim_bridge.control.cascade_gains import CascadeGains


def test_unvalidated_paramset_accepts_px4_test_values():
    ps = ParamSet(validate=False)
    ps.set("MPC_XY_VEL_P_ACC", 20.0)
    ps.set("MPC_TILTMAX_AIR", 10.0)
    ps.set("MPC_XY_P", 1e6)
    assert ps.get("MPC_XY_VEL_P_ACC") == 20.0 and ps.get("MPC_TILTMAX_AIR") == 10.0
    for bad in (math.nan, math.inf):
        with pytest.raises(ParamError):
            ps.set("MPC_XY_P", bad)
    with pytest.raises(ParamError):
        ps.set("MPC_USE_HTE", 0.5)  # INT32 stays integral


def test_validated_paramset_still_range_checks():
    with pytest.raises(ParamError, match="maximum"):
        ParamSet().set("MPC_XY_VEL_P_ACC", 20.0)


def test_cascade_reads_out_of_range_test_parameters():
    ps = ParamSet(validate=False)
    for name, value, ptype in load_vehicle_params("custom_hexa").entries():
        ps.set(name, value, ptype)
    ps.set("MPC_XY_VEL_P_ACC", 20.0)
    ps.set("MPC_TILTMAX_AIR", 10.0)
    g = CascadeGains.from_params(ps)
    assert g.vel_p[0] == 20.0 and g.tilt_max_rad == pytest.approx(math.radians(10.0))
