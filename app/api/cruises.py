from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response, status

from app.api.contract import errors, location
from app.api.paging import WindowDep, page_body
from app.deps import SessionDep, WriteAccess
from app.models import Cruise
from app.schemas.common import Page
from app.schemas.cruise import CruiseRead
from app.services import cruises, fields, plans

router = APIRouter(tags=["cruises"])


@router.post(
    "/plans/{plan_id}/rounds/{number}/simulate",
    response_model=CruiseRead,
    status_code=status.HTTP_201_CREATED,
    dependencies=[WriteAccess],
    responses={
        201: {"description": "The cruise, recorded", "headers": location("the cruise")},
        **errors(409),
    },
)
def simulate_round(session: SessionDep, response: Response, plan_id: int, number: int) -> Cruise:
    """Record a simulated cruise of a planned round; the simulated truth gives readings."""
    plan = plans.get(session=session, plan_id=plan_id)
    cruise = cruises.simulate(session=session, plan=plan, number=number)
    response.headers["Location"] = f"/api/cruises/{cruise.id}"
    return cruise


@router.get("/fields/{field_id}/cruises", response_model=Page[CruiseRead])
def list_cruises(
    request: Request, session: SessionDep, field_id: int, win: WindowDep
) -> dict[str, Any]:
    """The field's cruises, oldest first."""
    fields.get(session=session, field_id=field_id)
    items, total = cruises.list_for_field(session=session, field_id=field_id, window=win)
    return page_body(request, items, total, win)


@router.get("/cruises/{cruise_id}", response_model=CruiseRead)
def read_cruise(session: SessionDep, cruise_id: int) -> Cruise:
    return cruises.get(session=session, cruise_id=cruise_id)
