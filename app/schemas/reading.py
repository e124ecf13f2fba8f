from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Annotated

from pydantic import Field

from app.schemas.common import Instant, Latitude, Longitude, Number, Read, Strict


class Kind(StrEnum):
    """``drought``: an index in [0, 1]; ``moisture``: volumetric water content in %."""

    drought = "drought"
    moisture = "moisture"


class Source(StrEnum):
    """``probe``: readings uploaded by hand or by fixed sensors; ``rover``: the rover's
    sensor during a cruise (one reading per cell and cruise)."""

    probe = "probe"
    rover = "rover"


class ReadingCreate(Strict):
    """``drought``: an index in [0, 1]; ``moisture``: volumetric water content in %."""

    sensor_id: Annotated[str, Field(min_length=1, max_length=100)]
    measured_at: Instant
    lat: Latitude
    lon: Longitude
    value: Annotated[float, Number, Field(ge=0, le=100)]
    kind: Kind = Kind.drought


class ReadingBatch(Strict):
    readings: Annotated[list[ReadingCreate], Field(min_length=1, max_length=100_000)]


class ReadingRead(Read):
    """A stored reading: as measured, its cell, and its drought index. A rover reading is
    the mean of the ``samples`` its sensor took over one cell in cruise ``cruise_id``."""

    id: int
    sensor_id: str
    measured_at: datetime
    lat: float
    lon: float
    row: int
    col: int
    kind: Kind
    value: float
    drought: float
    samples: int
    cruise_id: int | None


class ReadingsStored(Read):
    stored: int
    field_id: int


class DroughtGrid(Read):
    """The drought index the ants steer by, where each value comes from, and the best
    estimate the dose is computed from (docs/specification.md section 2)."""

    rows: int
    cols: int
    drought: list[list[float]] = Field(description="the index the route choice uses")
    basis: list[list[int]] = Field(description="index into basis_names, per cell")
    basis_names: list[str]
    estimate: list[list[float]] = Field(
        description="best estimate of each cell's drought (the dose's mean), 0 where not drivable"
    )
    measured_cells: int
    readings: int
