from __future__ import annotations

from datetime import datetime
from enum import StrEnum

from app.schemas.common import Read


class JobState(StrEnum):
    queued = "queued"
    running = "running"
    done = "done"
    failed = "failed"
    cancelled = "cancelled"


class JobRead(Read):
    """A background job: a plan's (``done`` of ``total`` iterations, all rounds) or a
    season's (``done`` of ``total`` simulated days, all algorithms)."""

    id: int
    plan_id: int | None
    season_id: int | None
    state: JobState
    done: int
    total: int
    best_length: float | None
    error: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
