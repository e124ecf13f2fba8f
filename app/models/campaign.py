from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Boolean, ForeignKey, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.db import Base, UTCDateTime, utcnow

RUNNING, COMPLETE, FAILED, CANCELLED, INTERRUPTED, STOPPED = (
    "running",
    "complete",
    "failed",
    "cancelled",
    "interrupted",
    "stopped",
)
FINAL = (COMPLETE, FAILED, CANCELLED, INTERRUPTED, STOPPED)


class Campaign(Base):
    """Cruises in a row: plan one round, upload it, drive it, record it, repeat.

    ``request`` holds what every cruise is planned with; cruise ``k`` (from 0) runs from
    the request's start to its target when ``k`` is even and back when it is odd, so
    each sets off where the last one ended. ``step`` is where the current cruise is
    (planning, uploading, starting, driving); ``plan_ids`` and ``mission_ids`` grow by
    one a cruise. An irrigation day (``request["day"]``) plans each cruise from the
    rover into the crop the water balance says needs water, until none is left, the
    working time is spent, or ``cruises`` are driven; ``outcome`` says which.
    """

    __tablename__ = "campaign"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    field_id: Mapped[int] = mapped_column(ForeignKey("field.id", ondelete="CASCADE"), index=True)
    cruises: Mapped[int] = mapped_column(Integer)
    done: Mapped[int] = mapped_column(Integer, default=0)
    state: Mapped[str] = mapped_column(String(20), default=RUNNING)
    step: Mapped[str | None] = mapped_column(String(20), nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    outcome: Mapped[str | None] = mapped_column(Text, nullable=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    plan_ids: Mapped[list[int]] = mapped_column(JSON, default=list)
    mission_ids: Mapped[list[int]] = mapped_column(JSON, default=list)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
