"""Loading scenario files, reporting every problem with its location.

``load_scenario(path)`` / ``scenario_from_dict(data, base_dir)`` raise :class:`ScenarioError`
listing every problem found: the scenario's own fields (``schedule[2]: needs exactly one
action key``), the mission (``mission.segments[0].radius: must be > 0``), the world
(``world: wind[0].steps[1].t_s: ...``) and the expectations (``controllers.trajectory.expect.
colision: unknown metric``). A mission or world given as a path is read relative to the
scenario file's folder. Built-in scenarios live in the repository's ``scenarios/`` folder;
:func:`resolve` turns ``NAME``, ``FILE`` or ``all`` into scenario files.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from gcs.mission.io import load_mission, mission_from_dict, problems_from_validation_error
from gcs.mission.validation import MissionError, Problem, ProblemsError
from gcs.scenario.model import (
    BOOL_METRICS,
    CONTROLLERS,
    EXPECTATION_KEYS,
    NUMERIC_METRICS,
    Bound,
    Expectation,
    Near,
    Scenario,
    ScenarioFile,
)

__all__ = ["SCENARIO_DIR", "ScenarioError", "builtin_scenarios", "load_scenario", "resolve",
           "scenario_from_dict", "scenario_from_json"]

SCENARIO_DIR = Path(__file__).resolve().parents[2] / "scenarios"
ENV_DIR = "STREAMLINE_SCENARIOS"


class ScenarioError(ProblemsError):
    """A scenario that cannot be used; ``problems`` lists every problem with its location."""

    subject = "scenario"


def scenario_dir() -> Path:
    """The built-in scenario folder (``$STREAMLINE_SCENARIOS`` overrides)."""
    env = os.environ.get(ENV_DIR)
    return Path(env) if env else SCENARIO_DIR


def builtin_scenarios() -> list[Path]:
    """The built-in scenario files, sorted by name."""
    d = scenario_dir()
    return sorted(d.glob("*.json")) if d.is_dir() else []


def resolve(spec: str) -> list[Path]:
    """Scenario files for ``NAME`` (built-in), ``FILE`` (any path) or ``all``."""
    if spec == "all":
        found = builtin_scenarios()
        if not found:
            raise ScenarioError([Problem("", f"no scenario files in {scenario_dir()}")])
        return found
    p = Path(spec)
    if p.is_file():
        return [p]
    if p.suffix == ".json" or os.sep in spec:
        raise ScenarioError([Problem(spec, "no such scenario file")])
    candidate = scenario_dir() / f"{spec}.json"
    if candidate.is_file():
        return [candidate]
    names = [f.stem for f in builtin_scenarios()]
    raise ScenarioError([Problem("", f"unknown scenario {spec!r}; built-in: {', '.join(names)} "
                                     "(or give a file path, or 'all')")])


def _expectation(metric: str, value: Any, where: str) -> tuple[Expectation | None,
                                                                list[Problem]]:
    if metric not in EXPECTATION_KEYS:
        return None, [Problem(where, f"unknown metric {metric!r}; known: "
                                     f"{', '.join(EXPECTATION_KEYS)}")]
    if metric in BOOL_METRICS:
        if not isinstance(value, bool):
            return None, [Problem(where, f"must be true or false (got {value!r})")]
        return Expectation(metric, "bool", value), []
    if metric == "collision_with":
        if not isinstance(value, str) or not value:
            return None, [Problem(where, f"must be an obstacle name (got {value!r})")]
        return Expectation(metric, "obstacle", value), []
    model = Near if metric == "final_position_ned_m" else Bound
    if not isinstance(value, dict):
        form = ('{"near": [n, e, d], "within_m": r}' if model is Near
                else '{"min": a, "max": b} (either or both)')
        return None, [Problem(where, f"must be an object {form} (got {value!r})")]
    try:
        parsed = model.model_validate(value)
    except ValidationError as exc:
        return None, problems_from_validation_error(exc, where)
    if isinstance(parsed, Near):
        return Expectation(metric, "near", (tuple(parsed.near), parsed.within_m)), []
    assert metric in NUMERIC_METRICS
    return Expectation(metric, "bound", (parsed.min, parsed.max)), []


def _expectations(raw: dict[str, Any], where: str, allow_null: bool
                  ) -> tuple[dict[str, Expectation | None], list[Problem]]:
    out: dict[str, Expectation | None] = {}
    problems: list[Problem] = []
    for metric, value in raw.items():
        loc = f"{where}.{metric}"
        if value is None:
            if allow_null:
                out[metric] = None
            else:
                problems.append(Problem(loc, "null only removes a scenario-level expectation "
                                             "inside controllers.<name>.expect"))
            continue
        exp, probs = _expectation(metric, value, loc)
        problems += probs
        if exp is not None:
            out[metric] = exp
    return out, problems


def read_json_file(path: Path, what: str) -> tuple[Any, list[Problem]]:
    """The parsed JSON at ``path``, or a problem located at ``what`` (unreadable, not JSON);
    for the files a scenario or a sweep refers to."""
    try:
        return json.loads(path.read_text(encoding="utf-8")), []
    except OSError as exc:
        return None, [Problem(what, f"cannot read {path}: {exc.strerror or exc}")]
    except json.JSONDecodeError as exc:
        return None, [Problem(what, f"{path}: not valid JSON at line {exc.lineno} column "
                                    f"{exc.colno}: {exc.msg}")]


def _mission(raw: Any, base: Path) -> tuple[Any, list[Problem]]:
    if isinstance(raw, str):
        path = (base / raw) if not Path(raw).is_absolute() else Path(raw)
        try:
            return load_mission(path), []
        except MissionError as exc:
            return None, [Problem(f"mission ({path})" + (f".{p.location}" if p.location else ""),
                                  p.message) for p in exc.problems]
    try:
        return mission_from_dict(raw), []
    except MissionError as exc:
        return None, [Problem("mission" + (f".{p.location}" if p.location else ""), p.message)
                      for p in exc.problems]


def _world(raw: Any, base: Path) -> tuple[Any, dict[str, Any] | None, list[Problem]]:
    from gcs.scenario.sim_adapter import WorldError, world_from_dict

    where = "world"
    if isinstance(raw, str):
        path = (base / raw) if not Path(raw).is_absolute() else Path(raw)
        where = f"world ({path})"
        raw, problems = read_json_file(path, where)
        if problems:
            return None, None, problems
    try:
        world = world_from_dict(raw, "world")
    except WorldError as exc:
        msg = str(exc)
        if msg.startswith("world: "):
            msg = msg[len("world: "):]
        return None, None, [Problem(where, msg)]
    return world, raw, []


def scenario_from_dict(data: Any, base_dir: str | os.PathLike[str] = ".",
                       source: str | None = None) -> Scenario:
    """Validate a parsed scenario; mission/world paths are relative to ``base_dir``.

    Raises :class:`ScenarioError` listing every problem with its location."""
    if not isinstance(data, dict):
        raise ScenarioError([Problem("", f"a scenario must be a JSON object, got "
                                         f"{type(data).__name__}")], source)
    base = Path(base_dir)
    problems: list[Problem] = []
    if "schema" not in data:
        problems.append(Problem("schema", "required field is missing (expected "
                                          "'streamline.scenario/1')"))
    try:
        spec = ScenarioFile.model_validate(data)
    except ValidationError as exc:
        problems += problems_from_validation_error(exc)
        spec = None
    mission, world, world_raw = None, None, None
    if "mission" in data and isinstance(data["mission"], dict | str):
        mission, probs = _mission(data["mission"], base)
        problems += probs
    if isinstance(data.get("world", {}), dict | str):
        world, world_raw, probs = _world(data.get("world", {}), base)
        problems += probs
    problems += _time_problems(data)
    if spec is None:
        raise ScenarioError(problems, source)

    base_expect, probs = _expectations(spec.expect, "expect", allow_null=False)
    problems += probs
    merged: dict[str, tuple[Expectation, ...]] = {}
    for name, entry in spec.controllers.items():
        own, probs = _expectations(entry.expect, f"controllers.{name}.expect", allow_null=True)
        problems += probs
        combined = {**base_expect, **own}
        merged[name] = tuple(e for e in combined.values() if e is not None)
    if world is not None:
        names = {o.name for o in world.obstacles}
        for ctl, exps in merged.items():
            for e in exps:
                if e.kind == "obstacle" and e.value not in names:
                    problems.append(Problem(f"controllers.{ctl}.expect.collision_with"
                                            if e.metric not in spec.expect else
                                            "expect.collision_with",
                                            f"no obstacle named {e.value!r} in the world "
                                            f"(obstacles: {sorted(names)})"))
    if mission is not None and mission.speed_schedule:
        problems.append(Problem("mission.speed_schedule", "a scenario's mission may not have "
                                "its own speed schedule (its times count from a follow start "
                                "that differs per transport); use the scenario's schedule, "
                                "in simulation time"))
    problems += _vehicle_problems(spec.vehicle)
    planner = None
    if spec.travel_planner is not None:
        from gcs.offboard.guidance.travel_planner import PlannerConfig

        try:
            planner = PlannerConfig.from_dict(spec.travel_planner)
        except (TypeError, ValueError) as exc:
            problems.append(Problem("travel_planner", str(exc)))
    if problems:
        raise ScenarioError(problems, source)
    assert mission is not None and world is not None and world_raw is not None
    order = [c for c in CONTROLLERS if c in spec.controllers]
    return Scenario(
        name=spec.name,
        title=spec.title or spec.name,
        description=spec.description,
        thesis=spec.thesis,
        vehicle=spec.vehicle,
        seed=spec.seed,
        mission=mission,
        world=world,
        world_raw=world_raw,
        start_s=spec.start_s,
        end_s=spec.end_s,
        release_ramp_s=spec.release_ramp_s,
        schedule=tuple(spec.schedule),
        disturbance=(spec.disturbance.start_s, spec.disturbance.end_s)
        if spec.disturbance is not None else None,
        reconverge_threshold_m=spec.reconverge_threshold_m,
        settle_s=spec.settle_s,
        controllers=tuple(order),
        expectations=merged,
        transports=tuple(dict.fromkeys(spec.transports)),
        gif=spec.plots.gif,
        source=source,
        raw=data,
        travel_planner=planner,
    )


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _time_problems(data: dict[str, Any]) -> list[Problem]:
    """end_s after start_s, schedule entries before end_s (checked on the raw file, so they
    are reported even when other fields are invalid)."""
    out: list[Problem] = []
    start, end = data.get("start_s"), data.get("end_s")
    if _number(start) and _number(end) and not end > start:
        out.append(Problem("end_s", f"must be after start_s ({start} s), got {end} s"))
    schedule = data.get("schedule")
    if _number(end) and isinstance(schedule, list):
        for i, entry in enumerate(schedule):
            t = entry.get("t_s") if isinstance(entry, dict) else None
            if _number(t) and t > end:
                out.append(Problem(f"schedule[{i}].t_s", f"{t} s is after end_s ({end} s)"))
    return out


def _vehicle_problems(vehicle: str) -> list[Problem]:
    from airframe.spec import available_vehicles

    known = available_vehicles()
    if vehicle not in known:
        return [Problem("vehicle", f"unknown vehicle {vehicle!r}; known: {', '.join(known)}")]
    return []


def scenario_from_json(text: str, base_dir: str | os.PathLike[str] = ".",
                       source: str | None = None) -> Scenario:
    """Parse and validate scenario JSON text; raises :class:`ScenarioError`."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError([Problem(f"line {exc.lineno} column {exc.colno}",
                                     f"not valid JSON: {exc.msg}")], source) from None
    return scenario_from_dict(data, base_dir, source)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file; raises :class:`ScenarioError` (with ``source``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError([Problem("", f"cannot read the file: {exc.strerror or exc}")],
                            str(p)) from None
    return scenario_from_json(text, p.parent, str(p))
