"""Scenario file model (schema ``streamline.scenario/1``): mission, world, schedule, expectations.

A scenario is one experiment: a mission (inline or a path), a simulated world (sim_bridge's
world format: wind, obstacles, estimation faults; inline or a path), a schedule of operator
commands, and what must come out of it, for each controller it lists. See docs/scenarios.md.

Clock: every time in a scenario (``start_s``, ``end_s``, ``schedule[].t_s``,
``disturbance``) is simulation time in seconds since the simulator started, the clock the
world file uses too. The vehicle takes off and waits at the path start (path following with
eta_trav held at 0) until ``start_s``; then it travels. The run ends at ``end_s``, or earlier
when the mission is complete or the vehicle is down (collision).

Expectations (``expect``, per controller ``controllers.<name>.expect`` on top) map a metric
name to a requirement: ``true``/``false`` for the boolean metrics, ``{"min": a, "max": b}``
(either or both) for numeric ones, ``{"near": [n, e, d], "within_m": r}`` for
``final_position_ned_m``, an obstacle name for ``collision_with``; ``null`` in a controller's
``expect`` removes a scenario-level expectation for that controller.

The pydantic models here check the scenario's own structure; the loader
(:mod:`gcs.scenario.loader`) validates the mission and the world with their own validators
and reports every problem with its location.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

SCHEMA_ID = "streamline.scenario/1"
CONTROLLERS = ("velocity", "geometric", "trajectory")
TRANSPORTS = ("inprocess", "mavlink")
SCHEDULE_ACTIONS = ("set_speed", "reverse", "pause", "resume", "reacquire", "hold", "land")
BOOL_METRICS = ("collision", "completed")
NUMERIC_METRICS = (
    "xte_rms_m",
    "xte_max_m",
    "xte_max_after_recovery_m",
    "reconverge_s",
    "max_deviation_m",
    "max_reference_gap_m",
    "min_clearance_m",
    "along_track_final_m",
    "along_track_max_m",
    "mission_progress",
    "collisions",
    "estimate_resets",
    "reacquisitions",
    "final_position_error_m",
    "follow_s",
    "max_altitude_error_m",
    "max_altitude_m",
    "fence_breaches",
    "fence_breach_max_m",
)
SPECIAL_EXPECTATIONS = ("final_position_ned_m", "collision_with")
EXPECTATION_KEYS = BOOL_METRICS + NUMERIC_METRICS + SPECIAL_EXPECTATIONS
_NAME_RE = re.compile(r"^[a-z0-9][a-z0-9-]*$")


def _finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"must be a finite number (got {value})")
    return value


def _non_negative(value: float) -> float:
    if value < 0.0:
        raise ValueError(f"must be >= 0 (got {value})")
    return value


def _positive(value: float) -> float:
    if not value > 0.0:
        raise ValueError(f"must be > 0 (got {value})")
    return value


Finite = Annotated[float, AfterValidator(_finite)]
NonNegative = Annotated[float, AfterValidator(_finite), AfterValidator(_non_negative)]
Positive = Annotated[float, AfterValidator(_finite), AfterValidator(_positive)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True, frozen=True)


class Bound(_Strict):
    """A numeric requirement: ``min`` <= value <= ``max`` (either may be absent)."""

    min: Finite | None = None
    max: Finite | None = None

    @model_validator(mode="after")
    def _some(self) -> Bound:
        if self.min is None and self.max is None:
            raise ValueError('give "min", "max" or both')
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min ({self.min}) is above max ({self.max})")
        return self


class Near(_Strict):
    """A point requirement: within ``within_m`` metres of ``near`` [n, e, d] (m, NED)."""

    near: tuple[Finite, Finite, Finite]
    within_m: Positive


class ScheduleEntry(_Strict):
    """One operator command at simulation time ``t_s``: exactly one action key.

    ``set_speed``: eta_trav [m/s] (negative flies back, null returns to the planned speeds);
    ``reverse`` / ``pause`` / ``resume`` / ``reacquire`` / ``hold`` / ``land``: ``true``.
    ``ramp_s``: blend time of a speed change [s] (set_speed, reverse, pause, resume).
    """

    t_s: NonNegative
    set_speed: Finite | None = None
    reverse: Literal[True] | None = None
    pause: Literal[True] | None = None
    resume: Literal[True] | None = None
    reacquire: Literal[True] | None = None
    hold: Literal[True] | None = None
    land: Literal[True] | None = None
    ramp_s: NonNegative = 0.0

    @model_validator(mode="before")
    @classmethod
    def _one_action(cls, data: Any) -> Any:
        if isinstance(data, dict):
            present = [k for k in SCHEDULE_ACTIONS if k in data]
            if len(present) != 1:
                raise ValueError(
                    f"needs exactly one action key of {list(SCHEDULE_ACTIONS)} "
                    f"(got {present or 'none'})"
                )
        return data

    @property
    def action(self) -> str:
        """The action key of this entry."""
        for k in SCHEDULE_ACTIONS:
            if k in self.model_fields_set:
                return k
        raise AssertionError("validated entries have one action")


class Window(_Strict):
    """A time window [start_s, end_s] in simulation seconds."""

    start_s: NonNegative
    end_s: NonNegative

    @model_validator(mode="after")
    def _ordered(self) -> Window:
        if not self.end_s >= self.start_s:
            raise ValueError(f"end_s ({self.end_s}) must be >= start_s ({self.start_s})")
        return self


class ControllerEntry(_Strict):
    """Per-controller settings: expectations on top of the scenario's."""

    expect: dict[str, Any] = Field(default_factory=dict)


class PlotOptions(_Strict):
    """Figures of each run: ``gif`` adds an animated top view."""

    gif: bool = False


class ScenarioFile(_Strict):
    """The scenario file as written (mission and world are checked by their own loaders)."""

    schema_id: Literal["streamline.scenario/1"] = Field(SCHEMA_ID, alias="schema")
    name: str
    title: str = ""
    description: str = ""
    thesis: str = ""
    vehicle: str = "custom_hexa"
    seed: int = 0
    mission: dict[str, Any] | str
    world: dict[str, Any] | str = Field(default_factory=dict)
    start_s: Positive
    end_s: Positive
    release_ramp_s: NonNegative = 2.0
    schedule: list[ScheduleEntry] = Field(default_factory=list)
    disturbance: Window | None = None
    reconverge_threshold_m: Positive = 0.1
    settle_s: NonNegative = 2.0
    expect: dict[str, Any] = Field(default_factory=dict)
    controllers: dict[str, ControllerEntry]
    transports: list[Literal["inprocess", "mavlink"]] = Field(
        default_factory=lambda: ["inprocess"])
    plots: PlotOptions = Field(default_factory=PlotOptions)
    travel_planner: dict[str, Any] | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, name: str) -> str:
        if not _NAME_RE.match(name):
            raise ValueError(
                f"must be lower-case letters, digits and '-' (got {name!r}); it names the "
                "scenario on the command line and its output folder"
            )
        return name

    @field_validator("controllers")
    @classmethod
    def _controllers(cls, controllers: dict[str, ControllerEntry]) -> dict[str, ControllerEntry]:
        if not controllers:
            raise ValueError(f"list at least one controller of {list(CONTROLLERS)}")
        unknown = [c for c in controllers if c not in CONTROLLERS]
        if unknown:
            raise ValueError(f"unknown controller(s) {unknown}; known: {list(CONTROLLERS)}")
        return controllers

    @field_validator("transports")
    @classmethod
    def _transports(cls, transports: list[str]) -> list[str]:
        if not transports:
            raise ValueError(f"list at least one transport of {list(TRANSPORTS)}")
        return transports

    @field_validator("schedule")
    @classmethod
    def _sorted(cls, schedule: list[ScheduleEntry]) -> list[ScheduleEntry]:
        times = [e.t_s for e in schedule]
        if times != sorted(times):
            raise ValueError(f"entries must be in time order (t_s = {times})")
        return schedule


@dataclass(frozen=True)
class Expectation:
    """One requirement on one metric: kind 'bool' | 'bound' | 'near' | 'obstacle'."""

    metric: str
    kind: str
    value: Any

    def describe(self) -> str:
        """The requirement in words, e.g. ``reconverge_s <= 12``."""
        if self.kind == "bool":
            return f"{self.metric} is {str(self.value).lower()}"
        if self.kind == "bound":
            lo, hi = self.value
            if lo is not None and hi is not None:
                return f"{lo:g} <= {self.metric} <= {hi:g}"
            return f"{self.metric} >= {lo:g}" if lo is not None else f"{self.metric} <= {hi:g}"
        if self.kind == "near":
            point, r = self.value
            return f"final position within {r:g} m of {list(point)}"
        return f"collides with {self.value!r}"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring).

    mission: the validated gcs.mission Mission; world: the sim_bridge World (simulated
    environment); world_raw: the world as JSON (for the MAVLink simulator's --world file);
    expectations: per controller, the merged list; source: the file it came from (or None);
    travel_planner: the coefficient planner's settings (a
    gcs.offboard.guidance.travel_planner.PlannerConfig) when the scenario gives
    ``travel_planner`` (issue 19; the world's ``sensors`` feed it), else None.
    """

    name: str
    title: str
    description: str
    thesis: str
    vehicle: str
    seed: int
    mission: Any
    world: Any
    world_raw: dict[str, Any]
    start_s: float
    end_s: float
    release_ramp_s: float
    schedule: tuple[ScheduleEntry, ...]
    disturbance: tuple[float, float] | None
    reconverge_threshold_m: float
    settle_s: float
    controllers: tuple[str, ...]
    expectations: dict[str, tuple[Expectation, ...]]
    transports: tuple[str, ...]
    gif: bool
    source: str | None = None
    travel_planner: Any = None
    raw: dict[str, Any] = field(default_factory=dict, repr=False)
