"""Sweep file model (schema ``streamline.sweep/1``): base scenario, axes, derived values, runs.

A sweep flies one base scenario over a grid of changes (docs/sweeps.md). The pydantic models
here check the file's own structure; :mod:`gcs.scenario.sweep.spec` checks what needs the
base scenario (paths that exist, names that are known) and reports every problem with its
location.

Axes take their values from exactly one of ``grid`` (``{"from", "to", "n"}``: n evenly spaced
numbers, ends included), ``list`` (any JSON values, e.g. vehicle names) or ``random``
(``{"uniform": [lo, hi], "n", "seed"}``: n draws, reproducible from the seed). An axis with a
``path`` writes its value there in the scenario document; one without only feeds ``derived``
values. A derived value is written at its ``path`` from ``wind_vector`` (``speed`` [m/s] and
``towards_deg`` [deg, from north, clockwise] -> ``[n, e, 0]`` m/s NED) or ``sum`` (numbers
and axis names added). Operands are axis names or numbers.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

from gcs.scenario.model import BOOL_METRICS, CONTROLLERS, NUMERIC_METRICS, TRANSPORTS

SCHEMA_ID = "streamline.sweep/1"
SWEEP_METRICS = BOOL_METRICS + NUMERIC_METRICS
DEFAULT_METRICS = ("collision", "min_clearance_m", "max_deviation_m", "reconverge_s",
                   "xte_max_m", "completed")
MAX_RUNS = 200_000
_IDENT = re.compile(r"^[a-z][a-z0-9_]*$")
_NAME = re.compile(r"^[a-z0-9][a-z0-9-]*$")


def _finite(x: float) -> float:
    if not math.isfinite(x):
        raise ValueError(f"must be a finite number (got {x})")
    return x


Finite = Annotated[float, AfterValidator(_finite)]
Operand = Finite | str


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True, frozen=True)


class Grid(_Strict):
    """``n`` evenly spaced values from ``from`` to ``to`` (both included; n = 1: ``from``)."""

    lo: Finite = Field(alias="from")
    hi: Finite = Field(alias="to")
    n: int = Field(ge=1, le=10_000)


class Random(_Strict):
    """``n`` uniform draws in [lo, hi) from a generator seeded with ``seed``."""

    uniform: tuple[Finite, Finite]
    n: int = Field(ge=1, le=10_000)
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _order(self) -> Random:
        if not self.uniform[0] < self.uniform[1]:
            raise ValueError(f"uniform: lo must be below hi (got {list(self.uniform)})")
        return self


class Values(_Strict):
    """Where an axis's values come from: exactly one of grid, list, random."""

    grid: Grid | None = None
    values: list[Any] | None = Field(None, alias="list", min_length=1, max_length=10_000)
    random: Random | None = None

    @model_validator(mode="after")
    def _one(self) -> Values:
        given = [k for k in ("grid", "values", "random") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError('give exactly one of "grid", "list", "random"'
                             + (f" (got {', '.join(given)})" if given else ""))
        return self


class Axis(Values):
    """One swept quantity: its name, where it goes (``path``, optional) and its values."""

    name: str
    path: str | None = None
    unit: str = ""

    @field_validator("name")
    @classmethod
    def _ident(cls, name: str) -> str:
        if not _IDENT.match(name):
            raise ValueError(f"must be lower-case letters, digits and '_' (got {name!r})")
        return name


class WindVector(_Strict):
    """A horizontal wind [m/s NED] of ``speed`` [m/s] towards ``towards_deg`` [deg]."""

    speed: Operand
    towards_deg: Operand


class Derived(_Strict):
    """A value computed from the axes and written at ``path``: exactly one rule."""

    path: str
    wind_vector: WindVector | None = None
    sum: list[Operand] | None = Field(None, min_length=1)

    @model_validator(mode="after")
    def _one(self) -> Derived:
        if (self.wind_vector is None) == (self.sum is None):
            raise ValueError('give exactly one of "wind_vector", "sum"')
        return self


class Envelope(_Strict):
    """The two axes of the heatmaps (``x``, ``y``) and an optional ``facet`` axis (rows)."""

    x: str
    y: str
    facet: str | None = None


class Fine(_Strict):
    """The cluster-sized grid: replacement values per axis name, and repeats."""

    axes: dict[str, Values] = Field(default_factory=dict)
    repeats: int | None = Field(None, ge=1, le=1000)


class SweepFile(_Strict):
    """The sweep file as written."""

    schema_id: Literal["streamline.sweep/1"] = Field(SCHEMA_ID, alias="schema")
    name: str
    title: str = ""
    description: str = ""
    scenario: str
    seed: int = Field(0, ge=0)
    repeats: int = Field(1, ge=1, le=1000)
    set: dict[str, Any] = Field(default_factory=dict)
    axes: list[Axis] = Field(min_length=1, max_length=16)
    derived: list[Derived] = Field(default_factory=list)
    controllers: list[Literal[CONTROLLERS]] = Field(min_length=1)  # type: ignore[valid-type]
    transports: list[Literal[TRANSPORTS]] = Field(  # type: ignore[valid-type]
        default_factory=lambda: ["inprocess"], min_length=1)
    metrics: list[Literal[SWEEP_METRICS]] = Field(  # type: ignore[valid-type]
        default_factory=lambda: list(DEFAULT_METRICS), min_length=1)
    envelope: Envelope | None = None
    fine: Fine | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, name: str) -> str:
        if not _NAME.match(name):
            raise ValueError(f"must be lower-case letters, digits and '-' (got {name!r})")
        return name
