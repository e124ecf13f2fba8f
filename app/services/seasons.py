"""Seasons: validate a request, queue it as a job, read it back with its runs."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.config import Settings
from app.db import get_or_404
from app.errors import InvalidInput
from app.limits import random_seed
from app.models import Field, Job, Season
from app.schemas.season import SeasonCreate
from app.season import totals
from app.services import jobs
from app.services.fields import grid_of, route_ends
from planner.season import SeasonDay

#: colony cruises a day, for the work estimate: an irrigation day drives one into each
#: region of needy crop (about ten on the bundled farms), the one-cruise colonies one
CRUISES_A_DAY = {"day": 10, "bayes": 1, "classic": 1}


def create(
    *, session: Session, field: Field, data: SeasonCreate, settings: Settings
) -> tuple[Season, Job]:
    """Check the request (its cells, their connection, its size), then queue it."""
    grid = grid_of(field)
    start, target = route_ends(field, grid, data.start, data.target)
    planned = sum(CRUISES_A_DAY.get(a, 0) for a in data.algorithms) * data.days
    work = int(grid.traversable.sum()) * data.colony.ants * data.colony.iterations * planned
    if work > settings.max_plan_work:
        raise InvalidInput(
            f"this season is {work:.2g} units of work (drivable cells x ants x iterations x "
            f"days x colony cruises a day), over the server's limit of "
            f"{settings.max_plan_work:.2g}: use fewer days, ants or iterations"
        )
    request = data.model_dump(mode="json")
    request |= {"start": list(start), "target": list(target)}
    request["seed"] = data.seed if data.seed is not None else random_seed()
    season = Season(field_id=field.id, request=request)
    session.add(season)
    session.flush()
    return season, jobs.enqueue_season(session=session, season=season)


def get(*, session: Session, season_id: int) -> Season:
    return get_or_404(session, Season, season_id, "season")


def list_for_field(*, session: Session, field_id: int) -> list[Season]:
    stmt = select(Season).where(Season.field_id == field_id).order_by(Season.id.desc())
    return list(session.scalars(stmt.limit(100)))


def read(*, session: Session, season: Season) -> dict[str, Any]:
    """The season as `app.schemas.season.SeasonRead` has it."""
    job = jobs.latest_for_season(session=session, season_id=season.id)
    request = season.request
    runs = None
    if season.result is not None:
        runs = [
            {
                "algorithm": algorithm,
                "totals": totals([SeasonDay(**d) for d in season.result[algorithm]]),
                "days": season.result[algorithm],
            }
            for algorithm in request["algorithms"]
        ]
    return {
        "id": season.id,
        "field_id": season.field_id,
        "start": request["start"],
        "target": request["target"],
        "days": request["days"],
        "algorithms": request["algorithms"],
        "seed": request["seed"],
        "probes": request.get("probes", 0),
        "rover": request.get("rover", "none"),
        "job": job,
        "runs": runs,
        "created_at": season.created_at,
    }
