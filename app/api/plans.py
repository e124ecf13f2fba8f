from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response, status

from app.api.contract import location
from app.api.paging import WindowDep, page_body
from app.deps import JobsDep, SessionDep, SettingsDep, WriteAccess
from app.schemas.common import Page
from app.schemas.plan import PlanCreate, PlanRead
from app.services import fields, plans

router = APIRouter(tags=["plans"])


@router.post(
    "/fields/{field_id}/plans",
    status_code=status.HTTP_202_ACCEPTED,
    dependencies=[WriteAccess],
    responses={202: {"description": "Queued", "headers": location("the plan's address")}},
)
def create_plan(
    session: SessionDep,
    settings: SettingsDep,
    backend: JobsDep,
    response: Response,
    field_id: int,
    data: PlanCreate,
) -> PlanRead:
    """Queue a plan; it uses the field's cruise history and readings. Follow its job."""
    field = fields.get(session=session, field_id=field_id)
    plan, _ = plans.create(session=session, field=field, data=data, settings=settings)
    session.commit()
    backend.notify()
    response.headers["Location"] = f"/api/plans/{plan.id}"
    return plans.read(session=session, plan=plan)


@router.get("/fields/{field_id}/plans", response_model=Page[PlanRead])
def list_plans(
    request: Request, session: SessionDep, field_id: int, win: WindowDep
) -> dict[str, Any]:
    """The field's plans by id, without their results (read a plan for those)."""
    fields.get(session=session, field_id=field_id)
    items, total = plans.list_for_field(session=session, field_id=field_id, window=win)
    listed = [plans.read(session=session, plan=p, with_results=False) for p in items]
    return page_body(request, listed, total, win)


@router.get("/plans/{plan_id}", response_model=PlanRead)
def read_plan(session: SessionDep, plan_id: int) -> Response:
    """Status and, when done, every round: path (cells, lat/lon), water, drive, curve."""
    body = plans.read_json(session=session, plan_id=plan_id)
    return Response(body, media_type="application/json")
