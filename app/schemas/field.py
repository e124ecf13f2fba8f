from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import Field, model_validator

from app.schemas.common import (
    DEFAULT_LAT,
    DEFAULT_LON,
    Cell,
    Latitude,
    Longitude,
    Number,
    Read,
    Strict,
)

Name = Annotated[str, Field(min_length=1, max_length=200)]
CellSize = Annotated[float, Number, Field(gt=0, le=1000, description="cell edge in metres")]
Rotation = Annotated[
    float, Number, Field(ge=-360, le=360, description="degrees clockwise from north")
]
Percent = Annotated[float, Number, Field(gt=0, le=100, description="volumetric water content, %")]
DryRate = Annotated[
    float,
    Number,
    Field(ge=0, le=1, description="drought index the soil gains a day without water"),
]

TawMm = Annotated[
    float,
    Number,
    Field(
        gt=0,
        le=10_000,
        description="total available water of the root zone in mm (FAO-56's TAW): "
        "a unit of drought takes taw_mm / irrigation_efficiency litres a square metre; "
        "the default 1.0 is the paper's scale, which the default rover can keep",
    ),
]
RootDepth = Annotated[
    float,
    Number,
    Field(
        gt=0,
        le=10,
        description="root depth in m: when given, taw_mm is computed from it, "
        "field_capacity and wilting_point (FAO-56 eq. 82)",
    ),
]
CropKc = Annotated[
    float, Number, Field(ge=0, le=3, description="crop coefficient: crop ET = kc x ET0")
]
StressP = Annotated[
    float,
    Number,
    Field(ge=0.05, le=0.95, description="drought index where water stress begins (FAO-56 p)"),
]
Efficiency = Annotated[
    float,
    Number,
    Field(gt=0.05, le=1, description="share of the water given that reaches the roots"),
]


def taw_of(field_capacity: float, wilting_point: float, root_depth_m: float) -> float:
    """FAO-56 eq. 82 with water contents in %: 1000 (FC - WP) / 100 x Zr mm."""
    return round(10.0 * (field_capacity - wilting_point) * root_depth_m, 6)


class FieldBase(Strict):
    name: Name
    cell_size: CellSize = 1.0
    lat: Latitude = DEFAULT_LAT
    lon: Longitude = DEFAULT_LON
    rotation: Rotation = 0.0
    field_capacity: Percent = 35.0
    wilting_point: Percent = 12.0
    dry_rate_per_day: DryRate = 0.05
    taw_mm: TawMm = 1.0
    root_depth_m: RootDepth | None = None
    crop_kc: CropKc = 1.0
    stress_p: StressP = 0.5
    irrigation_efficiency: Efficiency = 1.0

    @model_validator(mode="after")
    def _soil(self) -> FieldBase:
        if self.wilting_point >= self.field_capacity:
            raise ValueError(
                f"wilting_point ({self.wilting_point}) must be below field_capacity "
                f"({self.field_capacity})"
            )
        if self.root_depth_m is not None:
            self.taw_mm = taw_of(self.field_capacity, self.wilting_point, self.root_depth_m)
        return self


class FieldCreate(FieldBase):
    """A field from a JSON body: ``grid`` holds one text row per string (``#=c~.``)."""

    grid: Annotated[
        # No pattern: the map parser names the unknown character and where it is.
        list[Annotated[str, Field(min_length=1, max_length=2000)]],
        Field(min_length=1, max_length=2000),
    ]


class FieldUpdate(Strict):
    """Corrections to a field (absent: unchanged). The map's cells stay, so its cruises
    stay; readings are placed again from their latitude/longitude; moisture readings are
    converted again with new soil values. See `app.services.fields.update`."""

    name: Name | None = None
    dry_rate_per_day: DryRate | None = None
    cell_size: CellSize | None = None
    lat: Latitude | None = None
    lon: Longitude | None = None
    rotation: Rotation | None = None
    field_capacity: Percent | None = None
    wilting_point: Percent | None = None
    taw_mm: TawMm | None = None
    root_depth_m: RootDepth | None = None
    crop_kc: CropKc | None = None
    stress_p: StressP | None = None
    irrigation_efficiency: Efficiency | None = None


class FieldRead(FieldBase):
    id: int
    rows: int
    cols: int
    revision: int = Field(description="counts edits of cell size, corner, rotation or soil")
    located: bool = Field(description="false while the field sits at the demo location")
    created_at: datetime


class Locator(Read):
    """Latitude/longitude to grid coordinates, linear about the field's centre (within a
    few centimetres across a kilometre): ``row = row0 + drow_dlat * (lat - lat0) +
    drow_dlon * (lon - lon0)``, ``col`` alike; cell (r, c) covers [r, r+1) x [c, c+1)."""

    lat0: float
    lon0: float
    row0: float
    drow_dlat: float
    drow_dlon: float
    col0: float
    dcol_dlat: float
    dcol_dlon: float


class FieldDetail(FieldRead):
    grid: list[str] = Field(description="the map's text rows; S and T where it marks them")
    start: Cell | None = Field(description="the start the map file marks (S), if any")
    target: Cell | None = Field(description="the target the map file marks (T), if any")
    counts: dict[str, int]
    locator: Locator
