"""Fields: create from a map or a JSON body, list, read, correct, delete."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db import get_or_404
from app.errors import Conflict, InvalidInput
from app.limits import LIMITS
from app.models import Field
from app.schemas.field import FieldBase, FieldCreate, taw_of
from app.services import geojson
from app.services.paging import Window, page
from planner import (
    TERRAIN_NAMES,
    Cell,
    FieldGrid,
    GeoReference,
    MapFormatError,
    load_map,
    parse_text,
    require_reachable,
)

MAX_SIDE = LIMITS.side


def _check_size(grid: FieldGrid) -> None:
    rows, cols = grid.shape
    if rows > MAX_SIDE or cols > MAX_SIDE:
        raise InvalidInput(f"the map is {rows}x{cols} cells; at most {MAX_SIDE}x{MAX_SIDE}")
    if not grid.traversable.any():
        raise InvalidInput("the map has no cell a rover can drive on")


def _store(session: Session, meta: FieldBase, grid: FieldGrid) -> Field:
    """``meta`` without a latitude or longitude of its own (not in ``model_fields_set``)
    sits at the demo location, and the field says so (``located``)."""
    _check_size(grid)
    located = {"lat", "lon"} <= meta.model_fields_set
    rows, cols = grid.shape
    # The map's own start and target stay in its text, as S and T (ground underneath).
    marks = {cell: mark for cell, mark in ((grid.start, "S"), (grid.target, "T")) if cell}
    terrain = grid.to_text(marks)
    field = Field(
        rows=rows,
        cols=cols,
        terrain=terrain,
        located=located,
        **meta.model_dump(exclude={"grid"}),
    )
    session.add(field)
    session.flush()
    return field


def create(*, session: Session, data: FieldCreate) -> Field:
    """A field from a JSON body with text rows."""
    try:
        grid = parse_text("\n".join(data.grid), cell_size=data.cell_size)
    except MapFormatError as exc:
        raise InvalidInput(f"grid: {exc}") from None
    return _store(session, data, grid)


def parse_upload(
    meta: FieldBase, filename: str, content: bytes, shape: tuple[int, int] | None
) -> tuple[FieldBase, FieldGrid]:
    """The grid of an uploaded map (text, image, JSON grid or GeoJSON FeatureCollection)
    and its metadata (a GeoJSON brings its own corner). Pure CPU work, no database: the
    server runs it in a worker process (`app.work.CpuPool`)."""
    if not content:
        raise InvalidInput(f"file {filename!r} is empty")
    head = content.lstrip()[:200]
    if head.startswith(b"{") and b"FeatureCollection" in content[:4096]:
        terrain, north, west = geojson.rasterise(content.decode("utf-8", "replace"), meta.cell_size)
        meta = meta.model_copy(update={"lat": north, "lon": west, "rotation": 0.0})
        grid = FieldGrid(terrain, meta.cell_size)
    else:
        try:
            grid = load_map(content, shape=shape, cell_size=meta.cell_size)
        except MapFormatError as exc:
            raise InvalidInput(f"file {filename!r}: {exc}") from None
    _check_size(grid)
    return meta, grid


def store(*, session: Session, meta: FieldBase, grid: FieldGrid) -> Field:
    """A new field from a parsed map (see `parse_upload`)."""
    return _store(session, meta, grid)


def create_from_upload(
    *,
    session: Session,
    meta: FieldBase,
    filename: str,
    content: bytes,
    shape: tuple[int, int] | None = None,
) -> Field:
    """A field from an uploaded map, parsed here (see `parse_upload`)."""
    meta, grid = parse_upload(meta, filename, content, shape)
    return _store(session, meta, grid)


def get(*, session: Session, field_id: int) -> Field:
    return get_or_404(session, Field, field_id, "field")


def list_page(*, session: Session, window: Window) -> tuple[Sequence[Field], int]:
    return page(session, select(Field).order_by(Field.id), window)


def count(*, session: Session) -> int:
    return int(session.scalar(select(func.count(Field.id))) or 0)


#: What plans depend on: editing any of these counts a field's revision up.
REVISING = frozenset(
    {
        "cell_size",
        "lat",
        "lon",
        "rotation",
        "field_capacity",
        "wilting_point",
        "taw_mm",
        "root_depth_m",
        "crop_kc",
        "stress_p",
        "irrigation_efficiency",
    }
)


def update(*, session: Session, field_id: int, changes: dict[str, Any]) -> Field:
    """Correct a field; ``changes`` maps `FieldUpdate`'s names to new values.

    The map's cells stay, so its cruises (cells driven and watered) stay as they are.
    A new cell size, corner or rotation places every reading again from its latitude and
    longitude (the sensors did not move; the field's cells did), and new soil values
    convert moisture readings again: refused, with nothing changed, when a reading would
    fall outside the field. Any of these count the field's revision up, so plans made
    before can be told from plans made after (`app.services.plans`).
    """
    field = get(session=session, field_id=field_id)
    soil = {k: changes.get(k, getattr(field, k)) for k in ("field_capacity", "wilting_point")}
    if soil["wilting_point"] >= soil["field_capacity"]:
        raise InvalidInput(
            f"wilting_point ({soil['wilting_point']}) must be below field_capacity "
            f"({soil['field_capacity']})"
        )
    changes = dict(changes)
    if "taw_mm" in changes and "root_depth_m" not in changes:
        changes["root_depth_m"] = None  # given as such now
    depth = changes.get("root_depth_m", field.root_depth_m)
    if depth is not None:
        changes["taw_mm"] = taw_of(soil["field_capacity"], soil["wilting_point"], depth)
    revised = any(k in REVISING and changes[k] != getattr(field, k) for k in changes)
    for key, value in changes.items():
        setattr(field, key, value)
    if "lat" in changes or "lon" in changes:
        field.located = True  # a corner given now is a corner given
    if revised:
        # Imported here: the readings service places points with this module's georef_of.
        from app.services import readings

        readings.place_again(session=session, field=field)
        field.revision += 1
    return field


def delete(*, session: Session, field_id: int, confirm: bool) -> None:
    """Delete a field with its readings, plans, jobs and cruises; needs ``confirm``."""
    field = get(session=session, field_id=field_id)
    if not confirm:
        raise Conflict(
            f"deleting field {field_id} ({field.name!r}) removes its readings, plans and "
            "cruise history: repeat with ?confirm=true"
        )
    session.delete(field)


def grid_of(field: Field) -> FieldGrid:
    return parse_text(field.terrain, cell_size=field.cell_size, name=field.name)


def route_ends(
    field: Field, grid: FieldGrid, start: Cell | None, target: Cell | None
) -> tuple[Cell, Cell]:
    """A route's start and target as asked, else the field's S and T; checked: inside,
    drivable, apart, and connected (a 422 now, not a failed job later)."""
    ends = []
    for name, asked, marked, mark in (
        ("start", start, grid.start, "S"),
        ("target", target, grid.target, "T"),
    ):
        cell = asked if asked is not None else marked
        if cell is None:
            raise InvalidInput(
                f"{name}: none given, and field {field.id}'s map marks no {mark}: "
                f"give the {name} cell, or mark {mark} on the map"
            )
        ends.append(grid.check_cell(cell, name))
    first, last = ends
    if first == last:
        raise InvalidInput(f"start and target are the same cell {first}")
    require_reachable(grid, first, last)
    return first, last


def georef_of(field: Field) -> GeoReference:
    return GeoReference(field.lat, field.lon, field.cell_size, field.rotation)


def locator_of(field: Field) -> dict[str, float]:
    """The field's `planner.Locator` (about its centre), as the field's detail carries it."""
    return _locator(georef_of(field), field.rows, field.cols)


@functools.lru_cache(maxsize=256)
def _locator(georef: GeoReference, rows: int, cols: int) -> dict[str, float]:
    # Kept: a geo-reference builds its projection (pyproj) anew, ~15 ms a field's read.
    return dataclasses.asdict(georef.locator(rows / 2, cols / 2))


def counts(grid: FieldGrid) -> dict[str, int]:
    """Cells of each terrain class."""
    totals = np.bincount(grid.terrain.ravel(), minlength=len(TERRAIN_NAMES))
    return {name: int(n) for name, n in zip(TERRAIN_NAMES, totals, strict=True)}


def rover_cell(grid: FieldGrid, georef: GeoReference, lat: float, lon: float) -> tuple[int, int]:
    """The drivable cell the rover at ``lat, lon`` stands on (a 409 when it stands off
    the field's drivable ground): where a campaign's cruise or a transit sets off."""
    row, col = georef.latlon_to_grid(np.array([lat]), np.array([lon]))
    here = (int(np.floor(row[0])), int(np.floor(col[0])))
    inside = 0 <= here[0] < grid.shape[0] and 0 <= here[1] < grid.shape[1]
    if not inside or not grid.traversable[here]:
        raise Conflict(
            f"the rover stands on cell {here}, not on the field's drivable ground: drive it "
            "onto the field first"
        )
    return here
