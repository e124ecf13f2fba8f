"""Cruises: the record of what was really irrigated, which the next plan builds on."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import timedelta
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db import get_or_404, utcnow
from app.models import Cruise, Plan, Reading
from app.services import fields
from app.services.paging import Window, page
from app.services.plans import round_result
from planner import drought_truth, irrigated_mask

SIM_SENSOR = "rover-sim"


def get(*, session: Session, cruise_id: int) -> Cruise:
    return get_or_404(session, Cruise, cruise_id, "cruise")


def list_for_field(
    *, session: Session, field_id: int, window: Window
) -> tuple[Sequence[Cruise], int]:
    stmt = select(Cruise).where(Cruise.field_id == field_id)
    return page(session, stmt.order_by(Cruise.ended_at, Cruise.id), window)


def _litres_per_cell(steps: list[dict[str, Any]]) -> list[list[float]]:
    per_cell: dict[tuple[int, int], float] = {}
    for s in steps:
        if s["litres"] > 0:
            key = (int(s["row"]), int(s["col"]))
            per_cell[key] = per_cell.get(key, 0.0) + float(s["litres"])
    return [[r, c, round(v, 4)] for (r, c), v in per_cell.items()]


def simulate(*, session: Session, plan: Plan, number: int) -> Cruise:
    """Drive round ``number`` in simulation: spray its path, read the simulated truth.

    The truth is `planner.drought_truth` seeded by the field id, so repeated simulations
    of one field agree with each other.
    """
    result = round_result(plan=plan, number=number)
    field = fields.get(session=session, field_id=plan.field_id)
    grid, georef = fields.grid_of(field), fields.georef_of(field)
    path = np.asarray(result["path"], dtype=np.int64)
    radius = int(plan.params.get("spray_radius", 1))
    sprayed = np.argwhere(irrigated_mask(grid.shape, path, radius) & grid.traversable)
    truth = drought_truth(grid, seed=field.id)
    end = utcnow()
    speed_m_s = 0.5
    begin = end - timedelta(seconds=result["length"] * field.cell_size / speed_m_s)
    cruise = Cruise(
        field_id=field.id,
        plan_id=plan.id,
        round=number,
        mode="simulated",
        status="complete",
        path=path.tolist(),
        irrigated=sprayed.tolist(),
        litres=float(result["litres"]),
        readings_taken=len(path),
        started_at=begin,
        ended_at=end,
        extra={
            "algorithm": plan.algorithm,
            # Each step's litres on the cell the rover sprays them from (as a driven
            # cruise's track records them).
            "litres_per_cell": _litres_per_cell(result["irrigation"]),
        },
    )
    session.add(cruise)
    session.flush()
    lat, lon = georef.cell_to_latlon(path[:, 0], path[:, 1])
    step = (end - begin) / max(len(path) - 1, 1)
    session.add_all(
        Reading(
            field_id=field.id,
            cruise_id=cruise.id,
            sensor_id=SIM_SENSOR,
            measured_at=begin + step * k,
            lat=float(lat[k]),
            lon=float(lon[k]),
            row=int(r),
            col=int(c),
            kind="drought",
            value=float(truth[r, c]),
            drought=float(truth[r, c]),
        )
        for k, (r, c) in enumerate(path)
    )
    session.flush()
    return cruise
