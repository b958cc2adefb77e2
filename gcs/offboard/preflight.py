"""Preflight: is the mission flyable within its limits, and is the vehicle ready?

``prepare_mission`` loads and validates the mission, compiles its path and checks every
segment against the geofence, altitude band and speed limit (no vehicle I/O);
``build_guidance_loop`` assembles the GuidanceLoop the runner ticks; ``check_vehicle`` waits
for a connected, armable vehicle with a local position and checks the transit from above it
to the path start. Every refusal is a ``PreflightError`` whose message says what and where.
Frames: local NED [m]; speeds [m/s].
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import CompiledPath, compile_path
from gcs.mission.model import Mission
from gcs.mission.segment_bounds import (
    LinePiece,
    Piece,
    altitude_extremes,
    farthest_horizontal,
    first_outside_polygon,
    piece_of,
)
from gcs.offboard.flight_context import FlightContext
from gcs.offboard.guidance.guards import CircleFence, PolygonFence, SafetyLimits, check_point
from gcs.offboard.guidance.guidance_loop import (
    Controller,
    GuidanceConfig,
    GuidanceLoop,
    TrajectoryController,
    VelocityController,
)
from gcs.offboard.runner_config import RunnerConfig


class PreflightError(Exception):
    """The mission or the vehicle is not fit to fly; the message says what and where."""


def limits_from_mission(mission: Mission, base: SafetyLimits) -> SafetyLimits:
    """``base`` with the mission's geofence (horizontal circle around home, optional polygon,
    altitude band) as fences and altitude floor/ceiling."""
    fence = mission.geofence
    if fence is None:
        return base
    fences: list[Any] = [CircleFence((0.0, 0.0), float(fence.max_horizontal_m), "geofence radius")]
    if fence.polygon is not None:
        fences.append(
            PolygonFence(tuple((float(n), float(e)) for n, e in fence.polygon), "geofence polygon")
        )
    return replace(
        base,
        fences=tuple(fences),
        alt_floor_m=float(fence.min_altitude_m),
        alt_ceiling_m=float(fence.max_altitude_m),
    )


def piece_violation(piece: Piece, limits: SafetyLimits) -> str | None:
    """The first limit (altitude floor, ceiling, then each fence) a path piece breaks, as
    "<limit> by <excess> m at (n, e, d)", in closed form (gcs.mission.segment_bounds: no
    sampling, the same cost for 1 m and 500 km). The guard margin is not required."""

    def at(name: str, excess: float, p: np.ndarray) -> str:
        n, e, d = (float(x) for x in p)
        return f"{name} by {excess:.2f} m at ({n:.2f}, {e:.2f}, {d:.2f})"

    (low, p_low), (high, p_high) = altitude_extremes(piece)
    if limits.alt_floor_m is not None and low < limits.alt_floor_m:
        return at("altitude floor", limits.alt_floor_m - low, p_low)
    if limits.alt_ceiling_m is not None and high > limits.alt_ceiling_m:
        return at("altitude ceiling", high - limits.alt_ceiling_m, p_high)
    for fence in limits.fences:
        if isinstance(fence, CircleFence):
            far, p = farthest_horizontal(piece, fence.center_ne_m)
            if far > fence.radius_m:
                return at(fence.name, far - fence.radius_m, p)
        elif isinstance(fence, PolygonFence):
            out = first_outside_polygon(piece, fence.vertices_ne_m)
            if out is not None:
                v = check_point(out, replace(limits, margin_m=0.0, fences=(fence,)))
                return at(fence.name, v.excess_m if v is not None else 0.0, out)
    return None


def check_path(
    path: CompiledPath,
    limits: SafetyLimits,
    transit_from_ned_m: np.ndarray | None = None,
) -> list[str]:
    """Problems that make ``path`` unflyable within ``limits`` (empty: fine).

    Every segment is checked in closed form against the fences and altitude band
    (:func:`piece_violation`; outside = problem, the guard margin is not required); speeds
    (eta_trav + eta_conv) are checked against ``max_speed_m_s``. With ``transit_from_ned_m``
    the straight transit from there to the path start is checked too.
    """
    problems: list[str] = []
    if transit_from_ned_m is not None:
        a = np.asarray(transit_from_ned_m, dtype=float)
        b = np.asarray(path.start_point, dtype=float)
        bad = piece_violation(LinePiece(a, b), limits)
        if bad:
            problems.append(f"the transit to the path start leaves the limits: {bad}")
    for seg in path.segments:
        bad = piece_violation(piece_of(seg), limits)
        if bad:
            problems.append(f"segment {seg.index} ({seg.kind}) leaves the limits: {bad}")
        speed = float(seg.eta_trav) + float(seg.eta_conv)
        if speed > limits.max_speed_m_s:
            problems.append(
                f"segment {seg.index} ({seg.kind}) needs up to {speed:.2f} m/s "
                f"(eta_trav + eta_conv), over the speed limit {limits.max_speed_m_s:.2f} m/s"
            )
    return problems


def prepare_mission(
    source: Mission | str | Path, config: RunnerConfig
) -> tuple[Mission, CompiledPath, SafetyLimits]:
    """The validated mission (loaded when ``source`` is a path), its compiled path and the
    limits it is flown within (``config.limits``, else the mission's geofence); PreflightError
    naming the file, segment or limit otherwise. No vehicle I/O."""
    if isinstance(source, Mission):
        mission = source
    else:
        from gcs.mission.io import load_mission

        try:
            mission = load_mission(source)
        except Exception as e:  # MissionError / OSError / ValueError, each says where
            raise PreflightError(f"mission refused: {e}") from e
    path = compile_path(mission)
    base = config.limits
    limits = base if base is not None else limits_from_mission(mission, config.default_limits)
    problems = check_path(path, limits)
    if problems:
        raise PreflightError("mission refused: " + "; ".join(problems))
    return mission, path, limits


def build_guidance_loop(
    mission: Mission, path: CompiledPath, limits: SafetyLimits, config: RunnerConfig
) -> GuidanceLoop:
    """The GuidanceLoop for this mission: sequencer, the configured controller, limits,
    guidance settings (yaw policy and finish action from the config and mission) and the
    mission's speed schedule."""
    from gcs.mission.sequencer import Sequencer, SequencerConfig

    seq_cfg = config.sequencer_config or SequencerConfig()
    sequencer = Sequencer(mission, seq_cfg)
    ctl = config.controller
    if ctl == "velocity":
        controller: Controller = VelocityController()
    elif ctl == "trajectory":
        from gcs.offboard.controllers.timed_reference import TimedReference

        nominal = float(mission.defaults.speed)
        controller = TrajectoryController(TimedReference(path), nominal)
    else:
        assert callable(ctl)
        controller = ctl(path, mission)
    gcfg = config.guidance or GuidanceConfig()
    gcfg = replace(gcfg, yaw_policy=config.yaw_policy, finish_action=mission.finish)
    schedule = [(c.t_s, c.speed, c.ramp_s) for c in mission.speed_schedule]
    return GuidanceLoop(sequencer, controller, limits, gcfg, schedule)


async def check_vehicle(
    ctx: FlightContext, path: CompiledPath, limits: SafetyLimits
) -> VehicleSnapshot:
    """Wait (``health_timeout_s``) for a connected vehicle with a local position that is armed
    or armable, then check the transit from above it to the path start; the snapshot it is
    ready in, or PreflightError saying what is missing (with the vehicle's last words)."""
    config = ctx.config
    snap = await ctx.wait_for(
        lambda s: (
            s.connected
            and s.pos_ned_m is not None
            and s.health.local_position_ok
            and (s.armed or s.health.armable)
        ),
        config.health_timeout_s,
    )
    if snap is None:
        s = ctx.vehicle.snapshot()
        missing = []
        if s.pos_ned_m is None or not s.health.local_position_ok:
            missing.append("no local position estimate")
        if not s.health.armable and not s.armed:
            missing.append("not armable")
        said = [m.text for m in s.status_texts][-3:]
        raise PreflightError(
            f"vehicle not ready after {config.health_timeout_s:g} s: "
            + ", ".join(missing or ["aborted"])
            + (f" (vehicle says: {'; '.join(said)})" if said else "")
        )
    # The transit from above the current position to the path start must stay inside too.
    start_alt = -float(path.start_point[2])
    here = np.array([snap.pos_ned_m[0], snap.pos_ned_m[1], -max(start_alt, 0.0)])
    problems = check_path(path, limits, transit_from_ned_m=here)
    if problems:
        raise PreflightError("mission refused: " + "; ".join(problems))
    return snap
