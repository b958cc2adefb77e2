"""Request and response models of the HTTP API (the mission body itself is gcs.mission's)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from gcs.mission.input_limits import MAX_COORDINATE_M

# Strict JSON numbers: no "1.0" or true coerced, no NaN/Infinity, bounded.
Metres = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-MAX_COORDINATE_M,
                                le=MAX_COORDINATE_M)]
MissionId = Annotated[str, Field(strict=True, min_length=1, max_length=64)]


class Health(BaseModel):
    """Liveness and what the server is connected to."""

    status: Literal["ok"] = "ok"
    version: str
    vehicle: str = Field(description="'none', 'sim' or the MAVLink URL flown")
    link: str = Field(description="link state: none, connecting, ok, lost")
    read_only_telemetry: bool


class MissionSummary(BaseModel):
    """One stored mission in a listing."""

    id: str
    name: str
    segments: int
    modified_s: float = Field(description="file modification time [s since the epoch]")


class StoredMissionOut(BaseModel):
    """A stored mission: its id and the canonical mission document."""

    id: str
    modified_s: float
    mission: dict[str, Any]


class ValidationReport(BaseModel):
    """A mission that passed validation, with its totals."""

    valid: Literal[True] = True
    name: str
    segments: int
    path_length_m: float | None = None
    mission: dict[str, Any] = Field(description="the canonical form of the mission")


class ImportResult(BaseModel):
    """An imported file: the mission, the geodetic origin used and what was not carried over."""

    mission: dict[str, Any]
    format: Literal["json", "plan"]
    origin: dict[str, float] | None = Field(
        None, description="plannedHomePosition used as local origin (lat_deg, lon_deg, alt_m)"
    )
    notes: list[str] = []
    id: str | None = Field(None, description="id it was saved under (when save=true)")


class FieldPreviewRequest(BaseModel):
    """A quiver grid request: the mission, a horizontal window and a grid spacing.

    The window is in local NED metres; the grid is at `down_m` (default: the altitude of
    the segment nearest the window centre). `segment`: evaluate one segment's field only
    (default: each grid point uses its nearest segment, the field the vehicle would see
    after re-acquisition).
    """

    model_config = ConfigDict(extra="forbid")

    mission: dict[str, Any]
    north_min_m: Metres
    north_max_m: Metres
    east_min_m: Metres
    east_max_m: Metres
    spacing_m: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.01,
                                      le=MAX_COORDINATE_M)]
    down_m: Metres | None = None
    segment: int | None = Field(None, strict=True, ge=0, le=10_000)


class FieldPreview(BaseModel):
    """Velocity vectors on a grid: positions [m NED] and horizontal velocities [m/s]."""

    down_m: float
    north_m: list[float]
    east_m: list[float]
    vel_north_m_s: list[float]
    vel_east_m_s: list[float]
    vel_down_m_s: list[float]
    segment: list[int] = Field(description="index of the segment each vector comes from")


class CommandResult(BaseModel):
    """A command the vehicle or runner accepted."""

    command: str
    ok: Literal[True] = True
    message: str = ""


class TakeoffRequest(BaseModel):
    """Take off to an altitude above home [m]."""

    model_config = ConfigDict(extra="forbid")

    altitude_m: float = Field(1.5, strict=True, allow_inf_nan=False, gt=0.0, le=120.0)


class StartMissionRequest(BaseModel):
    """Fly a stored mission (by id) or an inline mission document."""

    model_config = ConfigDict(extra="forbid")

    mission_id: MissionId | None = None
    mission: dict[str, Any] | None = None


class SpeedRequest(BaseModel):
    """New travel speed along the path [m/s]; 0 holds on the path, negative flies back."""

    model_config = ConfigDict(extra="forbid")

    speed_m_s: float = Field(strict=True, allow_inf_nan=False, ge=-5.0, le=5.0)
