from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, Integer
from sqlalchemy.orm import Mapped, mapped_column

from app.db import Base, UTCDateTime, utcnow


class Season(Base):
    """A simulated season on a field (`planner.season`), run as a background job.

    ``request`` is what was asked (days, algorithms, seed, start, target, colony);
    ``result`` maps each algorithm to its days (`planner.season.SeasonDay` as a dict)
    once its job is done. Its state is its job's.
    """

    __tablename__ = "season"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    field_id: Mapped[int] = mapped_column(ForeignKey("field.id", ondelete="CASCADE"), index=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
