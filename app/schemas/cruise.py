from __future__ import annotations

from datetime import datetime
from enum import StrEnum

from pydantic import Field

from app.schemas.common import CellLitres, CellRow, Read, TrackPoint
from app.schemas.mission import Forecast


class CruiseMode(StrEnum):
    simulated = "simulated"
    driven = "driven"


class CruiseStatus(StrEnum):
    """``stopped`` by the operator, ``interrupted`` by the link or the route guard; what
    was driven until then is kept."""

    complete = "complete"
    stopped = "stopped"
    interrupted = "interrupted"


class CruiseDetails(Read):
    """What a driven cruise measured (null for simulated cruises)."""

    algorithm: str | None = None
    mission_id: int | None = None
    track_points: int | None = None
    metres: float | None = Field(default=None, description="metres driven")
    seconds: float | None = Field(default=None, description="seconds from first to last sample")
    incursion_m: float | None = Field(
        default=None, description="deepest the rover went into water or obstacles, metres"
    )
    off_field_m: float | None = Field(
        default=None, description="farthest the rover went beyond the field's edge, metres"
    )
    forecast: Forecast | None = Field(default=None, description="what the mission forecast")
    track: list[TrackPoint] | None = Field(
        default=None, description="the driven track: [Unix time s, lat, lon, pump flow], thinned"
    )
    litres_per_cell: list[CellLitres] | None = Field(
        default=None, description="[row, col, litres] of every watered cell"
    )
    reason: str | None = None


class CruiseRead(Read):
    id: int
    field_id: int
    plan_id: int | None
    round: int | None
    mode: CruiseMode
    status: CruiseStatus
    path: list[CellRow] = Field(description="[row, col] of the cells driven")
    irrigated: list[CellRow] = Field(description="[row, col] of the cells watered")
    litres: float
    readings_taken: int
    started_at: datetime
    ended_at: datetime
    extra: CruiseDetails
