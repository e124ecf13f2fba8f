from __future__ import annotations

from datetime import datetime, time
from typing import Any

from sqlalchemy import JSON, Boolean, ForeignKey, Integer, String, Text, Time
from sqlalchemy.orm import Mapped, mapped_column

from app.db import Base, UTCDateTime, utcnow


class IrrigationSchedule(Base):
    """A field's daily irrigation: at ``at`` local time (``timezone``) the server starts an
    irrigation-day campaign (``request``, a `CampaignCreate` body) by itself.

    ``last_run_at`` is the scheduled instant last acted on (stored before the campaign
    starts, so a restart never starts one twice), with the campaign it started or why
    none was (``last_outcome``).
    """

    __tablename__ = "irrigation_schedule"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    field_id: Mapped[int] = mapped_column(
        ForeignKey("field.id", ondelete="CASCADE"), unique=True, index=True
    )
    at: Mapped[time] = mapped_column(Time())
    timezone: Mapped[str] = mapped_column(String(64), default="UTC")
    enabled: Mapped[bool] = mapped_column(Boolean, default=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    last_run_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    last_campaign_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    last_outcome: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
