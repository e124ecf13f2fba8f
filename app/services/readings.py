"""Sensor readings: batch insert (JSON or CSV), queries, and the drought grid."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError
from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session, aliased

from app.db import utcnow
from app.errors import Conflict, InvalidInput
from app.models import Field, Reading
from app.schemas.reading import ReadingCreate
from app.services.fields import georef_of
from app.services.paging import Window, page

Selected = TypeVar("Selected")

CSV_COLUMNS = ("sensor_id", "measured_at", "lat", "lon", "value", "kind")
MAX_CSV_ROWS = 100_000


def drought_index(kind: str, value: float, field: Field) -> float:
    """``drought`` as it is; ``moisture`` (%) as ``clip((FC - theta) / (FC - WP), 0, 1)``."""
    if kind == "drought":
        return value
    fc, wp = field.field_capacity, field.wilting_point
    return float(min(max((fc - value) / (fc - wp), 0.0), 1.0))


def _cells_of(
    field: Field, points: Sequence[ReadingCreate] | Sequence[Reading]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """The cell each point lies in on ``field``, and whether it lies on the field at all."""
    lat = np.array([p.lat for p in points])
    lon = np.array([p.lon for p in points])
    rows, cols = georef_of(field).latlon_to_cell(lat, lon)
    inside = (rows >= 0) & (rows < field.rows) & (cols >= 0) & (cols < field.cols)
    return rows, cols, inside


def _rows_for(field: Field, items: Sequence[ReadingCreate], where: Sequence[str]) -> list[Reading]:
    rows, cols, inside = _cells_of(field, items)
    out = []
    problems = []
    for k, item in enumerate(items):
        if not inside[k]:
            problems.append(
                f"{where[k]}: point ({item.lat}, {item.lon}) is outside field {field.id} "
                f"({field.rows}x{field.cols} cells of {field.cell_size:g} m)"
            )
            continue
        if item.kind == "drought" and item.value > 1:
            problems.append(f"{where[k]}: a drought index must be in [0, 1], got {item.value}")
            continue
        out.append(
            Reading(
                field_id=field.id,
                sensor_id=item.sensor_id,
                measured_at=item.measured_at,
                lat=item.lat,
                lon=item.lon,
                row=int(rows[k]),
                col=int(cols[k]),
                kind=item.kind,
                value=item.value,
                drought=drought_index(item.kind, item.value, field),
            )
        )
    if problems:
        raise InvalidInput(listed(problems, "bad reading"))
    return out


def place_again(*, session: Session, field: Field) -> None:
    """Every reading of ``field`` placed on its cells from its latitude/longitude and its
    drought converted again, after the field's corner, scale or soil changed; a `Conflict`
    (and nothing changed) when one would fall outside the field."""
    stored = session.scalars(select(Reading).where(Reading.field_id == field.id)).all()
    if not stored:
        return
    rows, cols, inside = _cells_of(field, stored)
    outside = ~inside
    if outside.any():
        first = stored[int(np.argmax(outside))]
        raise Conflict(
            f"{int(outside.sum())} of the field's {len(stored)} readings would lie outside "
            f"it (the first: sensor {first.sensor_id!r} at {first.lat}, {first.lon}); "
            "nothing was changed"
        )
    for k, reading in enumerate(stored):
        reading.row, reading.col = int(rows[k]), int(cols[k])
        reading.drought = drought_index(reading.kind, reading.value, field)


def add_batch(*, session: Session, field: Field, items: Sequence[ReadingCreate]) -> int:
    """Store all readings or none; the error names every bad one (`listed`)."""
    rows = _rows_for(field, items, [f"readings[{k}]" for k in range(len(items))])
    session.add_all(rows)
    session.flush()
    return len(rows)


def decode_csv(data: bytes, filename: str) -> tuple[list[ReadingCreate], list[str]]:
    """`parse_csv` of an uploaded file's bytes (UTF-8, with or without a BOM). Pure CPU
    work: the server runs it in a worker process (`app.work.CpuPool`)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"file {filename!r} is not UTF-8 text (byte {exc.start})") from None
    return parse_csv(text)


#: At most this many bad lines are listed in one error (and how many more there are).
MAX_LISTED = 20


def parse_csv(text: str) -> tuple[list[ReadingCreate], list[str]]:
    """Readings from CSV with a header naming at least ``CSV_COLUMNS`` (kind optional).

    At most ``MAX_CSV_ROWS`` rows, as in a JSON batch. Every bad line is reported (the
    first `MAX_LISTED`, and how many more), so a file is mended in one go."""
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    missing = [c for c in CSV_COLUMNS if c not in header and c != "kind"]
    if missing:
        raise InvalidInput(f"line 1: the CSV header lacks {', '.join(missing)}")
    reader.fieldnames = header
    items: list[ReadingCreate] = []
    where: list[str] = []
    problems: list[str] = []
    for row in _rows(reader):
        line = reader.line_num
        if len(items) + len(problems) == MAX_CSV_ROWS:
            raise InvalidInput(
                f"line {line}: the CSV has more than {MAX_CSV_ROWS} readings; split the file"
            )
        if None in row or any(row.get(c) is None for c in header):
            problems.append(f"line {line}: expected {len(header)} columns")
            continue
        try:
            items.append(
                ReadingCreate.model_validate_strings(
                    {c: row[c].strip() for c in CSV_COLUMNS if c in row and row[c].strip() != ""}
                )
            )
        except ValidationError as exc:
            problems.append(f"line {line}: " + "; ".join(_plain(e) for e in exc.errors()))
            continue
        where.append(f"line {line}")
    if problems:
        raise InvalidInput(listed(problems, "bad line"))
    if not items:
        raise InvalidInput("the CSV has no readings below its header")
    return items, where


def listed(problems: Sequence[str], what: str) -> str:
    """``problems`` as one message: how many, the first `MAX_LISTED`, and how many more."""
    n = len(problems)
    head = f"{n} {what}{'s' if n > 1 else ''}, nothing was stored: " if n > 1 else ""
    more = f"; and {n - MAX_LISTED} more" if n > MAX_LISTED else ""
    return head + "; ".join(problems[:MAX_LISTED]) + more


#: pydantic's error types in an operator's words (the column is named before them).
_PLAIN = {
    "datetime_from_date_parsing": "is not a date and time (write it like 2026-06-01T08:00:00Z)",
    "datetime_parsing": "is not a date and time (write it like 2026-06-01T08:00:00Z)",
    "datetime_type": "is not a date and time (write it like 2026-06-01T08:00:00Z)",
    "timezone_aware": "needs its time zone (end it with Z for UTC, or like +02:00)",
    "float_parsing": "is not a number",
    "float_type": "is not a number",
    "finite_number": "is not a finite number",
    "missing": "is empty",
    "string_too_long": "is too long",
    "string_too_short": "is empty",
}


def _plain(error: Any) -> str:
    column = str(error["loc"][0]) if error["loc"] else "the line"
    given = f" ({error['input']!r})" if isinstance(error.get("input"), str) else ""
    words = _PLAIN.get(error["type"])
    if error["type"] == "value_error":  # our own validators' words, without pydantic's prefix
        return f"{column}{given}: {error['ctx']['error']}"
    if words is None:  # ranges and choices: pydantic's own words say them plainly enough
        msg = error["msg"]
        return f"{column}{given}: {msg[:1].lower()}{msg[1:]}"
    return f"{column}{given} {words}"


def _rows(reader: csv.DictReader[str]) -> Iterator[dict[str, str]]:
    """The reader's rows; its errors (a field over the csv module's limit, a NUL byte)
    as bad input on their line."""
    while True:
        try:
            yield next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise InvalidInput(f"line {reader.line_num + 1}: {exc}") from None


def add_parsed(
    *, session: Session, field: Field, items: Sequence[ReadingCreate], where: Sequence[str]
) -> int:
    """Store parsed readings, all or none; ``where`` names each for the error."""
    rows = _rows_for(field, items, where)
    session.add_all(rows)
    session.flush()
    return len(rows)


@dataclass(frozen=True)
class ReadingFilter:
    """Which readings: a time span, a sensor, a kind, and their source (a hand-held or
    fixed ``probe``, or the ``rover``'s sensor during a cruise)."""

    since: datetime | None = None
    until: datetime | None = None
    sensor_id: str | None = None
    kind: str | None = None
    source: str | None = None

    def apply(self, stmt: Select[Selected]) -> Select[Selected]:
        return self.apply_to(Reading, stmt)

    def apply_to(self, table: Any, stmt: Select[Selected]) -> Select[Selected]:
        """The filters on ``table``: `Reading` or an alias of it (a correlated query)."""
        if self.since is not None:
            stmt = stmt.where(table.measured_at >= self.since)
        if self.until is not None:
            stmt = stmt.where(table.measured_at <= self.until)
        if self.sensor_id is not None:
            stmt = stmt.where(table.sensor_id == self.sensor_id)
        if self.kind is not None:
            stmt = stmt.where(table.kind == self.kind)
        if self.source == "probe":
            stmt = stmt.where(table.cruise_id.is_(None))
        elif self.source == "rover":
            stmt = stmt.where(table.cruise_id.is_not(None))
        return stmt


def query(
    *, session: Session, field_id: int, where: ReadingFilter, window: Window
) -> tuple[Sequence[Reading], int]:
    """Readings newest first."""
    stmt = where.apply(select(Reading).where(Reading.field_id == field_id))
    return page(session, stmt.order_by(Reading.measured_at.desc(), Reading.id.desc()), window)


def latest_per_sensor(
    *, session: Session, field_id: int, where: ReadingFilter, window: Window
) -> tuple[Sequence[Reading], int]:
    """Each sensor's newest reading (of those ``where`` admits), by sensor id.

    One index seek a sensor (``ix_reading_field_sensor_time``) over the page's sensors,
    not a ranking of every reading of the field: with 32,000 readings of 160 sensors that
    took 70-100 ms a request, half the server's time under 50 dashboards."""
    admitted = where.apply(select(Reading.sensor_id).where(Reading.field_id == field_id))
    total = session.scalar(select(func.count()).select_from(admitted.distinct().subquery()))
    sensors = (
        admitted.distinct()
        .order_by(Reading.sensor_id)
        .offset(window.offset)
        .limit(window.limit)
        .subquery()
    )
    other = aliased(Reading)
    newest = (
        where.apply_to(
            other,
            select(other.id).where(
                other.field_id == field_id, other.sensor_id == sensors.c.sensor_id
            ),
        )
        .order_by(other.measured_at.desc(), other.id.desc())
        .limit(1)
        .correlate(sensors)
        .scalar_subquery()
    )
    stmt = select(Reading).where(Reading.id.in_(select(newest).select_from(sensors)))
    rows = session.scalars(stmt.order_by(Reading.sensor_id, Reading.id)).all()
    return rows, int(total or 0)


def latest_grids(
    *, session: Session, field: Field, now: datetime | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The latest drought index of every cell and its age in days at ``now`` (default:
    the present); NaN where no reading."""
    newest = (
        select(Reading.row, Reading.col, func.max(Reading.measured_at).label("at"))
        .where(Reading.field_id == field.id)
        .group_by(Reading.row, Reading.col)
        .subquery()
    )
    stmt = (
        select(Reading.row, Reading.col, Reading.drought, Reading.measured_at, Reading.id)
        .join(
            newest,
            (Reading.row == newest.c.row)
            & (Reading.col == newest.c.col)
            & (Reading.measured_at == newest.c.at),
        )
        .where(Reading.field_id == field.id)
        .order_by(Reading.id)
    )
    grid = np.full((field.rows, field.cols), math.nan)
    age = np.full((field.rows, field.cols), math.nan)
    now = now or utcnow()
    for r, c, d, at, _ in session.execute(stmt):
        grid[r, c] = d
        # A reading stamped ahead of the server's clock is taken as fresh, never negative.
        age[r, c] = max((now - at).total_seconds() / 86400.0, 0.0)
    return grid, age


def count(*, session: Session, field_id: int) -> int:
    return int(
        session.scalar(select(func.count(Reading.id)).where(Reading.field_id == field_id)) or 0
    )
