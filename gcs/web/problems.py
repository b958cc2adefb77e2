"""Mission/plan problems as FastAPI-style 422 details (`{"loc": [...], "msg", "type"}`).

gcs.mission reports a problem's location as a path string (`segments[3].radius`); the API
returns it both as that string and split into FastAPI's `loc` list, so the browser can
point at the offending segment and a generic client sees the familiar shape.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

from fastapi import HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

_TOKEN_RE = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def location_to_loc(location: str, root: str = "body") -> list[str | int]:
    """'segments[3].radius' -> ['body', 'segments', 3, 'radius']."""
    loc: list[str | int] = [root] if root else []
    for name, index in _TOKEN_RE.findall(location):
        loc.append(int(index) if index else name)
    return loc


def problem_detail(location: str, message: str, kind: str, root: str = "body") -> dict[str, Any]:
    """One 422 detail entry."""
    return {
        "loc": location_to_loc(location, root),
        "location": location,
        "msg": message,
        "type": kind,
    }


def unprocessable(
    problems: Iterable[tuple[str, str]], kind: str = "mission", root: str = "body"
) -> HTTPException:
    """An HTTP 422 whose detail lists every (location, message) problem."""
    return HTTPException(
        status_code=422, detail=[problem_detail(loc, msg, kind, root) for loc, msg in problems]
    )


def located_422(request: Request, exc: Exception) -> JSONResponse:
    """FastAPI's request validation errors as located 422s that always render: the offending
    input is not echoed (NaN or a 10 MB string made the default handler fail or balloon)."""
    assert isinstance(exc, RequestValidationError)
    detail = []
    for err in exc.errors():
        loc = [x if isinstance(x, int) else str(x) for x in err.get("loc", ())]
        location = ".".join(str(x) for x in loc[1:]) or str(loc[0] if loc else "")
        detail.append({"loc": loc, "location": location, "msg": str(err.get("msg", ""))[:500],
                       "type": str(err.get("type", ""))})
    return JSONResponse(status_code=422, content={"detail": detail})
