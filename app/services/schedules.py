"""Daily irrigation: a field's schedule, when it is due, and the task that starts it.

Each tick (``FIELDANT_SCHEDULER_TICK_S``) the `Scheduler` looks for schedules whose
latest scheduled instant has passed since they last acted (or were set), stores that
instant as acted on first (a restart never starts a day twice), then starts the
irrigation-day campaign as `POST /campaigns` would. An instant more than `GRACE` old
(the server was down) is skipped, and the schedule says so; a field whose campaign is
still running, or a rover that is not linked, gets no new one, and the schedule says why.
"""

from __future__ import annotations

import asyncio
import logging
from datetime import UTC, datetime, time, timedelta
from typing import Any
from zoneinfo import ZoneInfo

from anyio.to_thread import run_sync as in_thread
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db import session_scope, utcnow
from app.errors import AppError, Conflict, NotFound
from app.models import Campaign, Field, IrrigationSchedule
from app.models.campaign import RUNNING
from app.schemas.schedule import ScheduleSet
from app.services import campaigns

log = logging.getLogger("fieldant.schedules")

#: how late a scheduled start may still be made (a server restarted after it)
GRACE = timedelta(hours=1)


def latest_instant(at: time, zone: str, now: datetime) -> datetime:
    """The last time of day ``at`` in ``zone`` at or before ``now``, in UTC.

    >>> now = datetime(2026, 3, 29, 5, 0, tzinfo=UTC)  # 07:00 in Madrid, summer time
    >>> latest_instant(time(6, 0), "Europe/Madrid", now).isoformat()
    '2026-03-29T04:00:00+00:00'
    >>> latest_instant(time(8, 0), "Europe/Madrid", now).isoformat()  # yesterday, winter
    '2026-03-28T07:00:00+00:00'
    """
    tz = ZoneInfo(zone)
    local = now.astimezone(tz)
    instant = datetime.combine(local.date(), at, tzinfo=tz)
    if instant > local:
        instant = datetime.combine(local.date() - timedelta(days=1), at, tzinfo=tz)
    return instant.astimezone(UTC)


def next_instant(at: time, zone: str, now: datetime) -> datetime:
    """The first time of day ``at`` in ``zone`` after ``now``, in UTC."""
    tz = ZoneInfo(zone)
    local = now.astimezone(tz)
    instant = datetime.combine(local.date(), at, tzinfo=tz)
    if instant <= local:
        instant = datetime.combine(local.date() + timedelta(days=1), at, tzinfo=tz)
    return instant.astimezone(UTC)


def due(schedule: IrrigationSchedule, now: datetime) -> datetime | None:
    """The scheduled instant to act on now, or None: the latest one, unless the schedule
    acted on it already or was set after it (a schedule set at 10:00 for 06:00 first
    runs tomorrow)."""
    if not schedule.enabled:
        return None
    instant = latest_instant(schedule.at, schedule.timezone, now)
    acted = max(schedule.last_run_at or schedule.updated_at, schedule.updated_at)
    return instant if instant > acted else None


def get(*, session: Session, field_id: int) -> IrrigationSchedule:
    found = session.scalars(
        select(IrrigationSchedule).where(IrrigationSchedule.field_id == field_id)
    ).first()
    if found is None:
        raise NotFound(f"field {field_id} has no irrigation schedule")
    return found


def put(*, session: Session, field: Field, data: ScheduleSet) -> IrrigationSchedule:
    """Set the field's schedule (replacing one it had; its last run is kept)."""
    try:
        schedule = get(session=session, field_id=field.id)
    except NotFound:
        schedule = IrrigationSchedule(field_id=field.id)
        session.add(schedule)
    schedule.at, schedule.timezone, schedule.enabled = data.at, data.timezone, data.enabled
    schedule.request = data.model_dump(mode="json", exclude={"at", "timezone", "enabled"})
    schedule.updated_at = utcnow()
    session.flush()
    return schedule


def delete(*, session: Session, field_id: int) -> None:
    session.delete(get(session=session, field_id=field_id))


def read_for(*, session: Session, field_id: int) -> dict[str, Any]:
    """The field's schedule, or one that is off when it was never given one."""
    try:
        return read(get(session=session, field_id=field_id))
    except NotFound:
        off = ScheduleSet.model_validate({"at": "00:00", "enabled": False})
        return {
            **off.model_dump(exclude={"at"}),
            "field_id": field_id,
            "at": None,
            "next_run_at": None,
            "last_run_at": None,
            "last_campaign_id": None,
            "last_outcome": None,
            "updated_at": None,
        }


def read(schedule: IrrigationSchedule, now: datetime | None = None) -> dict[str, Any]:
    """The schedule as `app.schemas.schedule.ScheduleRead` has it."""
    now = now or utcnow()
    return {
        **schedule.request,
        "field_id": schedule.field_id,
        "at": schedule.at,
        "timezone": schedule.timezone,
        "enabled": schedule.enabled,
        "next_run_at": next_instant(schedule.at, schedule.timezone, now)
        if schedule.enabled
        else None,
        "last_run_at": schedule.last_run_at,
        "last_campaign_id": schedule.last_campaign_id,
        "last_outcome": schedule.last_outcome,
        "updated_at": schedule.updated_at,
    }


class Scheduler:
    """The task that starts each due irrigation day (see the module docstring)."""

    def __init__(
        self,
        factory: sessionmaker[Session],
        settings: Settings,
        runner: campaigns.CampaignRunner,
        link: Any,
    ) -> None:
        self.factory, self.settings, self.runner, self.link = factory, settings, runner, link
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run(), name="fieldant-scheduler")

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            await asyncio.gather(self._task, return_exceptions=True)

    async def _run(self) -> None:
        while True:
            try:
                for campaign_id in await in_thread(self.tick):
                    self.runner.launch(campaign_id)
            except Exception:  # a bug, or the database gone a moment: try next tick
                log.exception("irrigation scheduler tick failed")
            await asyncio.sleep(self.settings.scheduler_tick_s)

    def tick(self, now: datetime | None = None) -> list[int]:
        """Act on every due schedule; the campaigns started, to launch once committed."""
        now = now or utcnow()
        started = []
        with session_scope(self.factory) as s:
            for schedule in s.scalars(
                select(IrrigationSchedule).where(IrrigationSchedule.enabled.is_(True))
            ):
                instant = due(schedule, now)
                if instant is None:
                    continue
                schedule.last_run_at = instant
                campaign_id = self._start(s, schedule, instant, now)
                if campaign_id is not None:
                    started.append(campaign_id)
        return started

    def _start(
        self, s: Session, schedule: IrrigationSchedule, instant: datetime, now: datetime
    ) -> int | None:
        when = instant.isoformat(timespec="minutes")
        if now - instant > GRACE:
            schedule.last_outcome = f"skipped {when}: the server was not running then"
            return None
        try:
            running = s.scalars(
                select(Campaign.id).where(
                    Campaign.field_id == schedule.field_id, Campaign.state == RUNNING
                )
            ).first()
            if running is not None:
                raise Conflict(f"campaign {running} is still running")
            field = s.get(Field, schedule.field_id)
            assert field is not None  # the schedule goes with its field
            data = ScheduleSet.model_validate(
                {**schedule.request, "at": schedule.at, "timezone": schedule.timezone}
            ).campaign()
            # It checks everything before it adds the campaign: a refusal adds nothing.
            campaign = campaigns.create(
                session=s, field=field, data=data, settings=self.settings, link=self.link
            )
        except AppError as exc:
            schedule.last_outcome = f"not started {when}: {exc}"
            log.warning("irrigation day of field %s not started: %s", schedule.field_id, exc)
            return None
        schedule.last_campaign_id = campaign.id
        schedule.last_outcome = f"started campaign {campaign.id} at {when}"
        log.info("irrigation day of field %s: campaign %s", schedule.field_id, campaign.id)
        return campaign.id
