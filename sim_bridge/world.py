"""The simulated environment: wind, obstacles, estimation faults, sensor faults; JSON loader.

A `World` is immutable configuration; the per-run state (turbulence filters, random number
generators) lives in the objects `World.make_wind(seed)` returns, so one World can drive many
seeded runs. The JSON format is documented in docs/world-format.md. Frames: local NED metres
about home; times in simulation seconds.
"""

from __future__ import annotations

import json
import math
import random
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sim_bridge.moving_obstacles import MovingObstacle
from sim_bridge.sensors.config import SensorsConfig, sensors_from_dict

Vec3 = tuple[float, float, float]
COLLISION_POLICIES = ("stop", "fall")
SENSORS = ("gyro", "accel", "mag", "baro", "gps")


class WorldError(ValueError):
    """A world description is malformed; the message names the file and the location."""


# ----------------------------------------------------------------------------------------
# Wind models (configuration) and their run-time samplers


@dataclass(frozen=True)
class ConstantWind:
    """Steady wind: air velocity in NED [m/s] (the direction the air moves to)."""

    vel_ned_m_s: Vec3


@dataclass(frozen=True)
class StepWind:
    """Piecewise-constant wind: from each step's t_s on, the air velocity is its vel_ned_m_s
    (zero before the first step). Turning wind on and off at given times."""

    steps: tuple[tuple[float, Vec3], ...]


@dataclass(frozen=True)
class GustWind:
    """One 1-cosine gust: v(t) = A/2 (1 - cos(2 pi (t - t_start) / duration)) in the window."""

    t_start_s: float
    duration_s: float
    amplitude_ned_m_s: Vec3


@dataclass(frozen=True)
class DrydenTurbulence:
    """Dryden-style turbulence on the three NED axes, seeded.

    Longitudinal (north) component: first-order Dryden shape (a Gauss-Markov process with time
    constant L/V); east and down: the second-order Dryden form (1 + sqrt(3) tau s) / (1 + tau
    s)^2, scaled to the same variance. sigma_m_s: standard deviations [m/s]; length_scale_m:
    L per axis [m]; reference_speed_m_s: V, the speed at which the frozen turbulence field is
    carried past the vehicle (a hovering multirotor sees it advected by the mean wind).
    Active on [t_start_s, t_end_s) (t_end_s None = forever).
    """

    sigma_m_s: Vec3
    length_scale_m: Vec3
    reference_speed_m_s: float = 2.0
    t_start_s: float = 0.0
    t_end_s: float | None = None


WindModel = ConstantWind | StepWind | GustWind | DrydenTurbulence


class _DrydenState:
    def __init__(self, model: DrydenTurbulence, rng: random.Random):
        self.m = model
        self.rng = rng
        self.x1 = [0.0, 0.0, 0.0]  # unit-variance Gauss-Markov per axis
        self.x2 = [0.0, 0.0, 0.0]  # second stage (east, down)

    def sample(self, t_s: float, dt_s: float) -> Vec3:
        m = self.m
        v = max(m.reference_speed_m_s, 1e-3)
        out = [0.0, 0.0, 0.0]
        for i in range(3):
            tau = max(m.length_scale_m[i] / v, 1e-3)
            a = math.exp(-dt_s / tau)
            self.x1[i] = a * self.x1[i] + math.sqrt(1.0 - a * a) * self.rng.gauss(0.0, 1.0)
            if i == 0:
                y = self.x1[0]
            else:
                self.x2[i] += (self.x1[i] - self.x2[i]) * (1.0 - a)
                y = (self.x2[i] + math.sqrt(3.0) * (self.x1[i] - self.x2[i])) / math.sqrt(2.0)
            out[i] = m.sigma_m_s[i] * y
        active = t_s >= m.t_start_s and (m.t_end_s is None or t_s < m.t_end_s)
        return (out[0], out[1], out[2]) if active else (0.0, 0.0, 0.0)


class WindField:
    """Run-time wind: the sum of a World's wind models, advanced in fixed steps."""

    def __init__(self, models: Sequence[WindModel], seed: int):
        self.models = tuple(models)
        self._dryden = {
            i: _DrydenState(m, random.Random(f"dryden:{seed}:{i}"))
            for i, m in enumerate(self.models)
            if isinstance(m, DrydenTurbulence)
        }
        self.value: Vec3 = (0.0, 0.0, 0.0)

    def update(self, t_s: float, dt_s: float) -> Vec3:
        """Wind air velocity in NED [m/s] at t_s (turbulence advanced by dt_s)."""
        n = e = d = 0.0
        for i, m in enumerate(self.models):
            if isinstance(m, ConstantWind):
                w = m.vel_ned_m_s
            elif isinstance(m, StepWind):
                w = (0.0, 0.0, 0.0)
                for t0, vel in m.steps:
                    if t_s >= t0:
                        w = vel
            elif isinstance(m, GustWind):
                tau = t_s - m.t_start_s
                if 0.0 <= tau <= m.duration_s:
                    k = 0.5 * (1.0 - math.cos(2.0 * math.pi * tau / m.duration_s))
                    a = m.amplitude_ned_m_s
                    w = (k * a[0], k * a[1], k * a[2])
                else:
                    w = (0.0, 0.0, 0.0)
            else:
                w = self._dryden[i].sample(t_s, dt_s)
            n += w[0]
            e += w[1]
            d += w[2]
        self.value = (n, e, d)
        return self.value


# ----------------------------------------------------------------------------------------
# Obstacles


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder standing on the ground: centre (north, east) [m], radius, height [m]."""

    center_ne_m: tuple[float, float]
    radius_m: float
    height_m: float
    name: str = "cylinder"

    def distance_m(self, pos_ned_m: Sequence[float]) -> float:
        """Distance from a point to the solid cylinder [m] (0 inside)."""
        dr = math.hypot(pos_ned_m[0] - self.center_ne_m[0], pos_ned_m[1] - self.center_ne_m[1])
        dr = max(dr - self.radius_m, 0.0)
        alt = -pos_ned_m[2]
        dz = alt - self.height_m if alt > self.height_m else (-alt if alt < 0.0 else 0.0)
        return math.hypot(dr, dz)


@dataclass(frozen=True)
class Box:
    """Axis-aligned box between two NED corners [m] (walls, shelves)."""

    min_ned_m: Vec3
    max_ned_m: Vec3
    name: str = "box"

    def distance_m(self, pos_ned_m: Sequence[float]) -> float:
        """Distance from a point to the solid box [m] (0 inside)."""
        s = 0.0
        for i in range(3):
            lo, hi, p = self.min_ned_m[i], self.max_ned_m[i], pos_ned_m[i]
            d = lo - p if p < lo else (p - hi if p > hi else 0.0)
            s += d * d
        return math.sqrt(s)


Obstacle = Cylinder | Box


# ----------------------------------------------------------------------------------------
# Estimation and sensor faults


@dataclass(frozen=True)
class EstimateOffset:
    """A wrong position estimate: estimate = truth + offset_ned_m on [t_start_s, t_end_s)."""

    t_start_s: float
    t_end_s: float | None
    offset_ned_m: Vec3


@dataclass(frozen=True)
class TimeWindow:
    """[t_start_s, t_end_s) in simulation seconds (t_end_s None = forever)."""

    t_start_s: float
    t_end_s: float | None = None

    def contains(self, t_s: float) -> bool:
        """True if t_s lies in the window."""
        return t_s >= self.t_start_s and (self.t_end_s is None or t_s < self.t_end_s)


@dataclass(frozen=True)
class EstimationModel:
    """What the vehicle reports: truth + the sum of active offsets + gaussian noise (seeded).

    Each change of the summed offset is an estimator reset (a loop closure, a GPS jump).
    invalid: windows in which the vehicle has no valid position estimate.
    """

    offsets: tuple[EstimateOffset, ...] = ()
    pos_noise_m: float = 0.0
    vel_noise_m_s: float = 0.0
    invalid: tuple[TimeWindow, ...] = ()

    def offset_at(self, t_s: float) -> Vec3:
        """Summed position offset active at t_s [m NED]."""
        n = e = d = 0.0
        for o in self.offsets:
            if t_s >= o.t_start_s and (o.t_end_s is None or t_s < o.t_end_s):
                n += o.offset_ned_m[0]
                e += o.offset_ned_m[1]
                d += o.offset_ned_m[2]
        return (n, e, d)

    def valid_at(self, t_s: float) -> bool:
        """False inside an `invalid` window."""
        return not any(w.contains(t_s) for w in self.invalid)


@dataclass(frozen=True)
class SensorFault:
    """Sensor reported unhealthy (SYS_STATUS) during a window."""

    sensor: str
    window: TimeWindow


@dataclass(frozen=True)
class World:
    """Environment of one simulation run (see docs/world-format.md)."""

    wind: tuple[WindModel, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    collision_policy: str = "stop"
    estimation: EstimationModel = field(default_factory=EstimationModel)
    sensor_faults: tuple[SensorFault, ...] = ()
    moving_obstacles: tuple[MovingObstacle, ...] = ()
    sensors: SensorsConfig | None = None

    def __post_init__(self) -> None:
        if self.collision_policy not in COLLISION_POLICIES:
            raise WorldError(
                f"collision_policy must be one of {COLLISION_POLICIES}, "
                f"got {self.collision_policy!r}"
            )

    @classmethod
    def constant_wind(cls, n_m_s: float, e_m_s: float, d_m_s: float = 0.0) -> World:
        """A world with only a steady wind [m/s NED]."""
        return cls(wind=(ConstantWind((float(n_m_s), float(e_m_s), float(d_m_s))),))

    def make_wind(self, seed: int) -> WindField:
        """A fresh run-time wind sampler for this world."""
        return WindField(self.wind, seed)

    def sensors_healthy(self, t_s: float) -> dict[str, bool]:
        """Health flag per sensor at t_s."""
        out = dict.fromkeys(SENSORS, True)
        for f in self.sensor_faults:
            if f.window.contains(t_s):
                out[f.sensor] = False
        return out

    def obstacles_at(self, t_s: float) -> tuple[Obstacle, ...]:
        """The static obstacles plus the moving ones present at t_s, as static shapes."""
        if not self.moving_obstacles:
            return self.obstacles
        moved = (m.at(t_s) for m in self.moving_obstacles)
        return self.obstacles + tuple(o for o in moved if o is not None)

    def nearest_obstacle(self, pos_ned_m: Sequence[float]) -> tuple[Obstacle | None, float]:
        """(obstacle, distance [m]) of the closest obstacle, (None, inf) if there is none."""
        best: Obstacle | None = None
        best_d = math.inf
        for o in self.obstacles:
            d = o.distance_m(pos_ned_m)
            if d < best_d:
                best, best_d = o, d
        return best, best_d


# ----------------------------------------------------------------------------------------
# JSON loader


class _Reader:
    """Typed access to a JSON object with error messages naming the location."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, msg: str) -> WorldError:
        return WorldError(f"{self.source}: {where}: {msg}")

    def obj(self, v: Any, where: str, allowed: Sequence[str]) -> Mapping[str, Any]:
        if not isinstance(v, Mapping):
            raise self.fail(where, f"expected an object, got {type(v).__name__}")
        unknown = sorted(set(v) - set(allowed))
        if unknown:
            raise self.fail(where, f"unknown key(s) {unknown}; allowed: {sorted(allowed)}")
        return v

    def num(self, v: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(where, f"expected a finite number, got {v!r}")
        if positive and not v > 0:
            raise self.fail(where, f"must be > 0, got {v}")
        if nonneg and v < 0:
            raise self.fail(where, f"must be >= 0, got {v}")
        return float(v)

    def opt_num(self, v: Any, where: str) -> float | None:
        return None if v is None else self.num(v, where)

    def vec(self, v: Any, where: str, n: int = 3, *, nonneg: bool = False) -> tuple[float, ...]:
        if isinstance(v, int | float) and not isinstance(v, bool) and n == 3:
            x = self.num(v, where, nonneg=nonneg)
            return (x, x, x)
        if not isinstance(v, list | tuple) or len(v) != n:
            raise self.fail(where, f"expected a list of {n} numbers, got {v!r}")
        return tuple(self.num(x, f"{where}[{i}]", nonneg=nonneg) for i, x in enumerate(v))

    def req(self, d: Mapping[str, Any], key: str, where: str) -> Any:
        if key not in d:
            raise self.fail(where, f"missing key {key!r}")
        return d[key]

    def window(self, d: Mapping[str, Any], where: str) -> TimeWindow:
        d = self.obj(d, where, ("t_start_s", "t_end_s"))
        t0 = self.num(self.req(d, "t_start_s", where), f"{where}.t_start_s", nonneg=True)
        t1 = self.opt_num(d.get("t_end_s"), f"{where}.t_end_s")
        if t1 is not None and t1 <= t0:
            raise self.fail(f"{where}.t_end_s", f"must be > t_start_s ({t0}), got {t1}")
        return TimeWindow(t0, t1)


def _wind(r: _Reader, v: Any, where: str) -> WindModel:
    if not isinstance(v, Mapping) or "type" not in v:
        raise r.fail(where, "expected an object with a 'type' (constant|steps|gust|dryden)")
    kind = v["type"]
    if kind == "constant":
        d = r.obj(v, where, ("type", "vel_ned_m_s"))
        return ConstantWind(r.vec(r.req(d, "vel_ned_m_s", where), f"{where}.vel_ned_m_s"))
    if kind == "steps":
        d = r.obj(v, where, ("type", "steps"))
        steps = r.req(d, "steps", where)
        if not isinstance(steps, list) or not steps:
            raise r.fail(f"{where}.steps", "expected a non-empty list")
        out = []
        last = -math.inf
        for i, s in enumerate(steps):
            w = f"{where}.steps[{i}]"
            s = r.obj(s, w, ("t_s", "vel_ned_m_s"))
            t = r.num(r.req(s, "t_s", w), f"{w}.t_s", nonneg=True)
            if t <= last:
                raise r.fail(f"{w}.t_s", f"steps must be in increasing time, {t} after {last}")
            last = t
            out.append((t, r.vec(r.req(s, "vel_ned_m_s", w), f"{w}.vel_ned_m_s")))
        return StepWind(tuple(out))
    if kind == "gust":
        d = r.obj(v, where, ("type", "t_start_s", "duration_s", "amplitude_ned_m_s"))
        return GustWind(
            r.num(r.req(d, "t_start_s", where), f"{where}.t_start_s", nonneg=True),
            r.num(r.req(d, "duration_s", where), f"{where}.duration_s", positive=True),
            r.vec(r.req(d, "amplitude_ned_m_s", where), f"{where}.amplitude_ned_m_s"),
        )
    if kind == "dryden":
        d = r.obj(v, where, ("type", "sigma_m_s", "length_scale_m", "reference_speed_m_s",
                             "t_start_s", "t_end_s"))
        lengths = r.vec(r.req(d, "length_scale_m", where), f"{where}.length_scale_m")
        for i, x in enumerate(lengths):
            if x <= 0:
                raise r.fail(f"{where}.length_scale_m[{i}]", f"must be > 0, got {x}")
        w = r.window({"t_start_s": d.get("t_start_s", 0.0), "t_end_s": d.get("t_end_s")},
                     where)
        return DrydenTurbulence(
            r.vec(r.req(d, "sigma_m_s", where), f"{where}.sigma_m_s", nonneg=True),
            lengths,
            r.num(d.get("reference_speed_m_s", 2.0), f"{where}.reference_speed_m_s",
                  positive=True),
            w.t_start_s,
            w.t_end_s,
        )
    raise r.fail(f"{where}.type", f"unknown wind type {kind!r}; use constant|steps|gust|dryden")


def _obstacle(r: _Reader, v: Any, where: str, index: int) -> Obstacle:
    if not isinstance(v, Mapping) or "type" not in v:
        raise r.fail(where, "expected an object with a 'type' (cylinder|box|moving)")
    kind = v["type"]
    if kind == "cylinder":
        d = r.obj(v, where, ("type", "name", "center_ne_m", "radius_m", "height_m"))
        c = r.vec(r.req(d, "center_ne_m", where), f"{where}.center_ne_m", n=2)
        return Cylinder(
            (c[0], c[1]),
            r.num(r.req(d, "radius_m", where), f"{where}.radius_m", positive=True),
            r.num(r.req(d, "height_m", where), f"{where}.height_m", positive=True),
            str(d.get("name", f"cylinder{index}")),
        )
    if kind == "box":
        d = r.obj(v, where, ("type", "name", "min_ned_m", "max_ned_m"))
        lo = r.vec(r.req(d, "min_ned_m", where), f"{where}.min_ned_m")
        hi = r.vec(r.req(d, "max_ned_m", where), f"{where}.max_ned_m")
        for i in range(3):
            if hi[i] <= lo[i]:
                raise r.fail(f"{where}.max_ned_m[{i}]",
                             f"must be > min_ned_m[{i}] ({lo[i]}), got {hi[i]}")
        return Box(lo, hi, str(d.get("name", f"box{index}")))  # type: ignore[arg-type]
    raise r.fail(f"{where}.type", f"unknown obstacle type {kind!r}; use cylinder|box|moving")


def _moving(r: _Reader, v: Mapping[str, Any], where: str, index: int) -> MovingObstacle:
    d = r.obj(v, where, ("type", "name", "shape", "radius_m", "height_m", "size_m", "path",
                         "present"))
    shape = r.req(d, "shape", where)
    if shape == "cylinder":
        size: tuple[float, ...] = (
            r.num(r.req(d, "radius_m", where), f"{where}.radius_m", positive=True),
            r.num(r.req(d, "height_m", where), f"{where}.height_m", positive=True))
    elif shape == "box":
        size = r.vec(r.req(d, "size_m", where), f"{where}.size_m")
        if min(size) <= 0:
            raise r.fail(f"{where}.size_m", f"extents must be > 0, got {list(size)}")
    else:
        raise r.fail(f"{where}.shape", f"must be cylinder|box, got {shape!r}")
    path = r.req(d, "path", where)
    if not isinstance(path, list) or not path:
        raise r.fail(f"{where}.path", "expected a non-empty list of {t_s, ne_m}")
    wps = []
    last = -math.inf
    for i, p in enumerate(path):
        w = f"{where}.path[{i}]"
        p = r.obj(p, w, ("t_s", "ne_m"))
        t = r.num(r.req(p, "t_s", w), f"{w}.t_s", nonneg=True)
        if t <= last:
            raise r.fail(f"{w}.t_s", f"waypoints must be in increasing time, {t} after {last}")
        last = t
        ne = r.vec(r.req(p, "ne_m", w), f"{w}.ne_m", n=2)
        wps.append((t, ne[0], ne[1]))
    present = None
    if d.get("present") is not None:
        win = r.window(d["present"], f"{where}.present")
        present = (win.t_start_s, win.t_end_s)
    return MovingObstacle(str(d.get("name", f"moving{index}")), str(shape), size, tuple(wps),
                          present)


def world_from_dict(raw: Any, source: str = "world") -> World:
    """Build a World from parsed JSON; WorldError names `source` and the bad location."""
    r = _Reader(source)
    d = r.obj(raw, "top level", ("wind", "obstacles", "collision_policy", "estimation",
                                 "sensor_faults", "sensors", "_doc", "description"))
    wind_raw = d.get("wind", [])
    if isinstance(wind_raw, Mapping):
        wind_raw = [wind_raw]
    if not isinstance(wind_raw, list):
        raise r.fail("wind", "expected an object or a list of objects")
    wind = tuple(_wind(r, w, f"wind[{i}]") for i, w in enumerate(wind_raw))
    obs_raw = d.get("obstacles", [])
    if not isinstance(obs_raw, list):
        raise r.fail("obstacles", "expected a list")
    obstacles = tuple(_obstacle(r, o, f"obstacles[{i}]", i) for i, o in enumerate(obs_raw)
                      if not (isinstance(o, Mapping) and o.get("type") == "moving"))
    moving = tuple(_moving(r, o, f"obstacles[{i}]", i) for i, o in enumerate(obs_raw)
                   if isinstance(o, Mapping) and o.get("type") == "moving")
    sensors = sensors_from_dict(r, d["sensors"]) if d.get("sensors") is not None else None
    policy = d.get("collision_policy", "stop")
    if policy not in COLLISION_POLICIES:
        raise r.fail("collision_policy", f"must be one of {list(COLLISION_POLICIES)}, "
                     f"got {policy!r}")
    est_raw = r.obj(d.get("estimation", {}), "estimation",
                    ("offsets", "pos_noise_m", "vel_noise_m_s", "invalid"))
    offsets = []
    for i, o in enumerate(est_raw.get("offsets", [])):
        w = f"estimation.offsets[{i}]"
        o = r.obj(o, w, ("t_start_s", "t_end_s", "offset_ned_m"))
        win = r.window({k: o[k] for k in ("t_start_s", "t_end_s") if k in o}, w)
        offsets.append(EstimateOffset(win.t_start_s, win.t_end_s,
                                      r.vec(r.req(o, "offset_ned_m", w), f"{w}.offset_ned_m")))
    invalid = tuple(r.window(x, f"estimation.invalid[{i}]")
                    for i, x in enumerate(est_raw.get("invalid", [])))
    estimation = EstimationModel(
        tuple(offsets),
        r.num(est_raw.get("pos_noise_m", 0.0), "estimation.pos_noise_m", nonneg=True),
        r.num(est_raw.get("vel_noise_m_s", 0.0), "estimation.vel_noise_m_s", nonneg=True),
        invalid,
    )
    faults = []
    for i, f in enumerate(d.get("sensor_faults", [])):
        w = f"sensor_faults[{i}]"
        f = r.obj(f, w, ("sensor", "t_start_s", "t_end_s"))
        sensor = r.req(f, "sensor", w)
        if sensor not in SENSORS:
            raise r.fail(f"{w}.sensor", f"must be one of {list(SENSORS)}, got {sensor!r}")
        faults.append(SensorFault(sensor, r.window(
            {k: f[k] for k in ("t_start_s", "t_end_s") if k in f}, w)))
    return World(wind, obstacles, policy, estimation, tuple(faults), moving, sensors)


def load_world(path_or_dict: str | Path | Mapping[str, Any]) -> World:
    """Load a world from a JSON file path or an already parsed dict (WorldError on problems)."""
    if isinstance(path_or_dict, Mapping):
        return world_from_dict(path_or_dict, "world")
    path = Path(path_or_dict)
    if not path.is_file():
        raise WorldError(f"{path}: no such world file")
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise WorldError(f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}: "
                         f"{exc.msg}") from exc
    return world_from_dict(raw, str(path))
