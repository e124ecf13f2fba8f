from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, File, Query, Request, Response, UploadFile, status
from fastapi.concurrency import run_in_threadpool

from app.api.contract import PNG, location
from app.api.paging import WindowDep, page_body
from app.api.uploads import read_limited
from app.deps import CpuDep, SessionDep, SettingsDep, WriteAccess
from app.schemas.common import Instant, Page
from app.schemas.reading import (
    DroughtGrid,
    Kind,
    ReadingBatch,
    ReadingRead,
    ReadingsStored,
    Source,
)
from app.services import fields, history, readings, render
from app.services.readings import ReadingFilter

router = APIRouter(prefix="/fields/{field_id}", tags=["readings"])


STORED: dict[int | str, dict[str, Any]] = {
    201: {"description": "Stored", "headers": location("the field's readings, newest first")}
}


def _stored(response: Response, field_id: int, stored: int) -> ReadingsStored:
    response.headers["Location"] = f"/api/fields/{field_id}/readings"
    return ReadingsStored(stored=stored, field_id=field_id)


@router.post(
    "/readings", status_code=status.HTTP_201_CREATED, dependencies=[WriteAccess], responses=STORED
)
def add_readings(
    session: SessionDep, response: Response, field_id: int, batch: ReadingBatch
) -> ReadingsStored:
    """Store a batch of readings: all of them, or none if one is bad."""
    field = fields.get(session=session, field_id=field_id)
    stored = readings.add_batch(session=session, field=field, items=batch.readings)
    return _stored(response, field_id, stored)


@router.post(
    "/readings/csv",
    status_code=status.HTTP_201_CREATED,
    dependencies=[WriteAccess],
    responses=STORED,
)
async def upload_readings_csv(
    session: SessionDep,
    response: Response,
    settings: SettingsDep,
    cpu: CpuDep,
    field_id: int,
    file: Annotated[UploadFile, File(description="sensor_id,measured_at,lat,lon,value,kind")],
) -> ReadingsStored:
    """Store readings from a CSV file: all rows, or none and the broken line's number."""
    field = await run_in_threadpool(fields.get, session=session, field_id=field_id)
    data = await read_limited(file, settings)
    # Parsing in a worker process, storing in a thread: the event loop (and the rover
    # link's thread) never wait on either.
    items, where = await run_in_threadpool(
        cpu.run, readings.decode_csv, data, file.filename or "upload"
    )
    stored = await run_in_threadpool(
        readings.add_parsed, session=session, field=field, items=items, where=where
    )
    return _stored(response, field_id, stored)


async def reading_filter(
    since: Annotated[Instant | None, Query(description="measured at or after (ISO 8601)")] = None,
    until: Annotated[Instant | None, Query(description="measured at or before")] = None,
    sensor_id: Annotated[str | None, Query(max_length=100)] = None,
    kind: Kind | None = None,
    source: Annotated[
        Source | None, Query(description="probe: uploaded readings; rover: cruise readings")
    ] = None,
) -> ReadingFilter:
    return ReadingFilter(since=since, until=until, sensor_id=sensor_id, kind=kind, source=source)


FilterDep = Annotated[ReadingFilter, Depends(reading_filter)]


@router.get("/readings", response_model=Page[ReadingRead])
def list_readings(
    request: Request, session: SessionDep, field_id: int, where: FilterDep, win: WindowDep
) -> dict[str, Any]:
    """Readings newest first, filtered by time, sensor, kind and source."""
    fields.get(session=session, field_id=field_id)
    items, total = readings.query(session=session, field_id=field_id, where=where, window=win)
    return page_body(request, items, total, win)


@router.get("/readings/latest", response_model=Page[ReadingRead])
def latest_readings(
    request: Request, session: SessionDep, field_id: int, where: FilterDep, win: WindowDep
) -> dict[str, Any]:
    """Each sensor's newest reading (among those the filters admit), by sensor id."""
    fields.get(session=session, field_id=field_id)
    items, total = readings.latest_per_sensor(
        session=session, field_id=field_id, where=where, window=win
    )
    return page_body(request, items, total, win)


@router.get("/drought")
def drought(session: SessionDep, field_id: int) -> DroughtGrid:
    """The current drought index of every cell (docs/specification.md section 2)."""
    field = fields.get(session=session, field_id=field_id)
    return history.drought_report(session=session, field=field)


@router.get("/drought.png", response_class=Response, responses=PNG)
def drought_png(session: SessionDep, field_id: int) -> Response:
    field = fields.get(session=session, field_id=field_id)
    d, grid = history.drought_map(session=session, field=field)
    return Response(render.drought_png(d, grid.traversable), media_type="image/png")
