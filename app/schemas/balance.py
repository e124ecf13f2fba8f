"""The water balance: weather a day, water given by hand, the balance now, an irrigation day."""

from __future__ import annotations

from datetime import date, datetime
from typing import Annotated, Literal

from pydantic import Field, model_validator

from app.schemas.common import Cell, CellItem, CellRow, Day, Instant, Number, Read, Strict

Mm = Annotated[float, Number, Field(ge=0, le=500)]


class WeatherDayCreate(Strict):
    """One day at the field's station: ``et0_mm`` as given, or the measurements FAO-56
    Penman-Monteith needs (daily min and max temperature, mean relative humidity, wind
    at 2 m, solar radiation); ``rain_mm`` as the gauge had it (0 if absent)."""

    day: Day
    rain_mm: Mm = 0.0
    et0_mm: Mm | None = None
    tmin_c: Annotated[float, Number, Field(ge=-60, le=60)] | None = None
    tmax_c: Annotated[float, Number, Field(ge=-60, le=60)] | None = None
    rh_mean: Annotated[float, Number, Field(ge=0, le=100, description="%")] | None = None
    wind_m_s: Annotated[float, Number, Field(ge=0, le=60, description="at 2 m")] | None = None
    solar_mj_m2: Annotated[float, Number, Field(ge=0, le=60, description="MJ/m2/day")] | None = None

    @model_validator(mode="after")
    def _et0_or_station(self) -> WeatherDayCreate:
        measured = (self.tmin_c, self.tmax_c, self.rh_mean, self.wind_m_s, self.solar_mj_m2)
        if self.et0_mm is None and any(v is None for v in measured):
            raise ValueError(
                f"{self.day}: give et0_mm, or all of tmin_c, tmax_c, rh_mean, wind_m_s and "
                "solar_mj_m2 for FAO-56 Penman-Monteith"
            )
        if self.tmin_c is not None and self.tmax_c is not None and self.tmin_c > self.tmax_c:
            raise ValueError(f"{self.day}: tmin_c {self.tmin_c} is above tmax_c {self.tmax_c}")
        return self


class WeatherBatch(Strict):
    days: Annotated[list[WeatherDayCreate], Field(min_length=1, max_length=3660)]


class WeatherDayRead(Read):
    day: date
    et0_mm: float
    rain_mm: float
    et0_source: Literal["given", "penman-monteith"]
    tmin_c: float | None
    tmax_c: float | None
    rh_mean: float | None
    wind_m_s: float | None
    solar_mj_m2: float | None


class WeatherStored(Read):
    stored: int
    field_id: int


class HandWaterCreate(Strict):
    """Water given without the rover: ``litres_per_cell`` on each cell of ``cells``."""

    cells: Annotated[list[CellItem], Field(min_length=1, max_length=250_000)]
    litres_per_cell: Annotated[float, Number, Field(gt=0, le=10_000)]
    given_at: Instant
    note: Annotated[str, Field(max_length=200)] = ""


class HandWaterRead(Read):
    id: int
    field_id: int
    cells: list[CellRow]
    litres_per_cell: float
    given_at: datetime
    note: str


class BalanceRead(Read):
    """Every cell's water balance this morning (`planner.balance`): the drought index
    ``D = depletion / TAW`` (mean and standard deviation), the drying factor learned
    from its readings (1: the field's crop ET), rows of the grid; null off the
    drivable ground. ``days`` replayed from ``since``; ``stressed``: crop cells whose
    mean is past ``stress_p``."""

    field_id: int
    as_of: date
    since: date | None
    days: int
    taw_mm: float
    stress_p: float
    et0_mm: float = Field(description="the reference ET a day the forecast assumes")
    drought: list[list[float | None]]
    sd: list[list[float | None]]
    rate: list[list[float | None]]
    stressed: int
    crop_cells: int


class IrrigationDayCreate(Strict):
    """Plan today's irrigation from ``start`` (absent: where the rover stands, or the
    field's S): ``working_minutes`` of the rover's day, the next irrigation day in
    ``next_in_days``."""

    start: Cell | None = None
    working_minutes: Annotated[float, Number, Field(gt=0, le=1440)] = 240.0
    next_in_days: Annotated[float, Number, Field(ge=0.1, le=30)] = 1.0
    ants: Annotated[int, Number, Field(ge=1, le=500)] = 30
    iterations: Annotated[int, Number, Field(ge=1, le=500)] = 30
    seed: Annotated[int, Number, Field(ge=0, le=2**31 - 1)] = 0


class DayCruiseRead(Read):
    start: Cell
    target: Cell
    litres: float
    seconds: float
    metres: float = Field(description="driven, with refill trips")
    refills: int
    path: list[CellRow]


class WateredCell(Read):
    cell: Cell
    litres: float
    drought: float = Field(description="the balance's mean this morning")


class IrrigationDayRead(Read):
    """What today's irrigation will water (before the rover sets off): each cruise, the
    litres each watered cell gets, and the needy cells left with why."""

    field_id: int
    start: Cell
    end: Cell
    needy: int
    watered: list[WateredCell]
    out_of_reach: list[CellRow] = Field(description="needy, but no drivable way from the start")
    out_of_time: list[CellRow] = Field(description="needy, but the working day ran out first")
    cruises: list[DayCruiseRead]
    litres: float
    seconds: float
    balance_as_of: date
