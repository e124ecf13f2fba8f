"""A field's water report: what its cruises gave, per cruise, per cell and in all."""

from __future__ import annotations

import csv
import io
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import Cruise, Field
from app.services import history, weather
from app.services.fields import grid_of
from planner import IrrigationParams, PlanParams

DRY = IrrigationParams().dry_threshold


def cell_litres(cruise: Cruise, shape: tuple[int, int]) -> NDArray[np.float64]:
    grid = np.zeros(shape)
    per_cell = (cruise.extra or {}).get("litres_per_cell")
    if per_cell:
        for r, c, litres in per_cell:
            if r < shape[0] and c < shape[1]:
                grid[r, c] += litres
        return grid
    cells = [(r, c) for r, c in cruise.irrigated if r < shape[0] and c < shape[1]]
    for r, c in cells:  # recorded before per-cell litres were kept: spread evenly
        grid[r, c] += cruise.litres / len(cells)
    return grid


def report(
    *, session: Session, field: Field, since: datetime | None, until: datetime | None
) -> dict[str, Any]:
    """The report of `app.schemas.water.WaterReport` for cruises ending in the range."""
    grid = grid_of(field)
    stmt = select(Cruise).where(Cruise.field_id == field.id)
    if since is not None:
        stmt = stmt.where(Cruise.ended_at >= since)
    if until is not None:
        stmt = stmt.where(Cruise.ended_at <= until)
    state = history.field_state(session=session, field=field, grid=grid, params=PlanParams())
    dry = grid.crop & (state.estimate(grid).mean >= DRY)
    total = np.zeros(grid.shape)
    served = np.zeros(grid.shape, dtype=bool)
    rows = []
    recorded = list(session.scalars(stmt.order_by(Cruise.ended_at, Cruise.id)))
    for cruise in recorded:
        litres = cell_litres(cruise, grid.shape)
        watered = litres > 0
        total += litres
        served |= watered & dry
        rows.append(
            {
                "cruise_id": cruise.id,
                "mode": cruise.mode,
                "status": cruise.status,
                "ended_at": cruise.ended_at,
                "litres": round(float(litres.sum()), 3),
                "cells_watered": int(watered.sum()),
                "dry_cells_watered": int((watered & dry).sum()),
            }
        )
    uniform = len(rows) * int(grid.crop.sum()) * field.cell_size**2 * 1.0  # 1 L/m2 at drought 1
    spent = float(total.sum())
    # The comparison is the farmer's: daily ET replacement over the report's days.
    ends: list[datetime] = [c.ended_at for c in recorded]
    first = (since or ends[0]).date() if ends else None
    last = (until or ends[-1]).date() if ends else None
    farmer = (
        weather.farmer_litres(session=session, field=field, first=first, last=last)
        if first and last
        else 0.0
    )
    return {
        "field_id": field.id,
        "since": since,
        "until": until,
        "cruises": rows,
        "total_litres": round(spent, 3),
        "uniform_litres": round(uniform, 3),
        "farmer_litres": round(farmer, 3),
        "farmer_days": (last - first).days + 1 if first and last else 0,
        "water_saved": round(1 - spent / farmer, 6) if farmer else None,
        "dry_cells": int(dry.sum()),
        "dry_cells_served": int(served.sum()),
        "dry_share_served": round(float(served.sum()) / max(int(dry.sum()), 1), 6),
        "litres_per_cell": np.round(total, 4).tolist(),
    }


def as_csv(body: dict[str, Any]) -> str:
    """One row per cruise and a total row."""
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(
        ["cruise_id", "ended_at", "mode", "status", "litres", "cells_watered", "dry_cells_watered"]
    )
    for row in body["cruises"]:
        writer.writerow(
            [
                row["cruise_id"],
                row["ended_at"].isoformat(),
                row["mode"],
                row["status"],
                row["litres"],
                row["cells_watered"],
                row["dry_cells_watered"],
            ]
        )
    writer.writerow(["total", "", "", "", body["total_litres"], "", body["dry_cells_served"]])
    return out.getvalue()
