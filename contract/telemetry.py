"""What a ground station knows of a vehicle: the latest telemetry snapshot and the link rule.

Built by every Vehicle implementation (MAVSDK over MAVLink, the in-process simulator) from
what the autopilot reports; read by the guidance loop, the runner, the web GCS and records.
Frames and units: local NED metres and m/s relative to the autopilot's local origin; yaw in
radians, 0 = north, clockwise positive; times in seconds on the vehicle's clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from contract.modes import FlightMode, LandedState

Vec3 = tuple[float, float, float]

LINK_LOST_AFTER_S = 3.5
"""A GCS declares the link lost after this long without a HEARTBEAT from the autopilot
(QGroundControl's rule). Only the autopilot's own HEARTBEAT counts: a SiK radio keeps injecting
RADIO_STATUS (sysid 51) after the far side died, so it is no sign of life."""


@dataclass(frozen=True, slots=True)
class Health:
    """Pre-flight health as the autopilot reports it (SYS_STATUS bits, HOME_POSITION)."""

    local_position_ok: bool = False
    global_position_ok: bool = False
    home_position_ok: bool = False
    armable: bool = False
    sensors_ok: bool = False


@dataclass(frozen=True, slots=True)
class Battery:
    """Battery voltage [V] and remaining charge [0..1], None when unknown."""

    voltage_v: float | None = None
    remaining_frac: float | None = None


@dataclass(frozen=True, slots=True)
class GpsStatus:
    """The GNSS receiver's state as GPS_RAW_INT reports it.

    fix_type: MAVLink GPS_FIX_TYPE (0 no GPS, 1 no fix, 2 2D, 3 3D, 4 DGPS, 5 RTK float,
    6 RTK fixed); satellites: visible satellites (None: unknown); hdop / vdop: dilution of
    precision, dimensionless (GPS_RAW_INT eph / epv divided by 100; None: unknown).
    """

    fix_type: int = 0
    satellites: int | None = None
    hdop: float | None = None
    vdop: float | None = None


@dataclass(frozen=True, slots=True)
class RadioStatus:
    """A telemetry radio's own report (RADIO_STATUS, e.g. a SiK radio, sysid 51).

    rssi / remrssi: local and remote signal strength, noise / remnoise: local and remote
    noise, all in the radio's units (SiK: 0..255, about dBm = x / 1.9 - 127; 255 unknown);
    rxerrors: receive errors; fixed: packets corrected by error correction; txbuf: free
    transmit buffer [%].
    """

    rssi: int
    remrssi: int
    noise: int
    remnoise: int
    rxerrors: int = 0
    fixed: int = 0
    txbuf: int = 100


@dataclass(frozen=True, slots=True)
class StatusMessage:
    """One STATUSTEXT: arrival time [s, vehicle clock], severity name and text."""

    t_s: float
    severity: str
    text: str


@dataclass(frozen=True, slots=True)
class VehicleSnapshot:
    """The latest known state of the vehicle, each part stamped with its arrival time.

    t_s: clock time the snapshot was taken [s]. ``*_t_s`` fields: clock time the sample
    arrived (None: never). pos/vel: the autopilot's estimate in local NED [m, m/s].
    ``position_samples`` counts position samples received so far (tells fresh from repeated).
    yaw_rad / q_wxyz (body FRD -> NED) / omega_frd_rad_s [rad/s]: attitude and body rates.
    ``reset_counter``: the estimator's reset counter (ODOMETRY), None when not reported.
    ``truth_pos_ned_m``: ground truth in the same local NED frame, when the vehicle has it.
    ``mode_t_s``: arrival time of the last flight-mode report (heartbeat).
    ``heartbeat_t_s`` / ``heartbeats``: arrival time and count of the HEARTBEATs from the
    autopilot itself (its sysid and compid; nothing else counts as life, RADIO_STATUS from
    the radio least of all). None / 0: the vehicle does not report them.
    ``gps`` / ``gps_t_s``: the GNSS receiver (GPS_RAW_INT) and its arrival time.
    ``radio`` / ``radio_t_s``: the last RADIO_STATUS of a telemetry radio (None: no radio).
    ``origin_lla``: the local frame's geodetic origin (GPS_GLOBAL_ORIGIN, else home) as
    (latitude [deg], longitude [deg], altitude AMSL [m]); None while unknown.
    """

    t_s: float
    connected: bool = False
    pos_ned_m: Vec3 | None = None
    vel_ned_m_s: Vec3 | None = None
    pos_t_s: float | None = None
    position_samples: int = 0
    yaw_rad: float | None = None
    q_wxyz: tuple[float, float, float, float] | None = None
    omega_frd_rad_s: Vec3 | None = None
    attitude_t_s: float | None = None
    armed: bool = False
    flight_mode: FlightMode = FlightMode.UNKNOWN
    mode_t_s: float | None = None
    landed_state: LandedState = LandedState.UNDEFINED
    health: Health = field(default_factory=Health)
    battery: Battery = field(default_factory=Battery)
    reset_counter: int | None = None
    truth_pos_ned_m: Vec3 | None = None
    truth_t_s: float | None = None
    status_texts: tuple[StatusMessage, ...] = ()
    heartbeat_t_s: float | None = None
    heartbeats: int = 0
    gps: GpsStatus = field(default_factory=GpsStatus)
    gps_t_s: float | None = None
    radio: RadioStatus | None = None
    radio_t_s: float | None = None
    origin_lla: tuple[float, float, float] | None = None

    def position_age_s(self, now_s: float) -> float:
        """Seconds since the last position sample arrived (inf if none ever did)."""
        if self.pos_t_s is None:
            return float("inf")
        return now_s - self.pos_t_s

    def heartbeat_age_s(self, now_s: float | None = None) -> float:
        """Seconds since the autopilot's last HEARTBEAT arrived, at now_s (default: the
        snapshot time); inf if none ever did."""
        if self.heartbeat_t_s is None:
            return float("inf")
        return (self.t_s if now_s is None else now_s) - self.heartbeat_t_s

    def link_ok(self, lost_after_s: float = LINK_LOST_AFTER_S, now_s: float | None = None) -> bool:
        """True while the autopilot's last HEARTBEAT is at most lost_after_s [s] old."""
        return self.heartbeat_age_s(now_s) <= lost_after_s


def link_lost_refusal(
    snap: VehicleSnapshot, action: str, lost_after_s: float = LINK_LOST_AFTER_S
) -> str | None:
    """Why ``action`` must not be sent now (None: send it): a command issued while the link is
    lost is refused at once, never queued to go out when the link returns."""
    if snap.heartbeat_t_s is None or snap.link_ok(lost_after_s):
        return None
    return (
        f"link lost: no HEARTBEAT from the autopilot for {snap.heartbeat_age_s():.1f} s "
        f"(limit {lost_after_s:g} s); {action} not sent (commands are never queued for the "
        "link's return)"
    )
