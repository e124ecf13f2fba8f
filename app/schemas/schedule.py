"""A field's daily irrigation schedule: an irrigation-day campaign at a local time."""

from __future__ import annotations

from datetime import datetime, time
from typing import Annotated
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError, available_timezones

from pydantic import Field, field_validator

from app.limits import LIMITS
from app.schemas.campaign import CampaignCreate
from app.schemas.common import Number, Read, Strict
from app.schemas.plan import ColonySettings


class ScheduleSet(Strict):
    """Every day at ``at`` (local time in ``timezone``, an IANA name such as
    ``Europe/Madrid``) the server starts an irrigation day on the field: at most
    ``cruises`` cruises from where the rover stands into the crop the water balance says
    needs water, within ``working_minutes``. A server down at that time starts it when
    it is back within an hour; later, that day is skipped and the schedule says so."""

    at: time = Field(description="local time of day, e.g. 06:00")
    timezone: Annotated[str, Field(max_length=64)] = "UTC"
    enabled: bool = True
    cruises: Annotated[int, Number, Field(ge=1, le=LIMITS.rounds)] = 10
    working_minutes: Annotated[float, Number, Field(gt=0, le=1440)] = 240.0
    colony: ColonySettings = ColonySettings(ants=30, iterations=30)

    @field_validator("timezone")
    @classmethod
    def _known_zone(cls, value: str) -> str:
        try:
            if value not in available_timezones() and value != "UTC":
                raise ZoneInfoNotFoundError(value)
            ZoneInfo(value)
        except (ZoneInfoNotFoundError, ValueError):
            raise ValueError(
                f"unknown time zone {value!r}: use an IANA name such as 'Europe/Madrid' or 'UTC'"
            ) from None
        return value

    @field_validator("at")
    @classmethod
    def _naive(cls, value: time) -> time:
        if value.tzinfo is not None:
            raise ValueError("give the local time without a zone (the zone goes in timezone)")
        return value

    def campaign(self) -> CampaignCreate:
        return CampaignCreate.model_validate(
            {
                "cruises": self.cruises,
                "plan": {"colony": self.colony.model_dump()},
                "day": {"working_minutes": self.working_minutes},
            }
        )


class ScheduleRead(Read):
    """The schedule, when it runs next, and what its last run did; a field that was never
    given one reads as off (``at`` null)."""

    field_id: int
    at: time | None
    timezone: str
    enabled: bool
    cruises: int
    working_minutes: float
    colony: ColonySettings
    next_run_at: datetime | None = Field(description="the next start (UTC); null when disabled")
    last_run_at: datetime | None
    last_campaign_id: int | None
    last_outcome: str | None = Field(description="the campaign it started, or why none was")
    updated_at: datetime | None
