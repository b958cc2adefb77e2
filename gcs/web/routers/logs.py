"""Flight logs: the server's flight list with its files (CSV record, .tlog, summary), and the
vehicle's own ULog files over MAVSDK's LogFiles (docs/logs.md). Every route needs the token.

    GET /api/logs/flights                     {"recording": bool, "flights": [FlightFiles]}
    GET /api/logs/flights/{flight_id}/{kind}  the file (kind csv | tlog | json), attachment
    GET /api/logs/vehicle                     {"logs": [{"id", "date", "size_bytes"}]}
    GET /api/logs/vehicle/{log_id}            the ULog, downloaded from the vehicle first

Ids and kinds come from the URL, so they are checked before any path is built
(gcs.logs.flights): a malformed one (``..``, separators, unknown kind) is a 422 located at
``path.flight_id`` / ``path.kind``, a missing one a 404 located the same way. The vehicle's
logs: 503 without a connected MAVSDK vehicle, 409 while a mission flies (the download shares
the link), 502 when the vehicle does not list or send (MAVSDK's reason). The download is
awaited on the event loop (MAVSDK's callbacks), never blocking it.
"""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Request
from fastapi import Path as PathParam
from fastapi.responses import FileResponse
from starlette.background import BackgroundTask

from gcs.logs.flights import KINDS, FlightLogDir, FlightLogError
from gcs.logs.vehicle_logs import VehicleLogError, VehicleLogs
from gcs.web.deps import FlightDep, TokenRequired
from gcs.web.flight import FlightService
from gcs.web.problems import problem_detail

router = APIRouter(prefix="/api/logs", tags=["logs"], dependencies=[TokenRequired])

LogId = Annotated[int, PathParam(ge=0, le=65535, description="the vehicle's log id")]


def _located(status: int, loc: str, msg: str) -> HTTPException:
    return HTTPException(status, detail=[problem_detail(loc, msg, "logs", root="path")])


def _flight_dir(flight: FlightService) -> FlightLogDir | None:
    return flight.recording.dir


@router.get("/flights", summary="The flights this server recorded, newest first")
def list_flights(flight: FlightDep) -> dict[str, Any]:
    d = _flight_dir(flight)
    return {"recording": d is not None,
            "flights": [f.to_dict() for f in d.flights()] if d is not None else []}


@router.get("/flights/{flight_id:path}/{kind}", summary="One file of a recorded flight",
            response_class=FileResponse,
            responses={404: {"description": "no such flight or file (located)"},
                       422: {"description": "malformed flight id or kind (located)"}})
def download_flight_file(flight_id: str, kind: str, flight: FlightDep) -> FileResponse:
    d = _flight_dir(flight)
    if d is None:
        raise _located(404, "flight_id", "this server records no flights (gcs serve --flights)")
    try:
        path = d.open_path(flight_id, kind)
    except FlightLogError as e:
        raise _located(e.status, e.loc, e.msg) from None
    return FileResponse(path, media_type=KINDS[kind], filename=f"{flight_id}.{kind}")


def _vehicle_logs(request: Request, flight: FlightService, command: str) -> VehicleLogs:
    """The app's one VehicleLogs for the connected system (one LogFiles plugin, so requests
    queue behind each other instead of two downloads sharing the link)."""
    vehicle = flight.vehicle
    system = getattr(vehicle, "system", None)
    if vehicle is None or not flight.connected_once or system is None:
        raise HTTPException(503, detail={"command": command,
                                         "reason": "no vehicle connected over MAVSDK"})
    if flight.mission_active:
        raise HTTPException(409, detail={"command": command,
                                         "reason": "a mission is flying: download logs after "
                                                   "landing (it shares the link)"})
    held = getattr(request.app.state, "vehicle_logs", None)
    if held is None or held[0] is not system:
        if held is not None:
            held[1].close()  # the former system's plugin, here on the loop thread
        held = (system, VehicleLogs(system))
        request.app.state.vehicle_logs = held
    return held[1]


@router.get("/vehicle", summary="The vehicle's log files (MAVSDK LogFiles)")
async def list_vehicle_logs(request: Request, flight: FlightDep) -> dict[str, Any]:
    logs = _vehicle_logs(request, flight, "list logs")
    try:
        entries = await logs.entries()
    except VehicleLogError as e:
        raise HTTPException(502, detail={"command": "list logs", "reason": str(e)}) from None
    return {"logs": [e.to_dict() for e in entries]}


@router.get("/vehicle/{log_id}", summary="Download one of the vehicle's logs (ULog)",
            response_class=FileResponse)
async def download_vehicle_log(log_id: LogId, request: Request,
                               flight: FlightDep) -> FileResponse:
    logs = _vehicle_logs(request, flight, "download log")
    tmp = Path(tempfile.mkdtemp(prefix="gcs-ulog-"))
    dest = tmp / f"log_{log_id}.ulg"
    try:
        await logs.download(log_id, dest)
    except VehicleLogError as e:
        _remove(tmp)
        missing = "has no log" in str(e)
        if missing:
            raise _located(404, "log_id", str(e)) from None
        raise HTTPException(502, detail={"command": "download log", "reason": str(e)}) from None
    except BaseException:
        _remove(tmp)
        raise
    return FileResponse(dest, media_type="application/octet-stream",
                        filename=f"vehicle_log_{log_id}.ulg",
                        background=BackgroundTask(_remove, tmp))


def _remove(folder: Path) -> None:
    for p in folder.glob("*"):
        with contextlib.suppress(OSError):
            p.unlink()
    with contextlib.suppress(OSError):
        folder.rmdir()


@router.get("/{rest:path}", include_in_schema=False)
def not_a_logs_route(rest: str) -> None:
    """Anything else under /api/logs (e.g. a ``..`` a client resolved away): a located 404,
    never a file."""
    raise _located(404, "url", f"no logs resource at /api/logs/{rest[:100]}")
