"""Paths into a scenario document: ``world.wind[0].steps[1].t_s``, ``end_s``, ``vehicle``.

A path is dot-separated keys, each optionally followed by ``[i]`` list indices. ``parse``
turns it into steps (str keys, int indices) or raises :class:`PathError`; ``get`` and
``put`` read and replace a value that already exists in the document (a sweep changes
numbers the scenario has; it does not invent fields), ``put`` working on a copy the caller
made.
"""

from __future__ import annotations

import re
from typing import Any

_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_INDEX = re.compile(r"\[(\d+)\]")

Step = str | int


class PathError(ValueError):
    """A path that is malformed or does not lead to a value in the document."""


def parse(path: str) -> tuple[Step, ...]:
    """``"world.wind[0].t_s"`` -> ``("world", "wind", 0, "t_s")``; PathError if malformed."""
    if not isinstance(path, str) or not path:
        raise PathError("a path must be a non-empty string like 'world.wind[0].steps[0].t_s'")
    steps: list[Step] = []
    for part in path.split("."):
        m = _STEP.match(part)
        if m is None:
            raise PathError(f"{path!r}: {part!r} is not a key with optional [index] parts")
        steps.append(m.group(1))
        steps += [int(i) for i in _INDEX.findall(m.group(2))]
    return tuple(steps)


def _walk(doc: Any, steps: tuple[Step, ...], path: str) -> Any:
    node = doc
    for k, step in enumerate(steps):
        where = _render(steps[:k + 1])
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                n = len(node) if isinstance(node, list) else "no"
                raise PathError(f"{path!r}: {where} is past the end ({n} entries)")
        elif not isinstance(node, dict) or step not in node:
            keys = sorted(node) if isinstance(node, dict) else []
            raise PathError(f"{path!r}: {where} does not exist in the scenario"
                            + (f" (there: {', '.join(keys)})" if keys else ""))
        node = node[step]
    return node


def get(doc: Any, path: str) -> Any:
    """The value at ``path`` in ``doc`` (PathError if it is not there)."""
    return _walk(doc, parse(path), path)


def put(doc: Any, path: str, value: Any) -> None:
    """Replace the existing value at ``path`` in ``doc`` (in place; PathError if absent)."""
    steps = parse(path)
    parent = _walk(doc, steps[:-1], path)
    _walk(parent, steps[-1:], path)
    parent[steps[-1]] = value


def _render(steps: tuple[Step, ...]) -> str:
    out = ""
    for s in steps:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out
