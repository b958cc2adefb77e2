"""The simulated vehicle's MAVLink 2 endpoint (like PX4 SITL), one module per room.

``config`` (options, ports, default home), ``dialect`` (pymavlink ``common`` as ``mavlink``),
``links`` (UDP/serial transports, counters, broadcast + STATUSTEXT), ``streams`` (PX4 rate
profiles, per-link schedules, message intervals), ``telemetry`` (message builders),
``commands`` (COMMAND_LONG/INT -> autopilot, COMMAND_ACK), ``offboard`` (setpoint messages
-> contract setpoints), ``params`` and ``missions`` (their protocols) and ``endpoint``
(``MavlinkBridge``, the select loop that composes them). Import from this package.
"""

from sim_bridge.mavlink.config import (
    API_PORT_BASE,
    GCS_PORT_BASE,
    PX4_SITL_HOME,
    BridgeConfig,
    BridgeConfigError,
    build_core,
    parse_serial,
)
from sim_bridge.mavlink.dialect import COMP_ID, mavlink
from sim_bridge.mavlink.endpoint import MavlinkBridge
from sim_bridge.mavlink.links import Link, LinkStats, SerialLink, UdpLink
from sim_bridge.mavlink.offboard import body_yaw_to_ned, full_scale_moments_nm
from sim_bridge.mavlink.streams import NORMAL_RATES_HZ, ONBOARD_RATES_HZ, STREAM_IDS, STREAM_NAMES

__all__ = [
    "API_PORT_BASE",
    "COMP_ID",
    "GCS_PORT_BASE",
    "NORMAL_RATES_HZ",
    "ONBOARD_RATES_HZ",
    "PX4_SITL_HOME",
    "STREAM_IDS",
    "STREAM_NAMES",
    "BridgeConfig",
    "BridgeConfigError",
    "Link",
    "LinkStats",
    "MavlinkBridge",
    "SerialLink",
    "UdpLink",
    "body_yaw_to_ned",
    "build_core",
    "full_scale_moments_nm",
    "mavlink",
    "parse_serial",
]
