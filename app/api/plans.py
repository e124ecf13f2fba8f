from __future__ import annotations

from fastapi import APIRouter, status

from app.deps import JobsDep, SessionDep, SettingsDep, WriteAccess
from app.schemas.plan import PlanCreate, PlanRead
from app.services import fields, plans

router = APIRouter(tags=["plans"])


@router.post(
    "/fields/{field_id}/plans", status_code=status.HTTP_202_ACCEPTED, dependencies=[WriteAccess]
)
def create_plan(
    session: SessionDep, settings: SettingsDep, backend: JobsDep, field_id: int, data: PlanCreate
) -> PlanRead:
    """Queue a plan; it uses the field's cruise history and readings. Poll its job."""
    field = fields.get(session=session, field_id=field_id)
    plan, _ = plans.create(session=session, field=field, data=data, settings=settings)
    session.commit()
    backend.notify()
    return plans.read(session=session, plan=plan)


@router.get("/fields/{field_id}/plans")
def list_plans(session: SessionDep, field_id: int) -> list[PlanRead]:
    fields.get(session=session, field_id=field_id)
    return [
        plans.read(session=session, plan=p, with_results=False)
        for p in plans.list_for_field(session=session, field_id=field_id)
    ]


@router.get("/plans/{plan_id}")
def read_plan(session: SessionDep, plan_id: int) -> PlanRead:
    """Status and, when done, every round: path (cells, lat/lon), water, metrics, curve."""
    return plans.read(session=session, plan=plans.get(session=session, plan_id=plan_id))
