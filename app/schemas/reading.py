from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import Field

from app.schemas.common import Instant, Latitude, Longitude, Strict

Kind = Literal["drought", "moisture"]


class ReadingCreate(Strict):
    """``drought``: an index in [0, 1]; ``moisture``: volumetric water content in %."""

    sensor_id: Annotated[str, Field(min_length=1, max_length=100)]
    measured_at: Instant
    lat: Latitude
    lon: Longitude
    value: Annotated[float, Field(ge=0, le=100)]
    kind: Kind = "drought"


class ReadingBatch(Strict):
    readings: Annotated[list[ReadingCreate], Field(min_length=1, max_length=100_000)]


class ReadingRead(Strict):
    id: int
    sensor_id: str
    measured_at: datetime
    lat: float
    lon: float
    row: int
    col: int
    kind: str
    value: float
    drought: float
    cruise_id: int | None


class ReadingsStored(Strict):
    stored: int
    field_id: int


class DroughtGrid(Strict):
    rows: int
    cols: int
    drought: list[list[float]]
    measured_cells: int
    readings: int
