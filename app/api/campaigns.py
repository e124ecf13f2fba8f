from __future__ import annotations

from fastapi import APIRouter, Request, Response, status
from fastapi.responses import StreamingResponse

from app.api.contract import errors, event_stream, location
from app.api.events import snapshot_events
from app.deps import SessionDep, SettingsDep, WriteAccess
from app.models import Campaign
from app.models.campaign import FINAL
from app.schemas.campaign import CampaignCreate, CampaignRead
from app.services import campaigns, fields

router = APIRouter(tags=["campaigns"])


@router.post(
    "/fields/{field_id}/campaigns",
    response_model=CampaignRead,
    status_code=status.HTTP_202_ACCEPTED,
    dependencies=[WriteAccess],
    responses={
        202: {"description": "Running", "headers": location("the campaign")},
        **errors(503),
    },
)
def create_campaign(
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    response: Response,
    field_id: int,
    data: CampaignCreate,
) -> Campaign:
    """Drive ``cruises`` cruises in a row: plan one round from the field's history,
    upload it, drive it, record it, and again, alternately from start to target and back."""
    field = fields.get(session=session, field_id=field_id)
    campaign = campaigns.create(
        session=session, field=field, data=data, settings=settings, link=request.app.state.rover
    )
    session.commit()  # the runner reads it from its own session
    request.app.state.campaigns.launch(campaign.id)
    response.headers["Location"] = f"/api/campaigns/{campaign.id}"
    return campaign


@router.get("/campaigns/{campaign_id}", response_model=CampaignRead)
def read_campaign(session: SessionDep, campaign_id: int) -> Campaign:
    return campaigns.get(session=session, campaign_id=campaign_id)


@router.post(
    "/campaigns/{campaign_id}/cancel",
    response_model=CampaignRead,
    dependencies=[WriteAccess],
    responses=errors(409),
)
def cancel_campaign(session: SessionDep, campaign_id: int) -> Campaign:
    """Stop the campaign before its next step (a cruise on the way is driven to its end)."""
    return campaigns.cancel(session=session, campaign_id=campaign_id)


@router.post(
    "/campaigns/{campaign_id}/stop",
    response_model=CampaignRead,
    dependencies=[WriteAccess],
    responses=errors(409, 503),
)
async def stop_campaign(request: Request, campaign_id: int) -> Campaign:
    """Stop the campaign now, in whatever step: its planning cancelled, its mission
    stopped (braked in HOLD, pump off, disarmed); it ends "stopped", saying where."""
    stopped: Campaign = await request.app.state.campaigns.stop_campaign(campaign_id)
    return stopped


@router.get(
    "/campaigns/{campaign_id}/events",
    response_class=StreamingResponse,
    responses=event_stream(
        "`progress` whenever the campaign changes (a cruise's step, a cruise recorded), "
        "then one `end` in its final state; a comment line every 15 s keeps the "
        "connection open.",
        progress=CampaignRead,
        end=CampaignRead,
    ),
)
def campaign_events(request: Request, session: SessionDep, campaign_id: int) -> StreamingResponse:
    """Server-sent events: ``progress`` whenever the campaign changes, then ``end``."""
    campaigns.get(session=session, campaign_id=campaign_id)
    factory = request.app.state.session_factory

    def snapshot() -> dict[str, object]:
        with factory() as s:
            found = campaigns.get(session=s, campaign_id=campaign_id)
            return CampaignRead.model_validate(found).model_dump(mode="json")

    return snapshot_events(request, snapshot, lambda now: now["state"] in FINAL, 0.5)
