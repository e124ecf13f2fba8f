from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, File, Query, Response, UploadFile, status
from fastapi.concurrency import run_in_threadpool

from app.api.contract import location
from app.api.uploads import read_limited
from app.deps import CpuDep, RoverPositionDep, SessionDep, SettingsDep, WriteAccess
from app.schemas.balance import (
    BalanceRead,
    HandWaterCreate,
    HandWaterRead,
    IrrigationDayCreate,
    IrrigationDayRead,
    WeatherBatch,
    WeatherDayRead,
    WeatherStored,
)
from app.schemas.common import Day
from app.services import balance, fields, weather

router = APIRouter(prefix="/fields/{field_id}", tags=["water balance"])

WEATHER_STORED: dict[int | str, dict[str, Any]] = {
    201: {"description": "Stored", "headers": location("the field's weather, by day")}
}


def _stored(response: Response, field_id: int, stored: int) -> WeatherStored:
    response.headers["Location"] = f"/api/fields/{field_id}/weather"
    return WeatherStored(stored=stored, field_id=field_id)


@router.post(
    "/weather",
    status_code=status.HTTP_201_CREATED,
    dependencies=[WriteAccess],
    responses=WEATHER_STORED,
)
def add_weather(
    session: SessionDep, response: Response, field_id: int, batch: WeatherBatch
) -> WeatherStored:
    """Store days of weather (a day already stored is replaced): all, or none if one is
    bad. ET0 as given, or by FAO-56 Penman-Monteith from the station's measurements."""
    field = fields.get(session=session, field_id=field_id)
    return _stored(
        response, field_id, weather.add_days(session=session, field=field, days=batch.days)
    )


@router.post(
    "/weather/csv",
    status_code=status.HTTP_201_CREATED,
    dependencies=[WriteAccess],
    responses=WEATHER_STORED,
)
async def upload_weather_csv(
    session: SessionDep,
    response: Response,
    settings: SettingsDep,
    field_id: int,
    file: Annotated[
        UploadFile,
        File(
            description="day,rain_mm,et0_mm or day,rain_mm,tmin_c,tmax_c,rh_mean,wind_m_s,"
            "solar_mj_m2"
        ),
    ],
) -> WeatherStored:
    """Store days of weather from a CSV: all rows, or none and every bad line named."""
    field = await run_in_threadpool(fields.get, session=session, field_id=field_id)
    data = await read_limited(file, settings)
    days = await run_in_threadpool(weather.parse_csv, data, file.filename or "upload")
    stored = await run_in_threadpool(weather.add_days, session=session, field=field, days=days)
    return _stored(response, field_id, stored)


@router.get("/weather", response_model=list[WeatherDayRead])
def list_weather(
    session: SessionDep,
    field_id: int,
    since: Annotated[Day | None, Query(description="from this day (ISO 8601)")] = None,
    until: Annotated[Day | None, Query(description="to this day (ISO 8601)")] = None,
) -> Any:
    """The field's weather, one row a day, oldest first."""
    fields.get(session=session, field_id=field_id)
    return weather.list_days(session=session, field_id=field_id, since=since, until=until)


@router.post(
    "/hand-water",
    status_code=status.HTTP_201_CREATED,
    dependencies=[WriteAccess],
    response_model=HandWaterRead,
)
def add_hand_water(session: SessionDep, field_id: int, data: HandWaterCreate) -> Any:
    """Record water given without the rover (a hose, a can): the balance counts it."""
    field = fields.get(session=session, field_id=field_id)
    return weather.add_hand_water(session=session, field=field, data=data)


@router.get("/hand-water", response_model=list[HandWaterRead])
def list_hand_water(session: SessionDep, field_id: int) -> Any:
    fields.get(session=session, field_id=field_id)
    return weather.list_hand_water(session=session, field_id=field_id)


@router.get("/balance", response_model=BalanceRead)
def read_balance(session: SessionDep, field_id: int) -> dict[str, Any]:
    """Every cell's water balance this morning: the drought index (depletion over the
    root zone's available water) with its uncertainty, and the drying factor each
    cell's readings taught it."""
    field = fields.get(session=session, field_id=field_id)
    return balance.read(session=session, field=field)


@router.post("/irrigation-day", dependencies=[WriteAccess], response_model=IrrigationDayRead)
async def plan_irrigation_day(
    session: SessionDep,
    settings: SettingsDep,
    cpu: CpuDep,
    rover: RoverPositionDep,
    field_id: int,
    data: IrrigationDayCreate,
) -> dict[str, Any]:
    """Today's irrigation, before the rover sets off: the crop cells the balance says
    will cross the stress threshold before the next irrigation day, watered cruise by
    cruise from where the rover stands, and the needy cells it cannot water today with
    why (no drivable way, or the working day ran out)."""
    field = await run_in_threadpool(fields.get, session=session, field_id=field_id)
    return await run_in_threadpool(
        balance.irrigation_day,
        session=session,
        field=field,
        data=data,
        max_work=settings.max_plan_work,
        rover=rover,
        run=cpu.run,
    )
