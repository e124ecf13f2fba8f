"""A field's state tables (docs/specification.md section 2) from its cruises and readings."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.models import Cruise, Field, Reading
from app.schemas.reading import DroughtGrid
from app.services.fields import grid_of
from app.services.readings import count, latest_grids
from planner import (
    BASIS_NAMES,
    EstimateParams,
    FieldGrid,
    FieldState,
    PlanParams,
    after_cruise,
    drought_basis,
    drought_grid,
)


def field_state(
    *, session: Session, field: Field, grid: FieldGrid, params: PlanParams
) -> FieldState:
    """Every recorded cruise replayed in order through `planner.after_cruise` (visits and
    the maximum-risk loss), with each cell's latest reading and its age now."""
    state = FieldState.empty(grid.shape)
    cruises = session.scalars(
        select(Cruise).where(Cruise.field_id == field.id).order_by(Cruise.ended_at, Cruise.id)
    )
    for cruise in cruises:
        cells = np.asarray(cruise.irrigated, dtype=np.int64).reshape(-1, 2)
        inside = (cells[:, 0] < grid.shape[0]) & (cells[:, 1] < grid.shape[1])
        sprayed = np.zeros(grid.shape, dtype=bool)
        sprayed[cells[inside, 0], cells[inside, 1]] = True
        state = after_cruise(grid, state, sprayed, params=params)
    measured, age_days = latest_grids(session=session, field=field)
    return replace(state, measured=measured, measured_age_days=age_days)


def snapshot(*, session: Session, field: Field) -> dict[str, int]:
    """What a plan is made from besides its request: the field's revision and how many
    cruises and readings it had (with the newest of each), so two plans can be told to
    be comparable (`app.schemas.plan.PlanHistory`)."""
    cruises = session.execute(
        select(func.count(Cruise.id), func.max(Cruise.id)).where(Cruise.field_id == field.id)
    ).one()
    readings = session.execute(
        select(func.count(Reading.id), func.max(Reading.id)).where(Reading.field_id == field.id)
    ).one()
    return {
        "field_revision": field.revision,
        "cruises": int(cruises[0]),
        "last_cruise_id": int(cruises[1] or 0),
        "readings": int(readings[0]),
        "last_reading_id": int(readings[1] or 0),
    }


def _state_now(*, session: Session, field: Field) -> tuple[FieldGrid, PlanParams, FieldState]:
    grid = grid_of(field)
    params = PlanParams()
    return grid, params, field_state(session=session, field=field, grid=grid, params=params)


def drought_map(*, session: Session, field: Field) -> tuple[NDArray[np.float64], FieldGrid]:
    """The field's drought index now (docs/specification.md section 2) and its grid."""
    grid, params, state = _state_now(session=session, field=field)
    return drought_grid(grid, state, params.idw_radius), grid


def drought_report(*, session: Session, field: Field) -> DroughtGrid:
    """The drought index, where each value comes from (a reading, readings nearby, or
    assumed by the maximum-risk rule), and the best estimate the dose uses."""
    grid, params, state = _state_now(session=session, field=field)
    estimate = state.estimate(grid, EstimateParams(dry_rate_per_day=field.dry_rate_per_day))
    drought = drought_grid(grid, state, params.idw_radius)
    return DroughtGrid(
        rows=grid.shape[0],
        cols=grid.shape[1],
        drought=np.round(drought, 4).tolist(),
        basis=drought_basis(grid, state, params.idw_radius).tolist(),
        basis_names=list(BASIS_NAMES),
        estimate=np.round(np.where(grid.traversable, estimate.mean, 0.0), 3).tolist(),
        measured_cells=int(np.isfinite(state.measured).sum()),
        readings=count(session=session, field_id=field.id),
    )
