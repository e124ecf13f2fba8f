from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Response, status

from app.api.contract import location
from app.deps import JobsDep, SessionDep, SettingsDep, WriteAccess
from app.schemas.season import SeasonCreate, SeasonRead
from app.services import fields, seasons

router = APIRouter(tags=["seasons"])


@router.post(
    "/fields/{field_id}/seasons",
    response_model=SeasonRead,
    status_code=status.HTTP_202_ACCEPTED,
    dependencies=[WriteAccess],
    responses={202: {"description": "Queued", "headers": location("the season")}},
)
def create_season(
    session: SessionDep,
    settings: SettingsDep,
    backend: JobsDep,
    response: Response,
    field_id: int,
    data: SeasonCreate,
) -> dict[str, Any]:
    """Queue a simulated season on the field's map (`planner.season`: a drought truth
    that dries and is watered day by day, one cruise a day per algorithm, same weather).
    Follow its job (``/api/jobs/{id}/events``); the runs come with the season once done."""
    field = fields.get(session=session, field_id=field_id)
    season, _ = seasons.create(session=session, field=field, data=data, settings=settings)
    session.commit()
    backend.notify()
    response.headers["Location"] = f"/api/seasons/{season.id}"
    return seasons.read(session=session, season=season)


@router.get("/fields/{field_id}/seasons", response_model=list[SeasonRead])
def list_seasons(session: SessionDep, field_id: int) -> list[dict[str, Any]]:
    """The field's last 100 seasons, newest first, with their runs."""
    fields.get(session=session, field_id=field_id)
    return [
        seasons.read(session=session, season=s)
        for s in seasons.list_for_field(session=session, field_id=field_id)
    ]


@router.get("/seasons/{season_id}", response_model=SeasonRead)
def read_season(session: SessionDep, season_id: int) -> dict[str, Any]:
    return seasons.read(session=session, season=seasons.get(session=session, season_id=season_id))
