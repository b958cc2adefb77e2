"""The parameter screen's API: list with metadata, set, diff and apply a QGC .params file.

GET /api/params lists every vehicle parameter with the vehicle's metadata (COMPONENT_METADATA
over MAVLink FTP; the built-in table only while none is available, ``metadata.source``
says which), groups, and markers (``non_default``; ``changed_from_file`` against the last
diffed file or a firmware_params vehicle chosen with POST /api/params/reference). Refusals:
422 with located problems (a value outside the type/range, a bad line of an uploaded file),
404 for a name the vehicle lacks, 409 ``{command, reason}`` while armed (this ground station
refuses; PX4 would accept), 503 without a vehicle. Bodies are bounded (BodyLimit and the
fields' limits); parsing uploaded files runs off the event loop (gcs.params.screen).
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Request
from pydantic import BaseModel, Field, StrictBool, StrictFloat, StrictInt

from airframe.params import ParamError, available_param_vehicles, load_vehicle_params
from gcs.params.screen import MAX_FILE_CHARS, ParamScreen, ScreenError, VehicleLink
from gcs.web.deps import FlightDep, TokenRequired
from gcs.web.flight import FlightService
from gcs.web.problems import unprocessable

router = APIRouter(prefix="/api/params", tags=["parameters"], dependencies=[TokenRequired])

REFUSED = {
    404: {"description": "the vehicle has no such parameter"},
    409: {"description": "refused (armed, or the vehicle refused): {command, reason}"},
    422: {"description": "located problems: value out of range, bad file line"},
    503: {"description": "no vehicle connected"},
}

ParamName = Annotated[str, Field(strict=True, min_length=1, max_length=16,
                                 pattern=r"^[A-Za-z0-9_]+$")]
FileText = Annotated[str, Field(strict=True, max_length=MAX_FILE_CHARS)]
FileName = Annotated[str, Field(strict=True, min_length=1, max_length=200)]


class SetRequest(BaseModel):
    """One parameter write: the value in the parameter's units (an integer for INT32)."""

    name: ParamName
    value: Annotated[StrictInt | StrictFloat, Field(allow_inf_nan=False)]


class FileRequest(BaseModel):
    """An uploaded QGC .params file's text."""

    text: FileText
    name: FileName = "upload.params"


class ApplyRequest(FileRequest):
    """Write the file's differing values; ``confirm`` must be true; ``names`` limits it."""

    confirm: StrictBool = False
    names: Annotated[list[ParamName], Field(max_length=5000)] | None = None


class ReferenceRequest(BaseModel):
    """Compare with firmware_params/<vehicle>.params."""

    vehicle: Annotated[str, Field(strict=True, min_length=1, max_length=64)]


def _armed(flight: FlightService) -> bool | None:
    if flight.vehicle is None or not flight.connected_once:
        return None
    snap = flight.vehicle.snapshot()
    state, _age = flight.link_state(snap)
    return snap.armed if state == "ok" else None


def _system(flight: FlightService) -> Any:
    if flight.vehicle is None or not flight.connected_once:
        return None
    return getattr(flight.vehicle, "system", None)


def get_screen(request: Request, flight: FlightDep) -> ParamScreen:
    """The app's ParamScreen (made on first use, bound to the flight service's vehicle)."""
    screen = getattr(request.app.state, "param_screen", None)
    if screen is None or getattr(screen, "_flight", None) is not flight:
        screen = ParamScreen(VehicleLink(system=lambda: _system(flight),
                                         armed=lambda: _armed(flight)))
        screen._flight = flight  # type: ignore[attr-defined]
        request.app.state.param_screen = screen
    return screen


def _http(exc: ScreenError, command: str) -> HTTPException:
    if exc.status == 422:
        return unprocessable([(exc.location, exc.reason)], kind="param")
    if exc.status == 404:
        return HTTPException(404, detail=[{"loc": ["body", exc.location],
                                           "location": exc.location, "msg": exc.reason,
                                           "type": "param"}])
    return HTTPException(exc.status, detail={"command": command, "reason": exc.reason})


async def _screen_call(command: str, call: Awaitable[dict[str, Any]]) -> dict[str, Any]:
    """Await one ParamScreen call; its ScreenError becomes the located HTTP error."""
    try:
        return await call
    except ScreenError as exc:
        raise _http(exc, command) from None


@router.get("", responses=REFUSED, summary="Every vehicle parameter with its metadata")
async def list_params(request: Request, flight: FlightDep, refresh: bool = True
                      ) -> dict[str, Any]:
    out = await _screen_call("param-list", get_screen(request, flight).listing(refresh=refresh))
    return {**out, "references": available_param_vehicles()}


@router.post("/set", responses=REFUSED, summary="Write one parameter (refused while armed)")
async def set_param(request: Request, flight: FlightDep, body: SetRequest) -> dict[str, Any]:
    return await _screen_call("param-set", get_screen(request, flight).set(body.name, body.value))


@router.post("/diff", responses=REFUSED, summary="Compare an uploaded .params file")
async def diff_file(request: Request, flight: FlightDep, body: FileRequest) -> dict[str, Any]:
    return await _screen_call("param-diff", get_screen(request, flight).diff(body.text, body.name))


@router.post("/apply", responses=REFUSED,
             summary="Write an uploaded file's differing values (confirm: true)")
async def apply_file(request: Request, flight: FlightDep, body: ApplyRequest
                     ) -> dict[str, Any]:
    if not body.confirm:
        raise unprocessable([("confirm", "set confirm: true to write the parameters")],
                            kind="param")
    screen = get_screen(request, flight)
    return await _screen_call("param-apply", screen.apply(body.text, body.name, body.names))


@router.post("/reference", responses=REFUSED,
             summary="Mark parameters changed from firmware_params/<vehicle>.params")
async def set_reference(request: Request, flight: FlightDep, body: ReferenceRequest
                        ) -> dict[str, Any]:
    known = available_param_vehicles()
    if body.vehicle not in known:
        raise unprocessable([("vehicle", f"unknown vehicle {body.vehicle[:64]!r}; known: "
                              f"{', '.join(known)}")], kind="param")
    try:
        ref = await asyncio.to_thread(load_vehicle_params, body.vehicle)
    except ParamError as exc:
        raise unprocessable([("vehicle", str(exc)[:500])], kind="param") from None
    screen = get_screen(request, flight)
    screen.reference = (f"{body.vehicle}.params", ref)
    return {"ok": True, "reference": screen.reference[0], "count": len(ref)}
