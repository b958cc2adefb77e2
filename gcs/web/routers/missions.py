"""Missions: CRUD over the mission store, validation, import/export (JSON and QGC .plan)."""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Body, HTTPException, Query, Response, status

from gcs.mission.plan_export import export_origin, mission_to_plan
from gcs.mission.plan_format import PlanFormatError
from gcs.mission.plan_import import import_plan
from gcs.mission.validation import MissionError
from gcs.web.deps import StoreDep, TokenRequired
from gcs.web.missions import mission_name, segment_count, validate_mission_dict
from gcs.web.problems import problem_detail, unprocessable
from gcs.web.schemas import ImportResult, MissionSummary, StoredMissionOut, ValidationReport
from gcs.web.store import (
    InvalidMissionId,
    MissionNotFound,
    StoredMission,
    StoreFull,
    check_mission_id,
)

router = APIRouter(prefix="/api/missions", tags=["missions"], dependencies=[TokenRequired])

MISSION_BODY_DOC = (
    "A mission document (`streamline.mission/1`): name, defaults, segments (line, circle, "
    "hover; points [north, east, down] metres from home), obstacles, geofence."
)
MissionBody = Annotated[dict[str, Any], Body(description=MISSION_BODY_DOC)]


def _checked_id(mission_id: str) -> str:
    try:
        return check_mission_id(mission_id)
    except InvalidMissionId as e:
        raise unprocessable([("mission_id", str(e))], root="path") from None


def _out(stored: StoredMission) -> StoredMissionOut:
    return StoredMissionOut(id=stored.mission_id, modified_s=stored.modified_s, mission=stored.data)


def _get(store: StoreDep, mission_id: str) -> StoredMission:
    try:
        return store.get(_checked_id(mission_id))
    except MissionNotFound:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no mission {mission_id!r}") from None
    except ValueError as e:  # a corrupt file on disk: the request is fine, the store is not
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail=[problem_detail("mission_id", f"stored file is unreadable: {e}", "store",
                                   root="path")],
        ) from None


def _create(store: StoreDep, base: str, canonical: dict[str, Any]) -> StoredMission:
    try:
        return store.create(base, canonical)
    except StoreFull as e:
        raise HTTPException(status.HTTP_409_CONFLICT, str(e)) from None


@router.get("", response_model=list[MissionSummary], summary="List stored missions")
def list_missions(store: StoreDep) -> list[MissionSummary]:
    return [
        MissionSummary(
            id=m.mission_id,
            name=mission_name(m.data),
            segments=segment_count(m.data),
            modified_s=m.modified_s,
        )
        for m in store.list_all()
    ]


@router.post(
    "/validate",
    response_model=ValidationReport,
    summary="Validate a mission without storing it",
    responses={422: {"description": "every problem with its location"}},
)
def validate(body: MissionBody) -> ValidationReport:
    _, canonical = validate_mission_dict(body)
    return ValidationReport(
        name=mission_name(canonical), segments=segment_count(canonical), mission=canonical
    )


@router.post(
    "",
    response_model=StoredMissionOut,
    status_code=status.HTTP_201_CREATED,
    summary="Store a new mission (id derived from its name)",
)
def create_mission(store: StoreDep, body: MissionBody) -> StoredMissionOut:
    _, canonical = validate_mission_dict(body)
    return _out(_create(store, mission_name(canonical) or "mission", canonical))


@router.get("/{mission_id}", response_model=StoredMissionOut, summary="Read a stored mission")
def read_mission(store: StoreDep, mission_id: str) -> StoredMissionOut:
    return _out(_get(store, mission_id))


@router.put(
    "/{mission_id}",
    response_model=StoredMissionOut,
    summary="Create or replace a mission under this id (validated, written atomically)",
)
def put_mission(store: StoreDep, mission_id: str, body: MissionBody) -> StoredMissionOut:
    mission_id = _checked_id(mission_id)
    _, canonical = validate_mission_dict(body)
    return _out(store.put(mission_id, canonical))


@router.delete(
    "/{mission_id}", status_code=status.HTTP_204_NO_CONTENT, summary="Delete a stored mission"
)
def delete_mission(store: StoreDep, mission_id: str) -> Response:
    try:
        store.delete(_checked_id(mission_id))
    except MissionNotFound:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no mission {mission_id!r}") from None
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post(
    "/import",
    response_model=ImportResult,
    summary="Import a mission file (ours or a QGroundControl .plan); optionally store it",
)
def import_mission(
    store: StoreDep,
    body: Annotated[Any, Body(description="the parsed file: our mission JSON or a .plan")],
    format: Annotated[
        Literal["auto", "json", "plan"], Query(description="file format (auto: by content)")
    ] = "auto",
    name: Annotated[str | None, Query(max_length=200)] = None,
    use_plan_speeds: Annotated[
        bool, Query(description=".plan: apply hoverSpeed and DO_CHANGE_SPEED items")
    ] = False,
    save: Annotated[bool, Query(description="store the imported mission")] = False,
) -> ImportResult:
    if format == "auto":
        is_plan = isinstance(body, dict) and body.get("fileType") == "Plan"
        format = "plan" if is_plan else "json"
    origin: dict[str, float] | None = None
    notes: list[str] = []
    if format == "plan":
        try:
            imported = import_plan(body, name=name, use_plan_speeds=use_plan_speeds)
        except PlanFormatError as e:
            raise unprocessable(
                [(p.location, p.message) for p in e.problems], kind="plan"
            ) from None
        except MissionError as e:
            raise unprocessable([(p.location, p.message) for p in e.problems]) from None
        canonical = imported.canonical
        notes = imported.notes
        origin = imported.origin_dict()
    else:
        data = body
        if name is not None and isinstance(data, dict):
            data = {**data, "name": name}
        _, canonical = validate_mission_dict(data)
    saved_id = None
    if save:
        saved_id = _create(store, mission_name(canonical) or "imported", canonical).mission_id
    return ImportResult(mission=canonical, format=format, origin=origin, notes=notes, id=saved_id)


@router.get(
    "/{mission_id}/export",
    summary="Download a stored mission as our JSON or as a QGroundControl .plan",
    responses={200: {"content": {"application/json": {}}}},
)
def export_mission(
    store: StoreDep,
    mission_id: str,
    format: Literal["json", "plan"] = "json",
    lat: Annotated[float | None, Query(description=".plan home latitude [deg]")] = None,
    lon: Annotated[float | None, Query(description=".plan home longitude [deg]")] = None,
    alt: Annotated[float | None, Query(description=".plan home altitude AMSL [m]")] = None,
) -> Response:
    stored = _get(store, mission_id)
    if format == "plan":
        try:
            origin = export_origin(stored.data, lat, lon, alt)
        except PlanFormatError as e:
            # a query value (lat, lon, alt) or the stored mission's home (home.lat_deg ...)
            p = e.problems[0]
            root = "query" if p.location in ("lat", "lon", "alt") else "mission"
            raise unprocessable([(p.location, p.message)], root=root) from None
        try:
            doc = mission_to_plan(stored.data, origin)
        except PlanFormatError as e:
            raise unprocessable(
                [(p.location, p.message) for p in e.problems], kind="plan"
            ) from None
        filename = f"{stored.mission_id}.plan"
    else:
        doc = stored.data
        filename = f"{stored.mission_id}.json"
    return Response(
        content=json.dumps(doc, indent=2, allow_nan=False) + "\n",
        media_type="application/json",
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )
