from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Query, Request, Response, UploadFile, status
from fastapi.concurrency import run_in_threadpool

from app.api.contract import PNG, errors, location
from app.api.paging import WindowDep, page_body
from app.api.uploads import read_limited
from app.deps import CpuDep, SessionDep, SettingsDep, WriteAccess
from app.errors import InvalidInput
from app.limits import LIMITS
from app.models import Field
from app.schemas.common import Page
from app.schemas.field import FieldBase, FieldCreate, FieldDetail, FieldRead, FieldUpdate
from app.services import fields, render

router = APIRouter(prefix="/fields", tags=["fields"])


def _detail(field: Field) -> FieldDetail:
    grid = fields.grid_of(field)  # parsed once: its counts and the S and T it marks
    return FieldDetail.model_validate(
        {
            **FieldRead.model_validate(field).model_dump(),
            "grid": field.terrain.split("\n"),
            "start": grid.start,
            "target": grid.target,
            "counts": fields.counts(grid),
            "locator": fields.locator_of(field),
        }
    )


CREATED: dict[int | str, dict[str, Any]] = {
    status.HTTP_201_CREATED: {
        "description": "The field, created",
        "headers": location("the new field's address"),
    }
}


def _created(response: Response, field: Field) -> FieldDetail:
    response.headers["Location"] = f"/api/fields/{field.id}"
    return _detail(field)


@router.get("", response_model=Page[FieldRead])
def list_fields(request: Request, session: SessionDep, win: WindowDep) -> dict[str, Any]:
    """Fields by id."""
    items, total = fields.list_page(session=session, window=win)
    return page_body(request, items, total, win)


@router.post("", status_code=status.HTTP_201_CREATED, dependencies=[WriteAccess], responses=CREATED)
def create_field(session: SessionDep, response: Response, data: FieldCreate) -> FieldDetail:
    """Create a field from a JSON body whose ``grid`` holds the map's text rows."""
    return _created(response, fields.create(session=session, data=data))


@router.post(
    "/upload", status_code=status.HTTP_201_CREATED, dependencies=[WriteAccess], responses=CREATED
)
async def upload_field(
    session: SessionDep,
    response: Response,
    settings: SettingsDep,
    cpu: CpuDep,
    file: Annotated[UploadFile, File(description="text map, PNG/JPEG, JSON grid or GeoJSON")],
    name: Annotated[str, Form(min_length=1, max_length=200)],
    cell_size: Annotated[float, Form(gt=0, le=1000)] = 1.0,
    lat: Annotated[
        float | None, Form(gt=-90, lt=90, description="default: the demo location")
    ] = None,
    lon: Annotated[float | None, Form(ge=-180, le=180)] = None,
    rotation: Annotated[float, Form(ge=-360, le=360)] = 0.0,
    field_capacity: Annotated[float, Form(gt=0, le=100)] = 35.0,
    wilting_point: Annotated[float, Form(gt=0, le=100)] = 12.0,
    dry_rate_per_day: Annotated[float, Form(ge=0, le=1)] = 0.05,
    rows: Annotated[int | None, Form(ge=1, le=LIMITS.side)] = None,
    cols: Annotated[int | None, Form(ge=1, le=LIMITS.side)] = None,
) -> FieldDetail:
    """Upload a map file; images are scaled to ``rows`` x ``cols`` cells when given."""
    content = await read_limited(file, settings)
    if (rows is None) != (cols is None):
        raise InvalidInput("give both rows and cols to scale an image, or neither")
    if (lat is None) != (lon is None):
        raise InvalidInput("give both lat and lon of the north-west corner, or neither")
    try:
        corner = {"lat": lat, "lon": lon} if lat is not None and lon is not None else {}
        meta = FieldBase(
            name=name,
            cell_size=cell_size,
            **corner,
            rotation=rotation,
            field_capacity=field_capacity,
            wilting_point=wilting_point,
            dry_rate_per_day=dry_rate_per_day,
        )
    except ValueError as exc:
        raise InvalidInput(str(exc).splitlines()[-1]) from None
    shape = (rows, cols) if rows is not None and cols is not None else None
    # Decoding in a worker process, storing in a thread: see `upload_readings_csv`.
    meta, grid = await run_in_threadpool(
        cpu.run, fields.parse_upload, meta, file.filename or "upload", content, shape
    )
    field = await run_in_threadpool(fields.store, session=session, meta=meta, grid=grid)
    return await run_in_threadpool(_created, response, field)


# ``:int``: "/fields/upload" must never be read as field "upload" (a PATCH there is a 405).
@router.get("/{field_id:int}")
def read_field(session: SessionDep, field_id: int) -> FieldDetail:
    return _detail(fields.get(session=session, field_id=field_id))


@router.patch("/{field_id:int}", dependencies=[WriteAccess], responses=errors(409))
def update_field(session: SessionDep, field_id: int, data: FieldUpdate) -> FieldDetail:
    """Correct the field: name, drying rate, cell size, corner, rotation, soil values.

    The map and its cruises stay; readings are placed again from where they were taken
    (a 409, with nothing changed, when one would fall outside); a change to what plans
    depend on counts ``revision`` up, and plans made before are marked so.
    """
    changes = data.model_dump(exclude_none=True)
    return _detail(fields.update(session=session, field_id=field_id, changes=changes))


@router.delete(
    "/{field_id:int}",
    status_code=status.HTTP_204_NO_CONTENT,
    dependencies=[WriteAccess],
    responses=errors(409),
)
def delete_field(
    session: SessionDep, field_id: int, confirm: Annotated[bool, Query()] = False
) -> Response:
    """Delete the field and its history; refused (409) without ``?confirm=true``."""
    fields.delete(session=session, field_id=field_id, confirm=confirm)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get(
    "/{field_id:int}/map.png",
    response_class=Response,
    responses=PNG,
)
def field_png(session: SessionDep, field_id: int) -> Response:
    field = fields.get(session=session, field_id=field_id)
    return Response(render.terrain_png(fields.grid_of(field).terrain), media_type="image/png")
