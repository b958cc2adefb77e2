"""The world file's ``sensors`` section: which range sensors the airframe carries.

``RangefinderConfig``: one forward beam (DISTANCE_SENSOR, orientation MAV_SENSOR_ROTATION_NONE
unless yaw_deg says otherwise); ``ScannerConfig``: a 360 deg planar scanner of ``sectors``
bins (OBSTACLE_DISTANCE, frame MAV_FRAME_BODY_FRD, one ray per bin at its centre, bin i at
angle_offset_deg + i x 360/sectors clockwise from the nose). Distances [m], rates [Hz],
noise: gaussian standard deviation [m]. ``Dropout``: a window in which a sensor sends nothing
(the GCS sees its data go stale). ``FalseEcho``: a spurious return in one frame (the first
frame at or after t_s), at a body bearing [deg] and distance [m]. ``frame_loss``: the
probability that a frame is lost (seeded). Parsing reuses the world loader's reader, so
errors name the file and the location (sim_bridge.world.WorldError).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

SENSOR_NAMES = ("rangefinder", "scanner")


@dataclass(frozen=True)
class RangefinderConfig:
    """A single-beam rangefinder (min/max distance [m], rate [Hz], noise [m], fov [deg],
    mounting yaw [deg] clockwise from the nose: 0, 45, ... 315)."""

    min_m: float = 0.2
    max_m: float = 12.0
    rate_hz: float = 20.0
    noise_m: float = 0.02
    fov_deg: float = 3.0
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class ScannerConfig:
    """A planar 360 deg scanner: ``sectors`` bins (72: 5 deg), min/max [m], rate [Hz], noise
    [m], angle offset of bin 0 [deg clockwise from the nose]."""

    sectors: int = 72
    min_m: float = 0.2
    max_m: float = 10.0
    rate_hz: float = 10.0
    noise_m: float = 0.02
    angle_offset_deg: float = 0.0

    @property
    def increment_deg(self) -> float:
        """Angular width of one bin [deg]."""
        return 360.0 / self.sectors


@dataclass(frozen=True)
class Dropout:
    """Sensor ``sensor`` ("rangefinder", "scanner" or "all") sends nothing on [t0, t1)."""

    sensor: str
    t_start_s: float
    t_end_s: float | None

    def covers(self, sensor: str, t_s: float) -> bool:
        """True when this dropout silences ``sensor`` at t_s."""
        return (self.sensor in ("all", sensor) and t_s >= self.t_start_s
                and (self.t_end_s is None or t_s < self.t_end_s))


@dataclass(frozen=True)
class FalseEcho:
    """One spurious return: the first frame of ``sensor`` at or after t_s reports distance_m
    at body bearing bearing_deg (the scanner bin containing it; the rangefinder's beam)."""

    sensor: str
    t_s: float
    bearing_deg: float
    distance_m: float


@dataclass(frozen=True)
class SensorsConfig:
    """The range sensors of one world (None: that sensor is not fitted)."""

    rangefinder: RangefinderConfig | None = None
    scanner: ScannerConfig | None = None
    dropouts: tuple[Dropout, ...] = ()
    false_echoes: tuple[FalseEcho, ...] = ()
    frame_loss: float = 0.0
    latency_s: float = 0.0


def _rangefinder(r: Any, v: Any, where: str) -> RangefinderConfig:
    d = r.obj(v, where, ("min_m", "max_m", "rate_hz", "noise_m", "fov_deg", "yaw_deg"))
    base = RangefinderConfig()
    cfg = RangefinderConfig(
        r.num(d.get("min_m", base.min_m), f"{where}.min_m", nonneg=True),
        r.num(d.get("max_m", base.max_m), f"{where}.max_m", positive=True),
        r.num(d.get("rate_hz", base.rate_hz), f"{where}.rate_hz", positive=True),
        r.num(d.get("noise_m", base.noise_m), f"{where}.noise_m", nonneg=True),
        r.num(d.get("fov_deg", base.fov_deg), f"{where}.fov_deg", positive=True),
        r.num(d.get("yaw_deg", base.yaw_deg), f"{where}.yaw_deg"),
    )
    if cfg.max_m <= cfg.min_m:
        raise r.fail(f"{where}.max_m", f"must be > min_m ({cfg.min_m}), got {cfg.max_m}")
    if cfg.max_m > 655.0:
        raise r.fail(f"{where}.max_m", f"must fit MAVLink's uint16 cm (<= 655), got {cfg.max_m}")
    if cfg.yaw_deg % 45.0:
        raise r.fail(f"{where}.yaw_deg", f"must be a multiple of 45 (MAV_SENSOR_ORIENTATION "
                     f"yaw rotations), got {cfg.yaw_deg}")
    return cfg


def _scanner(r: Any, v: Any, where: str) -> ScannerConfig:
    d = r.obj(v, where, ("sectors", "min_m", "max_m", "rate_hz", "noise_m", "angle_offset_deg"))
    base = ScannerConfig()
    sectors = d.get("sectors", base.sectors)
    if isinstance(sectors, bool) or not isinstance(sectors, int) or not 1 <= sectors <= 72:
        raise r.fail(f"{where}.sectors", f"must be an integer 1..72 (OBSTACLE_DISTANCE holds "
                     f"72 bins), got {sectors!r}")
    cfg = ScannerConfig(
        sectors,
        r.num(d.get("min_m", base.min_m), f"{where}.min_m", nonneg=True),
        r.num(d.get("max_m", base.max_m), f"{where}.max_m", positive=True),
        r.num(d.get("rate_hz", base.rate_hz), f"{where}.rate_hz", positive=True),
        r.num(d.get("noise_m", base.noise_m), f"{where}.noise_m", nonneg=True),
        r.num(d.get("angle_offset_deg", base.angle_offset_deg), f"{where}.angle_offset_deg"),
    )
    if cfg.max_m <= cfg.min_m:
        raise r.fail(f"{where}.max_m", f"must be > min_m ({cfg.min_m}), got {cfg.max_m}")
    if cfg.max_m > 655.0:
        raise r.fail(f"{where}.max_m", f"must fit MAVLink's uint16 cm (<= 655), got {cfg.max_m}")
    return cfg


def _sensor_name(r: Any, v: Any, where: str, allow_all: bool) -> str:
    names = (*SENSOR_NAMES, "all") if allow_all else SENSOR_NAMES
    if v not in names:
        raise r.fail(where, f"must be one of {list(names)}, got {v!r}")
    return str(v)


def sensors_from_dict(r: Any, v: Any, where: str = "sensors") -> SensorsConfig:
    """The ``sensors`` section (``r``: the world loader's reader)."""
    d: Mapping[str, Any] = r.obj(v, where, ("rangefinder", "scanner", "dropouts",
                                            "false_echoes", "frame_loss", "latency_s"))
    rf = _rangefinder(r, d["rangefinder"], f"{where}.rangefinder") if "rangefinder" in d else None
    sc = _scanner(r, d["scanner"], f"{where}.scanner") if "scanner" in d else None
    dropouts = []
    raw = d.get("dropouts", [])
    if not isinstance(raw, list):
        raise r.fail(f"{where}.dropouts", "expected a list")
    for i, x in enumerate(raw):
        w = f"{where}.dropouts[{i}]"
        x = r.obj(x, w, ("sensor", "t_start_s", "t_end_s"))
        win = r.window({k: x[k] for k in ("t_start_s", "t_end_s") if k in x}, w)
        dropouts.append(Dropout(_sensor_name(r, x.get("sensor", "all"), f"{w}.sensor", True),
                                win.t_start_s, win.t_end_s))
    echoes = []
    raw = d.get("false_echoes", [])
    if not isinstance(raw, list):
        raise r.fail(f"{where}.false_echoes", "expected a list")
    for i, x in enumerate(raw):
        w = f"{where}.false_echoes[{i}]"
        x = r.obj(x, w, ("sensor", "t_s", "bearing_deg", "distance_m"))
        echoes.append(FalseEcho(
            _sensor_name(r, x.get("sensor", "scanner"), f"{w}.sensor", False),
            r.num(r.req(x, "t_s", w), f"{w}.t_s", nonneg=True),
            r.num(x.get("bearing_deg", 0.0), f"{w}.bearing_deg"),
            r.num(r.req(x, "distance_m", w), f"{w}.distance_m", nonneg=True),
        ))
    loss = r.num(d.get("frame_loss", 0.0), f"{where}.frame_loss", nonneg=True)
    if loss >= 1.0:
        raise r.fail(f"{where}.frame_loss", f"must be < 1, got {loss}")
    latency = r.num(d.get("latency_s", 0.0), f"{where}.latency_s", nonneg=True)
    return SensorsConfig(rf, sc, tuple(dropouts), tuple(echoes), loss, latency)
