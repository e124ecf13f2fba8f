"""Campaigns: cruises in a row, each planned from what the ones before it recorded."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Annotated

from pydantic import Field, model_validator

from app.limits import LIMITS
from app.schemas.common import Number, Read, Strict
from app.schemas.plan import PlanCreate


class CampaignCreate(Strict):
    """``cruises`` cruises from ``plan.start`` to ``plan.target`` and back, alternately:
    each is one round planned from the field's history when the one before it is
    recorded (so ``plan.rounds`` is 1 and ``plan.continuation`` "none")."""

    cruises: Annotated[int, Number, Field(ge=1, le=LIMITS.rounds)] = 2
    plan: PlanCreate

    @model_validator(mode="after")
    def _one_round(self) -> CampaignCreate:
        if self.plan.rounds != 1 or self.plan.continuation != "none":
            raise ValueError(
                "a campaign plans one round a cruise and alternates its ends itself: "
                "leave plan.rounds and plan.continuation out"
            )
        return self


class CampaignState(StrEnum):
    running = "running"
    complete = "complete"
    failed = "failed"
    cancelled = "cancelled"
    interrupted = "interrupted"


class CampaignRead(Read):
    """Where a campaign is: ``done`` cruises recorded of ``cruises``; ``step`` of the
    current one (planning, uploading, starting, driving); ``error`` says which step of
    which cruise failed and why."""

    id: int
    field_id: int
    cruises: int
    done: int
    state: CampaignState
    step: str | None
    error: str | None
    plan_ids: list[int]
    mission_ids: list[int]
    cancel_requested: bool
    created_at: datetime
    updated_at: datetime
