"""Vehicle state and commands: arm, takeoff, mission start/pause/resume/reverse/speed, hold,
land, RTL, kill (flight termination). Refusals are 409 with `{"command", "reason"}`; no
vehicle is 503."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable
from typing import Any, Literal

from fastapi import APIRouter, HTTPException, status
from pydantic import BaseModel, ConfigDict

from gcs.mission.input_limits import input_limit_problems
from gcs.web.deps import FlightDep, SettingsDep, StoreDep, TelemetryAccess, TokenRequired
from gcs.web.flight import CommandRefused
from gcs.web.missions import mission_name, validate_mission_dict
from gcs.web.problems import problem_detail, unprocessable
from gcs.web.schemas import CommandResult, SpeedRequest, StartMissionRequest, TakeoffRequest
from gcs.web.store import InvalidMissionId, MissionNotFound

router = APIRouter(prefix="/api/vehicle", tags=["vehicle"])

REFUSED = {
    409: {"description": "refused by the vehicle or the runner: {command, reason}"},
    503: {"description": "no vehicle connected"},
}


def _refused(e: CommandRefused) -> HTTPException:
    return HTTPException(e.status_code, detail={"command": e.command, "reason": e.reason})


async def _run(command: str, call: Awaitable[str] | str) -> CommandResult:
    try:
        message = await call if not isinstance(call, str) else call
    except CommandRefused as e:
        raise _refused(e) from None
    return CommandResult(command=command, message=message)


def _sync(command: str, fn: Any) -> CommandResult:
    try:
        return CommandResult(command=command, message=fn())
    except CommandRefused as e:
        raise _refused(e) from None


def _command(path: str, summary: str):
    """Declare a token-guarded command endpoint answering CommandResult (409 refused, 503 no
    vehicle)."""
    return router.post(path, response_model=CommandResult, responses=REFUSED,
                       dependencies=[TokenRequired], summary=summary)


@router.get(
    "/state",
    dependencies=[TelemetryAccess],
    summary="The latest telemetry frame (same content as the WebSocket)",
)
def vehicle_state(flight: FlightDep) -> dict[str, Any]:
    return flight.telemetry()


@_command("/arm", "Arm the motors")
async def arm(flight: FlightDep) -> CommandResult:
    return await _run("arm", flight.arm())


@_command("/takeoff", "Take off to an altitude above home")
async def takeoff(flight: FlightDep, body: TakeoffRequest) -> CommandResult:
    return await _run("takeoff", flight.takeoff(body.altitude_m))


@_command("/mission/start", "Fly a stored or inline mission (arms and takes off if needed)")
async def start_mission(
    flight: FlightDep, store: StoreDep, settings: SettingsDep, body: StartMissionRequest
) -> CommandResult:
    if (body.mission_id is None) == (body.mission is None):
        raise unprocessable([("mission_id", "give either mission_id or mission")])
    if body.mission is not None:
        # The hard limits first (one cheap pass, no geometry), then "already running".
        over = input_limit_problems(body.mission)
        if over:
            raise unprocessable([(f"mission.{p.location}", p.message) for p in over])
    busy = flight.busy_refusal("start")
    if busy is not None:
        raise _refused(busy)
    if body.mission_id is not None:
        try:
            data = await asyncio.to_thread(store.get, body.mission_id)
        except InvalidMissionId as e:
            raise unprocessable([("mission_id", str(e))]) from None
        except MissionNotFound:
            raise HTTPException(
                status.HTTP_404_NOT_FOUND, f"no mission {body.mission_id!r}"
            ) from None
        except ValueError as e:
            raise HTTPException(status.HTTP_409_CONFLICT, detail=[problem_detail(
                "mission_id", f"stored file is unreadable: {e}", "store")]) from None
        data = data.data
        label = body.mission_id
    else:
        data = body.mission
        label = mission_name(data or {}) or "inline mission"
    try:  # validation off the event loop, within a time budget
        mission, canonical = await asyncio.wait_for(
            asyncio.to_thread(validate_mission_dict, data), settings.validate_budget_s)
    except TimeoutError:
        raise _refused(CommandRefused(
            "start", f"validation took over {settings.validate_budget_s:g} s", 503)) from None
    return await _run("start", flight.start_mission(
        mission, label, canonical, budget_s=settings.validate_budget_s))


@router.get(
    "/mission",
    dependencies=[TelemetryAccess],
    summary="The mission being (or last) flown, so every viewer can draw its path",
    responses={404: {"description": "nothing flown yet"}},
)
def flown_mission(flight: FlightDep) -> dict[str, Any]:
    if flight.flown_mission is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "no mission has been flown yet")
    return {"name": flight.flown_mission_name, "flight": flight.flights,
            "mission": flight.flown_mission}


@_command("/mission/pause", "Stop on the path and hold there")
def pause(flight: FlightDep) -> CommandResult:
    return _sync("pause", flight.pause)


@_command("/mission/resume", "Continue after pause")
def resume(flight: FlightDep) -> CommandResult:
    return _sync("resume", flight.resume)


@_command("/mission/resume-after-link-loss",
          "After a link loss, once guidance says resumable: re-enter offboard and "
          "continue the mission from where the vehicle is")
def resume_after_link_loss(flight: FlightDep) -> CommandResult:
    return _sync("resume-after-link-loss", flight.resume_after_link_loss)


@_command("/mission/reverse", "Fly back along the path")
def reverse(flight: FlightDep) -> CommandResult:
    return _sync("reverse", flight.reverse)


@_command("/mission/speed", "Set the travel speed along the path")
def set_speed(flight: FlightDep, body: SpeedRequest) -> CommandResult:
    return _sync("speed", lambda: flight.set_speed(body.speed_m_s))


@_command("/hold", "Hold position (ends a running mission)")
async def hold(flight: FlightDep) -> CommandResult:
    return await _run("hold", flight.hold())


@_command("/land", "Land now (ends a running mission)")
async def land(flight: FlightDep) -> CommandResult:
    return await _run("land", flight.land())


@_command("/rtl", "Return to launch (ends a running mission)")
async def rtl(flight: FlightDep) -> CommandResult:
    return await _run("rtl", flight.rtl())


class KillRequest(BaseModel):
    """Flight termination needs the word: ``{"confirm": "kill"}`` (the page sends it after a
    hold-to-confirm), so no stray POST stops the motors in the air."""

    model_config = ConfigDict(extra="forbid")

    confirm: Literal["kill"]


@_command("/kill", "Flight termination: emergency disarm, the motors stop (in the air too)")
async def kill(flight: FlightDep, body: KillRequest) -> CommandResult:
    return await _run("kill", flight.kill())
