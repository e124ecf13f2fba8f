from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response

from app.deps import SessionDep
from app.schemas.common import Instant
from app.schemas.water import WaterReport
from app.services import fields, water

router = APIRouter(prefix="/fields/{field_id}", tags=["water"])
Since = Annotated[Instant | None, Query(description="cruises ending at or after (ISO 8601)")]
Until = Annotated[Instant | None, Query(description="cruises ending at or before")]


@router.get("/water", response_model=WaterReport)
def water_report(
    session: SessionDep, field_id: int, since: Since = None, until: Until = None
) -> dict[str, Any]:
    """Litres the field's cruises gave, per cruise, per cell and in all, over a range."""
    field = fields.get(session=session, field_id=field_id)
    return water.report(session=session, field=field, since=since, until=until)


@router.get(
    "/water.csv",
    response_class=Response,
    responses={200: {"description": "The report's cruises", "content": {"text/csv": {}}}},
)
def water_csv(
    session: SessionDep, field_id: int, since: Since = None, until: Until = None
) -> Response:
    """The water report as CSV: one row per cruise and a total."""
    field = fields.get(session=session, field_id=field_id)
    body = water.report(session=session, field=field, since=since, until=until)
    return Response(
        water.as_csv(body),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="field-{field_id}-water.csv"'},
    )
