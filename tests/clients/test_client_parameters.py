"""Parameters and health the way ground stations read them (MAVSDK param plugin, pymavlink).

PX4 always has MAV_SYS_ID, SYS_HITL and SDLOG_MODE; a PARAM_SET of a name it does not have
is answered with PARAM_ERROR (MAV_PARAM_ERROR_DOES_NOT_EXIST, PX4 ``mavlink_parameters.cpp``)
instead of silence; SYS_STATUS reports the geofence health component (present, enabled,
healthy while inside the fence), so a ground station does not show a breach at connect.
"""

from __future__ import annotations

import os
import time

from client_kit import connect
from mavsdk.asyncio.plugins.param import ParamAsync

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

GEOFENCE = 1 << 20  # MAV_SYS_STATUS_GEOFENCE


async def test_px4s_always_present_parameters_read_with_mavsdk(sim_factory):
    sim = sim_factory(speed=1.0)
    async with connect(sim.url) as (_sdk, system, _h):
        param = ParamAsync(system)
        assert await param.get_param_int("MAV_SYS_ID") == 1
        assert await param.get_param_int("SYS_HITL") == 0
        assert await param.get_param_int("SDLOG_MODE") == 0


def test_unknown_param_set_answered_with_param_error_and_geofence_health(sim_factory):
    sim = sim_factory(speed=1.0)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{sim.api_port}", source_system=255,
                                     source_component=190)
    try:
        hb = gcs.wait_heartbeat(timeout=10)
        assert hb is not None
        st = gcs.recv_match(type="SYS_STATUS", blocking=True, timeout=5)
        assert st.onboard_control_sensors_present & GEOFENCE
        assert st.onboard_control_sensors_enabled & GEOFENCE
        assert st.onboard_control_sensors_health & GEOFENCE
        t0 = time.monotonic()
        gcs.mav.param_set_send(1, 1, b"NOT_A_PX4_PARAM", 1.0,
                               mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        err = gcs.recv_match(type="PARAM_ERROR", blocking=True, timeout=3)
        assert err is not None, "unknown PARAM_SET not answered"
        assert err.param_id == "NOT_A_PX4_PARAM" and err.param_index == -1
        assert err.error == mavutil.mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST
        assert err.target_system == 255 and err.target_component == 190
        print(f"PARAM_ERROR after {time.monotonic() - t0:.3f} s")
    finally:
        gcs.close()
