"""A field's weather a day (reference ET and rain) and the water given by hand.

Reference ET is the station's own where it sends one; from its measurements it is
FAO-56 Penman-Monteith for a grass reference, daily (`refet`, the ASCE standardized
form of the same equation), at the field's latitude and sea level (an elevation of a
few hundred metres changes ET0 by about 1 %). Actual vapour pressure from the mean
relative humidity is FAO-56 eq. 19.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from datetime import date, timedelta

import numpy as np
import refet
from pydantic import ValidationError
from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from app.errors import InvalidInput
from app.models import Field, HandWater, WeatherDay
from app.schemas.balance import HandWaterCreate, WeatherDayCreate
from app.services.fields import grid_of
from app.services.readings import listed

CSV_COLUMNS = ("day", "rain_mm", "et0_mm", "tmin_c", "tmax_c", "rh_mean", "wind_m_s", "solar_mj_m2")


def _saturation_kpa(t_c: float) -> float:
    """FAO-56 eq. 11."""
    return 0.6108 * math.exp(17.27 * t_c / (t_c + 237.3))


def penman_monteith(day: WeatherDayCreate, lat: float) -> float:
    """FAO-56 Penman-Monteith ET0 (mm/day) from the day's measurements."""
    assert day.tmin_c is not None and day.tmax_c is not None and day.rh_mean is not None
    es = (_saturation_kpa(day.tmin_c) + _saturation_kpa(day.tmax_c)) / 2
    ea = day.rh_mean / 100.0 * es
    et0 = refet.Daily(
        tmin=day.tmin_c,
        tmax=day.tmax_c,
        ea=ea,
        rs=day.solar_mj_m2,
        uz=day.wind_m_s,
        zw=2.0,
        elev=0.0,
        lat=math.radians(lat),
        doy=day.day.timetuple().tm_yday,
        method="asce",
    ).eto()
    return max(float(np.asarray(et0).ravel()[0]), 0.0)


def add_days(*, session: Session, field: Field, days: Sequence[WeatherDayCreate]) -> int:
    """Store each day (a day already stored is replaced): all, or none if one is bad."""
    seen: dict[date, WeatherDayCreate] = {}
    for d in days:
        seen[d.day] = d  # the last of a day sent twice wins, as a later upload would
    rows = []
    for d in seen.values():
        computed = d.et0_mm is None
        et0 = penman_monteith(d, field.lat) if computed else float(d.et0_mm or 0.0)
        rows.append(
            WeatherDay(
                field_id=field.id,
                day=d.day,
                et0_mm=round(et0, 4),
                rain_mm=d.rain_mm,
                et0_source="penman-monteith" if computed else "given",
                tmin_c=d.tmin_c,
                tmax_c=d.tmax_c,
                rh_mean=d.rh_mean,
                wind_m_s=d.wind_m_s,
                solar_mj_m2=d.solar_mj_m2,
            )
        )
    session.execute(
        delete(WeatherDay).where(WeatherDay.field_id == field.id, WeatherDay.day.in_(list(seen)))
    )
    session.add_all(rows)
    session.flush()
    return len(rows)


def parse_csv(data: bytes, filename: str) -> list[WeatherDayCreate]:
    """Days from a CSV with a header naming some of `CSV_COLUMNS` (``day`` required);
    every bad line is named at once."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidInput(f"file {filename!r} is not UTF-8 text") from None
    reader = csv.DictReader(io.StringIO(text))
    header = reader.fieldnames or []
    unknown = [h for h in header if h not in CSV_COLUMNS]
    if "day" not in header or unknown:
        raise InvalidInput(
            f"file {filename!r}: the header must name day and any of "
            f"{', '.join(CSV_COLUMNS[1:])}"
            + (f"; unknown: {', '.join(unknown)}" if unknown else "")
        )
    days, problems = [], []
    for line, row in enumerate(reader, start=2):
        values = {k: v for k, v in row.items() if k and v not in (None, "")}
        try:
            days.append(WeatherDayCreate.model_validate(values, strict=False))
        except ValidationError as exc:
            detail = "; ".join(
                f"{'.'.join(str(p) for p in e['loc']) or 'row'}: {e['msg']}" for e in exc.errors()
            )
            problems.append(f"line {line}: {detail}")
    if problems:
        raise InvalidInput(listed(problems, "bad line"))
    if not days:
        raise InvalidInput(f"file {filename!r} has a header and no days")
    return days


def list_days(
    *, session: Session, field_id: int, since: date | None = None, until: date | None = None
) -> list[WeatherDay]:
    stmt = select(WeatherDay).where(WeatherDay.field_id == field_id)
    if since is not None:
        stmt = stmt.where(WeatherDay.day >= since)
    if until is not None:
        stmt = stmt.where(WeatherDay.day <= until)
    return list(session.scalars(stmt.order_by(WeatherDay.day)))


def add_hand_water(*, session: Session, field: Field, data: HandWaterCreate) -> HandWater:
    """Water given by hand, on cells of the field's drivable ground."""
    bad = [
        f"({r}, {c})" for r, c in data.cells if not (0 <= r < field.rows and 0 <= c < field.cols)
    ]
    if bad:
        raise InvalidInput(
            f"cells outside field {field.id} ({field.rows}x{field.cols}): {', '.join(bad[:10])}"
            + (f" and {len(bad) - 10} more" if len(bad) > 10 else "")
        )
    row = HandWater(
        field_id=field.id,
        given_at=data.given_at,
        litres_per_cell=data.litres_per_cell,
        cells=[[int(r), int(c)] for r, c in data.cells],
        note=data.note,
    )
    session.add(row)
    session.flush()
    return row


def list_hand_water(*, session: Session, field_id: int) -> list[HandWater]:
    stmt = select(HandWater).where(HandWater.field_id == field_id)
    return list(session.scalars(stmt.order_by(HandWater.given_at, HandWater.id)))


def fallback_et0(field: Field) -> float:
    """The reference ET that gives the field's ``dry_rate_per_day`` of drought a day."""
    return field.dry_rate_per_day * field.taw_mm / max(field.crop_kc, 1e-6)


def farmer_litres(*, session: Session, field: Field, first: date, last: date) -> float:
    """What the farmer's schedule without FieldAnt gives from ``first`` to ``last``: every
    crop cell the field's crop water use less the day's rain (FAO-56's ET replacement,
    ``kc ET0 - rain`` mm a day, none below zero), through the irrigation's efficiency;
    the station's weather where stored, the field's drying rate elsewhere."""
    if last < first:
        return 0.0
    days = {d.day: d for d in list_days(session=session, field_id=field.id)}
    crop_m2 = int(grid_of(field).crop.sum()) * field.cell_size**2
    mm = 0.0
    day = first
    while day <= last:
        w = days.get(day)
        et0 = w.et0_mm if w is not None else fallback_et0(field)
        mm += max(field.crop_kc * et0 - (w.rain_mm if w is not None else 0.0), 0.0)
        day += timedelta(days=1)
    return mm * crop_m2 / field.irrigation_efficiency
