"""A field's state tables (docs/PLANNER.md section 2) rebuilt from its cruises and readings."""

from __future__ import annotations

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import Cruise, Field
from app.services.readings import latest_grid
from planner import FieldGrid, FieldState, PlanParams


def field_state(
    *, session: Session, field: Field, grid: FieldGrid, params: PlanParams
) -> FieldState:
    """Visits from every recorded cruise, in order, with the maximum-risk loss replayed."""
    visits = np.zeros(grid.shape, dtype=np.int64)
    loss = 1.0
    cruises = session.scalars(
        select(Cruise).where(Cruise.field_id == field.id).order_by(Cruise.ended_at, Cruise.id)
    )
    for cruise in cruises:
        cells = np.asarray(cruise.irrigated, dtype=np.int64).reshape(-1, 2)
        inside = (cells[:, 0] < grid.shape[0]) & (cells[:, 1] < grid.shape[1])
        visits[cells[inside, 0], cells[inside, 1]] += 1
        if (grid.crop & (visits == 0)).any():
            loss = max(loss * params.risk_decay, params.risk_floor)
    return FieldState(visits, latest_grid(session=session, field=field), loss)
