"""A field's water balance, replayed from what is stored, and the irrigation day it leads to.

The balance (`planner.balance`) is not stored: it is replayed day by day from the
field's first reading, cruise, weather day or hand watering (at most `MAX_DAYS` back)
to this morning, so an edit of the soil, a late reading or a deleted cruise is simply
part of the next replay. A day, in this order (what a farm's day does): that day's
readings observed (a cell's mean reading of the day; fixed probes sample the field,
the rover's readings do not: it drove where the plan sent it), the water given (each
cruise's litres per watered cell, water given by hand), then the day's crop water use
and rain from its weather, or the field's ``dry_rate_per_day`` where no weather was
sent. Today counts its readings and water so far; its water use is still to come.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, date, datetime, timedelta
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.errors import Conflict, InvalidInput
from app.models import Cruise, Field, Reading
from app.schemas.balance import IrrigationDayCreate
from app.services import weather
from app.services.fields import georef_of, grid_of, rover_cell
from app.services.water import cell_litres
from planner import (
    ColonyParams,
    FieldGrid,
    FieldState,
    PlannerError,
    PlanParams,
    reachable_from,
)
from planner.balance import Balance, SoilWater, irrigate, observe, start_balance, step_day
from planner.day import (
    DayParams,
    IrrigationDay,
    day_need,
    need_params,
    need_state,
    next_end,
    plan_day,
)
from planner.vehicle import Vehicle

#: days replayed at most: a balance older than a season has forgotten its start anyway
MAX_DAYS = 400


@dataclass(frozen=True)
class FieldBalance:
    """The balance this morning, the days replayed and the ET0 a day ahead."""

    balance: Balance
    soil: SoilWater
    as_of: date
    since: date | None
    et0_mm: float


def soil_of(field: Field) -> SoilWater:
    return SoilWater(
        taw_mm=field.taw_mm,
        p=field.stress_p,
        kc=field.crop_kc,
        efficiency=field.irrigation_efficiency,
    )


def _day_of(moment: datetime) -> date:
    return moment.astimezone(UTC).date()


def replay(*, session: Session, field: Field, today: date | None = None) -> FieldBalance:
    """The field's balance this morning (see the module docstring)."""
    grid, soil = grid_of(field), soil_of(field)
    today = today or datetime.now(UTC).date()
    area = field.cell_size**2
    readings = session.execute(
        select(Reading.measured_at, Reading.row, Reading.col, Reading.drought, Reading.cruise_id)
        .where(Reading.field_id == field.id)
        .order_by(Reading.measured_at)
    ).all()
    cruises = list(
        session.scalars(
            select(Cruise).where(Cruise.field_id == field.id).order_by(Cruise.ended_at, Cruise.id)
        )
    )
    by_hand = weather.list_hand_water(session=session, field_id=field.id)
    days = {d.day: d for d in weather.list_days(session=session, field_id=field.id)}
    firsts = [_day_of(r[0]) for r in readings[:1]] + [_day_of(c.ended_at) for c in cruises[:1]]
    firsts += [_day_of(h.given_at) for h in by_hand[:1]] + sorted(days)[:1]
    since = max(min(firsts), today - timedelta(days=MAX_DAYS)) if firsts else None
    b = start_balance(grid, soil)
    water = _water_by_day(grid, cruises, by_hand, area)
    observed = _readings_by_day(grid, readings)
    et0_seen: list[float] = []
    day = since
    while day is not None and day <= today:
        if day in observed:
            values, probes = observed[day]
            b = observe(b, grid, values, sample=probes)
        if day in water:
            b = irrigate(b, grid, soil, water[day], area)
        if day < today:
            w = days.get(day)
            et0 = w.et0_mm if w is not None else weather.fallback_et0(field)
            et0_seen.append(et0)
            b = step_day(b, grid, soil, et0_mm=et0, rain_mm=w.rain_mm if w is not None else 0.0)
        day += timedelta(days=1)
    recent = et0_seen[-7:]
    ahead = float(np.mean(recent)) if recent else weather.fallback_et0(field)
    return FieldBalance(b, soil, today, since, ahead)


def _readings_by_day(
    grid: FieldGrid, readings: Sequence[Any]
) -> dict[date, tuple[NDArray[np.float64], NDArray[np.bool_]]]:
    """Each day's mean reading per cell (NaN where none) and which cells a probe read."""
    out: dict[date, tuple[NDArray[np.float64], NDArray[np.bool_]]] = {}
    if not readings:
        return out
    rows, cols = grid.shape
    when = np.array([_day_of(r[0]).toordinal() for r in readings])
    cell = np.array([r[1] * cols + r[2] for r in readings])
    value = np.array([r[3] for r in readings], dtype=np.float64)
    probe = np.array([r[4] is None for r in readings])
    inside = (cell >= 0) & (cell < rows * cols)
    for ordinal in np.unique(when):
        on = (when == ordinal) & inside
        total = np.bincount(cell[on], value[on], rows * cols)
        count = np.bincount(cell[on], minlength=rows * cols)
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan).reshape(rows, cols)
        probed = np.bincount(cell[on & probe], minlength=rows * cols).reshape(rows, cols) > 0
        out[date.fromordinal(int(ordinal))] = (mean, probed)
    return out


def _water_by_day(
    grid: FieldGrid, cruises: list[Cruise], by_hand: list[Any], area: float
) -> dict[date, NDArray[np.float64]]:
    """Litres per cell given each day, by the rover's cruises and by hand."""
    out: dict[date, NDArray[np.float64]] = {}
    for cruise in cruises:
        day = _day_of(cruise.ended_at)
        out[day] = out.get(day, np.zeros(grid.shape)) + cell_litres(cruise, grid.shape)
    for h in by_hand:
        day = _day_of(h.given_at)
        given = out.setdefault(day, np.zeros(grid.shape))
        cells = np.asarray(h.cells, dtype=np.int64).reshape(-1, 2)
        np.add.at(given, (cells[:, 0], cells[:, 1]), h.litres_per_cell)
    return out


def _grid_rows(values: NDArray[np.float64], on: NDArray[np.bool_]) -> list[list[float | None]]:
    return [
        [round(float(v), 4) if ok else None for v, ok in zip(row, mask, strict=True)]
        for row, mask in zip(values, on, strict=True)
    ]


def read(*, session: Session, field: Field) -> dict[str, Any]:
    """The balance as `app.schemas.balance.BalanceRead` has it."""
    fb = replay(session=session, field=field)
    grid, b = grid_of(field), fb.balance
    on = grid.traversable
    days = (fb.as_of - fb.since).days if fb.since is not None else 0
    return {
        "field_id": field.id,
        "as_of": fb.as_of,
        "since": fb.since,
        "days": days,
        "taw_mm": fb.soil.taw_mm,
        "stress_p": fb.soil.p,
        "et0_mm": round(fb.et0_mm, 4),
        "drought": _grid_rows(b.drought, on),
        "sd": _grid_rows(b.sd, on),
        "rate": _grid_rows(b.rate, on),
        "stressed": int((grid.crop & (b.drought > fb.soil.p)).sum()),
        "crop_cells": int(grid.crop.sum()),
    }


def plan_state(
    *, session: Session, field: Field, grid: FieldGrid, params: PlanParams
) -> tuple[FieldState, PlanParams]:
    """A plan dosed from the balance (``dose_from: balance``): the colony's state and
    parameters for a cruise into the crop that needs water today (`planner.day`)."""
    fb = replay(session=session, field=field)
    need = day_need(grid, fb.balance, fb.soil, et0_mm=fb.et0_mm)
    return need_state(grid, need, need.needy), need_params(params, fb.soil)


def next_day_end(
    *,
    session: Session,
    field: Field,
    start: tuple[int, int],
    done: set[tuple[int, int]] | frozenset[tuple[int, int]] = frozenset(),
) -> Any:
    """Where an irrigation day's next cruise from ``start`` ends: in the neediest region
    of crop the balance says needs water, can be reached and is not in ``done`` (watered
    today already), or None when none is."""
    grid = grid_of(field)
    fb = replay(session=session, field=field)
    need = day_need(grid, fb.balance, fb.soil, et0_mm=fb.et0_mm)
    remaining = need.needy & reachable_from(grid, start)
    remaining[start] = False
    for cell in done:
        if 0 <= cell[0] < grid.shape[0] and 0 <= cell[1] < grid.shape[1]:
            remaining[cell] = False
    return next_end(grid, need, remaining, start)


def _start_of(
    session: Session,
    field: Field,
    grid: FieldGrid,
    data: IrrigationDayCreate,
    rover: tuple[float, float] | None,
) -> Any:
    """The day's start: as asked, else the cell the rover reports it stands on (when it
    stands on the field's drivable ground), else where the field's last cruise ended,
    else the field's S."""
    if data.start is not None:
        return grid.check_cell(data.start, "start")
    if rover is not None:
        with contextlib.suppress(Conflict):
            return rover_cell(grid, georef_of(field), *rover)
    last = session.scalars(
        select(Cruise)
        .where(Cruise.field_id == field.id)
        .order_by(Cruise.ended_at.desc(), Cruise.id.desc())
        .limit(1)
    ).first()
    if last is not None and last.path:
        r, c = last.path[-1]
        if 0 <= r < grid.shape[0] and 0 <= c < grid.shape[1] and grid.traversable[r, c]:
            return (int(r), int(c))
    if grid.start is not None:
        return grid.start
    raise InvalidInput(
        "start: no rover on the field, no cruise, and the map marks no S: give the cell the "
        "rover stands on"
    )


def _plan_day(
    grid: FieldGrid,
    fb: FieldBalance,
    start: tuple[int, int],
    data: IrrigationDayCreate,
) -> IrrigationDay:
    """The planner's part, picklable so that it can run in a worker process."""
    params = PlanParams(colony=ColonyParams(ants=data.ants, iterations=data.iterations))
    return plan_day(
        grid,
        fb.balance,
        fb.soil,
        start=start,
        et0_mm=fb.et0_mm,
        params=params,
        day=DayParams(working_s=data.working_minutes * 60, next_in_days=data.next_in_days),
        seed=data.seed,
        vehicle=Vehicle(speed=params.irrigation.speed),
    )


def _here(fn: Callable[..., IrrigationDay], *args: Any) -> IrrigationDay:
    return fn(*args)


def irrigation_day(
    *,
    session: Session,
    field: Field,
    data: IrrigationDayCreate,
    max_work: float,
    rover: tuple[float, float] | None = None,
    run: Callable[..., IrrigationDay] = _here,
) -> dict[str, Any]:
    """Today's irrigation (`planner.day.plan_day`) as `IrrigationDayRead` has it. ``run``
    calls the planner (the server passes its worker pool's, so the colony never holds
    the server's GIL)."""
    grid = grid_of(field)
    start = _start_of(session, field, grid, data, rover)
    # An irrigation day drives about one cruise into each region of needy crop: ten as
    # the work estimate, as a season's (`services.seasons`).
    work = int(grid.traversable.sum()) * data.ants * data.iterations * 10
    if work > max_work:
        raise InvalidInput(
            f"this irrigation day is {work:.2g} units of work (drivable cells x ants x "
            f"iterations x 10 cruises), over the server's limit of {max_work:.2g}: "
            "use fewer ants or iterations"
        )
    fb = replay(session=session, field=field)
    try:
        day = run(_plan_day, grid, fb, start, data)
    except PlannerError as exc:
        raise InvalidInput(f"irrigation day from {start}: {exc}") from None
    return _day_read(field, fb, day, start)


def _cells(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    return [(int(r), int(c)) for r, c in np.argwhere(mask)]


def _day_read(
    field: Field, fb: FieldBalance, day: IrrigationDay, start: tuple[int, int]
) -> dict[str, Any]:
    cruises = []
    for c in day.cruises:
        ir = c.round.irrigation
        cruises.append(
            {
                "start": c.start,
                "target": c.target,
                "litres": round(c.litres, 3),
                "seconds": round(c.seconds, 1),
                "metres": round(ir.driven_metres, 2),
                "refills": ir.refills,
                "path": [(int(r), int(k)) for r, k in c.round.path],
            }
        )
    return {
        "field_id": field.id,
        "start": start,
        "end": day.end,
        "needy": int(day.needy.sum()),
        "watered": [
            {
                "cell": cell,
                "litres": round(float(day.litres[cell]), 4),
                "drought": round(float(fb.balance.drought[cell]), 4),
            }
            for cell in _cells(day.watered)
        ],
        "out_of_reach": _cells(day.out_of_reach),
        "out_of_time": _cells(day.out_of_time),
        "cruises": cruises,
        "litres": round(day.total_litres, 3),
        "seconds": round(day.seconds, 1),
        "balance_as_of": fb.as_of,
    }
