"""A field's daily irrigation schedule."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Response, status

from app.deps import SessionDep, WriteAccess
from app.schemas.schedule import ScheduleRead, ScheduleSet
from app.services import fields, schedules

router = APIRouter(prefix="/fields/{field_id}/schedule", tags=["water balance"])


@router.put("", dependencies=[WriteAccess], response_model=ScheduleRead)
def set_schedule(session: SessionDep, field_id: int, data: ScheduleSet) -> dict[str, Any]:
    """Water the field every day at a local time, by itself: an irrigation-day campaign
    from where the rover stands (`POST /campaigns` with ``day``)."""
    field = fields.get(session=session, field_id=field_id)
    return schedules.read(schedules.put(session=session, field=field, data=data))


@router.get("", response_model=ScheduleRead)
def read_schedule(session: SessionDep, field_id: int) -> dict[str, Any]:
    """The schedule, its next start, and what its last start did (off, ``at`` null, for a
    field never given one)."""
    fields.get(session=session, field_id=field_id)
    return schedules.read_for(session=session, field_id=field_id)


@router.delete("", dependencies=[WriteAccess], status_code=status.HTTP_204_NO_CONTENT)
def delete_schedule(session: SessionDep, field_id: int) -> Response:
    """Stop watering the field by schedule (404 when it has none)."""
    fields.get(session=session, field_id=field_id)
    schedules.delete(session=session, field_id=field_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
