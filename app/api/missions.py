"""Missions: preview, upload (with read-back), start, stop, read, and mission files."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, Response

from app.api.contract import errors, location
from app.api.paging import WindowDep, page_body
from app.deps import SettingsDep, WriteAccess
from app.models import Mission
from app.rover import exports
from app.schemas.common import Page
from app.schemas.mission import MissionPreview, MissionRead, MissionUploaded, TransitCreate
from app.services import driving, fields, missions

router = APIRouter(tags=["missions"])


def _factory(request: Request):  # type: ignore[no-untyped-def]
    return request.app.state.session_factory


@router.get("/plans/{plan_id}/rounds/{number}/mission/preview", responses=errors(409))
async def preview_mission(
    request: Request, settings: SettingsDep, plan_id: int, number: int
) -> MissionPreview:
    """What an upload would send and what the rover will do (nothing is sent)."""
    _, built = await driving.build(
        factory=_factory(request),
        settings=settings,
        link=request.app.state.rover,
        plan_id=plan_id,
        number=number,
        cpu=request.app.state.cpu,
    )
    return MissionPreview.of(built)


@router.post(
    "/plans/{plan_id}/rounds/{number}/mission",
    status_code=201,
    dependencies=[WriteAccess],
    responses={
        201: {"description": "Uploaded and read back", "headers": location("the mission")},
        **errors(409, 503),
    },
)
async def upload_mission(
    request: Request, response: Response, settings: SettingsDep, plan_id: int, number: int
) -> MissionUploaded:
    """Build the round's mission, upload it, read it back, check the rover accepts it."""
    sent = await driving.upload(
        factory=_factory(request),
        settings=settings,
        link=request.app.state.rover,
        plan_id=plan_id,
        number=number,
        cpu=request.app.state.cpu,
    )
    response.headers["Location"] = f"/api/missions/{sent.mission.id}"
    return _uploaded(sent)


@router.post(
    "/fields/{field_id}/transit",
    status_code=201,
    dependencies=[WriteAccess],
    responses={
        201: {"description": "Uploaded and read back", "headers": location("the mission")},
        **errors(409, 503),
    },
)
async def upload_transit(
    request: Request, response: Response, settings: SettingsDep, field_id: int, data: TransitCreate
) -> MissionUploaded:
    """Upload a transit: the rover's shortest drivable way from where it stands to cell
    ``to`` (say, the next cruise's start), pump off. Start it as any mission; its cruise
    is recorded with no water (its sensor still reads)."""
    with _factory(request)() as s:
        fields.get(session=s, field_id=field_id)
    sent = await driving.transit(
        factory=_factory(request),
        settings=settings,
        link=request.app.state.rover,
        field_id=field_id,
        to=data.to,
        cpu=request.app.state.cpu,
    )
    response.headers["Location"] = f"/api/missions/{sent.mission.id}"
    return _uploaded(sent)


def _uploaded(sent: driving.Sent) -> MissionUploaded:
    """The upload's answer: the mission, what the rover will do (the forecast), and
    whether the read-back matched what was sent."""
    forecast = sent.built.forecast()
    return MissionUploaded(
        **MissionRead.model_validate(sent.mission).model_dump(),
        distance_m=forecast["metres"],
        seconds=forecast["seconds"],
        litres=forecast["litres"],
        verified=sent.verified,
    )


@router.get("/missions/{mission_id}", response_model=MissionRead)
def read_mission(request: Request, mission_id: int) -> Mission:
    with _factory(request)() as s:
        return missions.get(session=s, mission_id=mission_id)


@router.get("/fields/{field_id}/missions", response_model=Page[MissionRead])
def list_missions(request: Request, field_id: int, win: WindowDep) -> dict[str, Any]:
    """The field's missions by id."""
    with _factory(request)() as s:
        fields.get(session=s, field_id=field_id)
        items, total = missions.list_for_field(session=s, field_id=field_id, window=win)
        return page_body(request, [MissionRead.model_validate(m) for m in items], total, win)


@router.post(
    "/missions/{mission_id}/start",
    response_model=MissionRead,
    dependencies=[WriteAccess],
    responses=errors(409, 503),
)
async def start_mission(request: Request, mission_id: int) -> Mission:
    """Arm the rover and start the mission once the rover confirms it is driving it."""
    return await driving.start(
        factory=_factory(request), link=request.app.state.rover, mission_id=mission_id
    )


@router.post(
    "/missions/{mission_id}/stop",
    response_model=MissionRead,
    dependencies=[WriteAccess],
    responses=errors(409, 503),
)
async def stop_mission(request: Request, settings: SettingsDep, mission_id: int) -> Mission:
    """Hold the rover, switch the pump off and record the cruise driven so far."""
    return await driving.stop(
        factory=_factory(request),
        settings=settings,
        link=request.app.state.rover,
        mission_id=mission_id,
    )


@router.get(
    "/plans/{plan_id}/rounds/{number}/export",
    response_class=Response,
    responses={
        200: {
            "description": "The mission file, as an attachment",
            "content": {media: {} for media, _ in exports.FORMATS.values()},
        },
        **errors(409),
    },
)
async def export_round(
    request: Request,
    settings: SettingsDep,
    plan_id: int,
    number: int,
    format: Annotated[Literal["plan", "waypoints", "geojson", "kml"], Query()] = "plan",
) -> Response:
    """The round as a QGroundControl .plan, a .waypoints file, GeoJSON or KML."""
    body, media, filename = await driving.export(
        factory=_factory(request),
        settings=settings,
        plan_id=plan_id,
        number=number,
        format=format,
        cpu=request.app.state.cpu,
    )
    return Response(
        body,
        media_type=media,
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )
