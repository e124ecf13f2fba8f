"""Campaigns: cruises in a row, each planned from what the ones before it recorded."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Annotated

from pydantic import Field, model_validator

from app.limits import LIMITS
from app.schemas.common import Cell, Number, Read, Strict
from app.schemas.plan import PlanOptions


class CampaignPlan(PlanOptions):
    """The plan of each cruise; without ``start`` and ``target`` the campaign chooses."""

    start: Cell | None = None
    target: Cell | None = None


class CampaignDay(Strict):
    """An irrigation day as a campaign: each cruise from where the rover stands into the
    neediest crop the water balance names (`planner.day`), dosed from the balance."""

    working_minutes: Annotated[
        float, Number, Field(gt=0, le=1440, description="no cruise starts after this")
    ] = 240.0


class CampaignCreate(Strict):
    """``cruises`` cruises, each one round planned from the field's history when the one
    before it is recorded (so ``plan.rounds`` is 1 and ``plan.continuation`` "none").

    With ``plan.start`` and ``plan.target`` the cruises go from start to target and back,
    alternately. Without either, each starts where the rover stands and ends across the
    field's largest crop region that no cruise has irrigated and no sensor read, or, once
    there is none, across the largest region of its driest quarter of crop
    (`planner.targets.choose_target`). With ``day``, an irrigation day: ``cruises`` is
    the most it drives; it ends once no crop needs water or its working time is spent."""

    cruises: Annotated[int, Number, Field(ge=1, le=LIMITS.rounds)] = 2
    plan: CampaignPlan = CampaignPlan()
    day: CampaignDay | None = None

    @model_validator(mode="after")
    def _one_round(self) -> CampaignCreate:
        if self.plan.rounds != 1 or self.plan.continuation != "none":
            raise ValueError(
                "a campaign plans one round a cruise and alternates its ends itself: "
                "leave plan.rounds and plan.continuation out"
            )
        if (self.plan.start is None) != (self.plan.target is None):
            raise ValueError(
                "give plan.start and plan.target (the cruises alternate between them) or "
                "neither (each cruise starts where the rover is and ends in the field's "
                "largest unexplored or driest crop)"
            )
        if self.day is not None and self.plan.start is not None:
            raise ValueError(
                "an irrigation day chooses each cruise's ends itself: leave plan.start and "
                "plan.target out"
            )
        return self

    @property
    def chosen_ends(self) -> bool:
        return self.plan.start is None


class CampaignState(StrEnum):
    running = "running"
    complete = "complete"
    failed = "failed"
    cancelled = "cancelled"
    interrupted = "interrupted"
    stopped = "stopped"


class CampaignRead(Read):
    """Where a campaign is: ``done`` cruises recorded of ``cruises``; ``step`` of the
    current one (planning, uploading, starting, driving); ``error`` says which step of
    which cruise failed, or was stopped, and why."""

    id: int
    field_id: int
    cruises: int
    done: int
    state: CampaignState
    step: str | None
    error: str | None
    outcome: str | None = Field(
        default=None, description="how a complete campaign ended: all cruises, or why fewer"
    )
    plan_ids: list[int]
    mission_ids: list[int]
    cancel_requested: bool
    created_at: datetime
    updated_at: datetime
