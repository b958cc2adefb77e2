"""What a MAVSDK user's script does first: connect, wait for health, read positions.

``connect(url)`` is MAVSDK 4.x's documented start (a ground-station ``Mavsdk`` with one
connection and its first autopilot); ``truth_ned`` turns MAVSDK ground truth into local NED
metres around the simulator's home (PX4 SITL's Zurich origin).
"""

from __future__ import annotations

from bridge_fixtures import first_where, mavsdk_at
from mavsdk.plugins.telemetry import FlightMode

from contract.geodetic import geodetic_to_ned
from sim_bridge.mavlink.config import PX4_SITL_HOME


def connect(url: str, timeout_s: float = 15.0):
    """(mavsdk, system, handle) for the first autopilot at ``url`` (udpin://...): the suite's
    one MAVSDK start (bridge_fixtures.mavsdk_at), as a user's script does it."""
    return mavsdk_at(url, timeout_s)


async def first(agen, predicate=lambda _v: True, timeout_s: float = 20.0):
    """First value of a MAVSDK subscription satisfying ``predicate`` (TimeoutError if none)."""
    return await first_where(agen, predicate, timeout_s)


async def truth_ned(telemetry) -> tuple[float, float, float]:
    """The simulator's true position [m, local NED around PX4 SITL's home]."""
    g = await first(telemetry.subscribe_ground_truth(), timeout_s=5.0)
    return geodetic_to_ned(PX4_SITL_HOME, g.latitude_deg, g.longitude_deg,
                           g.absolute_altitude_m)


async def take_off_to_hold(action, telemetry, altitude_m: float) -> None:
    """Wait for health, arm and take off to ``altitude_m`` [m]; returns once the vehicle holds
    there (flight mode HOLD, as PX4 enters after a take-off)."""
    await first(telemetry.subscribe_health_all_ok(), bool, 20)
    await action.set_takeoff_altitude(altitude_m)
    await action.arm()
    await action.takeoff()
    await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30)


def result_name(err) -> str:
    """Name of the result a MAVSDK plugin error carries (e.g. COMMAND_DENIED)."""
    result = err.result
    return getattr(result, "name", None) or result.result.name


def latlon_of(north: float, east: float) -> tuple[float, float]:
    """(lat, lon) [deg] of a point north/east [m] of PX4 SITL's home."""
    from contract.geodetic import ned_to_geodetic
    from sim_bridge.mavlink.config import PX4_SITL_HOME

    lat, lon, _ = ned_to_geodetic(PX4_SITL_HOME, north, east, 0.0)
    return lat, lon


def rally_point(seq: int, north: float, east: float, alt_m: float):
    """A MAVSDK mission_raw rally item at north/east [m] of home, alt_m above it."""
    from mavsdk.plugins import mission_raw

    lat, lon = latlon_of(north, east)
    # frame 6 GLOBAL_RELATIVE_ALT_INT, command 5100 NAV_RALLY_POINT, mission type 2 rally
    return mission_raw.MissionItem(seq, 6, 5100, 0, 1, 0.0, 0.0, 0.0, 0.0,
                                   int(round(lat * 1e7)), int(round(lon * 1e7)), alt_m, 2)
