"""Loading a sweep file into a :class:`Sweep`, reporting every problem with its location.

``load_sweep(path, fine=False)`` reads a ``streamline.sweep/1`` file (docs/sweeps.md),
resolves its base scenario (a built-in name or a path relative to the sweep file; its mission
and world are inlined so paths like ``world.wind[0].steps[0].t_s`` reach into them), checks
that every axis, ``set`` and derived path exists in the base scenario and that every operand
names an axis, and raises :class:`SweepError` with all problems found. With ``fine`` the
file's ``fine`` grid replaces the axes it names (and the repeats).
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from gcs.mission.io import problems_from_validation_error
from gcs.mission.validation import Problem, ProblemsError
from gcs.scenario.sweep import docpath
from gcs.scenario.sweep.model import MAX_RUNS, Derived, Envelope, SweepFile, Values


class SweepError(ProblemsError):
    """A sweep file that cannot be used; ``problems`` lists every problem with its location."""

    subject = "sweep"


@dataclass(frozen=True)
class AxisPlan:
    """One axis with its values resolved (numbers rounded to 9 digits)."""

    name: str
    path: str | None
    unit: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the base scenario document, the axes and what to fly per cell."""

    name: str
    title: str
    description: str
    base_doc: dict[str, Any]
    base_dir: str
    scenario_name: str
    seed: int
    repeats: int
    fixed: tuple[tuple[str, Any], ...]
    axes: tuple[AxisPlan, ...]
    derived: tuple[Derived, ...]
    controllers: tuple[str, ...]
    transports: tuple[str, ...]
    metrics: tuple[str, ...]
    envelope: Envelope
    fine: bool
    source: str | None

    @property
    def n_cells(self) -> int:
        """Number of parameter points (product of the axis lengths)."""
        return int(np.prod([len(a.values) for a in self.axes]))

    @property
    def n_runs(self) -> int:
        """Cells x controllers x transports x repeats."""
        return self.n_cells * len(self.controllers) * len(self.transports) * self.repeats

    def digest(self) -> str:
        """A hash of everything that decides the rows (a resumed sweep must match it)."""
        blob = json.dumps({"base": self.base_doc, "seed": self.seed, "repeats": self.repeats,
                           "fixed": self.fixed, "axes": [a.__dict__ for a in self.axes],
                           "derived": [d.model_dump(by_alias=True) for d in self.derived],
                           "controllers": self.controllers, "transports": self.transports,
                           "metrics": self.metrics}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def axis_values(v: Values) -> tuple[Any, ...]:
    """The values an axis takes, in order (grids and draws rounded to 9 digits)."""
    if v.grid is not None:
        g = v.grid
        pts = np.linspace(g.lo, g.hi, g.n) if g.n > 1 else np.array([g.lo])
        return tuple(round(float(x), 9) for x in pts)
    if v.random is not None:
        r = v.random
        draws = np.random.default_rng(r.seed).uniform(r.uniform[0], r.uniform[1], r.n)
        return tuple(round(float(x), 9) for x in draws)
    assert v.values is not None
    return tuple(v.values)


def _base(spec: SweepFile, base: Path) -> tuple[dict[str, Any] | None, Path, list[Problem]]:
    from gcs.scenario.loader import ScenarioError, load_scenario, read_json_file, scenario_dir

    p = Path(spec.scenario)
    candidates = [p if p.is_absolute() else base / p, scenario_dir() / f"{spec.scenario}.json"]
    path = next((c for c in candidates if c.is_file()), None)
    if path is None:
        return None, base, [Problem("scenario", f"{spec.scenario!r} is neither a built-in "
                                                "scenario nor a file")]
    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        return None, path.parent, [Problem(f"scenario ({path})" + (
            f".{q.location}" if q.location else ""), q.message) for q in exc.problems]
    doc = copy.deepcopy(sc.raw)
    for key in ("mission", "world"):
        if isinstance(doc.get(key), str):
            ref = Path(doc[key])
            doc[key], probs = read_json_file(ref if ref.is_absolute() else path.parent / ref, key)
            if probs:
                return None, path.parent, probs
    return doc, path.parent, []


def _operands(d: Derived) -> list[Any]:
    if d.wind_vector is not None:
        return [d.wind_vector.speed, d.wind_vector.towards_deg]
    return list(d.sum or [])


def _cross_checks(spec: SweepFile, doc: dict[str, Any]) -> list[Problem]:
    problems: list[Problem] = []
    names = [a.name for a in spec.axes]
    for i, a in enumerate(spec.axes):
        if names.index(a.name) != i:
            problems.append(Problem(f"axes[{i}].name", f"{a.name!r} is used by an earlier axis"))
        if a.path is not None:
            problems += _path_problem(doc, a.path, f"axes[{i}].path")
    for key in spec.set:
        problems += _path_problem(doc, key, f"set.{key}")
    for i, d in enumerate(spec.derived):
        problems += _path_problem(doc, d.path, f"derived[{i}].path")
        rule = "wind_vector" if d.wind_vector is not None else "sum"
        for j, op in enumerate(_operands(d)):
            if isinstance(op, str) and op not in names:
                where = (f"derived[{i}].wind_vector.{('speed', 'towards_deg')[j]}"
                         if rule == "wind_vector" else f"derived[{i}].sum[{j}]")
                problems.append(Problem(where, f"{op!r} is not an axis (axes: "
                                               f"{', '.join(names)})"))
    if spec.envelope is not None:
        for k in ("x", "y", "facet"):
            v = getattr(spec.envelope, k)
            if v is not None and v not in names:
                problems.append(Problem(f"envelope.{k}", f"{v!r} is not an axis"))
    if spec.fine is not None:
        for k in spec.fine.axes:
            if k not in names:
                problems.append(Problem(f"fine.axes.{k}", f"{k!r} is not an axis"))
    listed = doc.get("controllers", {})
    for i, c in enumerate(spec.controllers):
        if c not in listed:
            problems.append(Problem(f"controllers[{i}]", f"the base scenario does not list "
                                                         f"{c!r} (it lists {', '.join(listed)})"))
    if "geometric" in spec.controllers and "mavlink" in spec.transports:
        problems.append(Problem("transports", "the geometric controller is in-process only"))
    return problems


def _path_problem(doc: dict[str, Any], path: str, where: str) -> list[Problem]:
    try:
        docpath.get(doc, path)
    except docpath.PathError as exc:
        return [Problem(where, str(exc))]
    return []


def sweep_from_dict(data: Any, base_dir: str | os.PathLike[str] = ".",
                    source: str | None = None, fine: bool = False) -> Sweep:
    """Validate a parsed sweep file; raises :class:`SweepError` listing every problem."""
    if not isinstance(data, dict):
        raise SweepError([Problem("", "a sweep must be a JSON object, got "
                                      f"{type(data).__name__}")], source)
    problems: list[Problem] = []
    if "schema" not in data:
        problems.append(Problem("schema", "required field is missing (expected "
                                          "'streamline.sweep/1')"))
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as exc:
        raise SweepError(problems + problems_from_validation_error(exc), source) from None
    doc, sc_dir, probs = _base(spec, Path(base_dir))
    problems += probs
    if doc is not None:
        problems += _cross_checks(spec, doc)
    if fine and spec.fine is None:
        problems.append(Problem("fine", "this sweep has no fine grid"))
    if problems:
        raise SweepError(problems, source)
    assert doc is not None
    fine_axes = spec.fine.axes if (fine and spec.fine) else {}
    axes = tuple(AxisPlan(a.name, a.path, a.unit, axis_values(fine_axes.get(a.name, a)))
                 for a in spec.axes)
    repeats = spec.fine.repeats if (fine and spec.fine and spec.fine.repeats) else spec.repeats
    env = spec.envelope or Envelope(x=axes[0].name, y=axes[min(1, len(axes) - 1)].name)
    sweep = Sweep(name=spec.name, title=spec.title or spec.name, description=spec.description,
                  base_doc=doc, base_dir=str(sc_dir), scenario_name=str(doc.get("name")),
                  seed=spec.seed, repeats=repeats, fixed=tuple(spec.set.items()), axes=axes,
                  derived=tuple(spec.derived), controllers=tuple(dict.fromkeys(spec.controllers)),
                  transports=tuple(dict.fromkeys(spec.transports)),
                  metrics=tuple(dict.fromkeys(spec.metrics)), envelope=env, fine=fine,
                  source=source)
    if sweep.n_runs > MAX_RUNS:
        raise SweepError([Problem("axes", f"{sweep.n_runs} runs is over the limit of "
                                          f"{MAX_RUNS}")], source)
    return sweep


def load_sweep(path: str | os.PathLike[str], fine: bool = False) -> Sweep:
    """Read and validate a sweep file; raises :class:`SweepError` (with ``source``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepError([Problem("", f"cannot read the file: {exc.strerror or exc}")],
                         str(p)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SweepError([Problem(f"line {exc.lineno} column {exc.colno}",
                                  f"not valid JSON: {exc.msg}")], str(p)) from None
    return sweep_from_dict(data, p.parent, str(p), fine)
