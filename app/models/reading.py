from __future__ import annotations

from datetime import datetime

from sqlalchemy import Float, ForeignKey, Index, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from app.db import Base, UTCDateTime, utcnow


class Reading(Base):
    """One sensor reading, stored as measured and as the drought index of its cell.

    A rover's sensor reads many times per cell: a cruise stores one reading per cell, the
    mean of ``samples`` readings, at the time of the last.
    """

    __tablename__ = "reading"
    __table_args__ = (
        Index("ix_reading_field_time", "field_id", "measured_at"),
        # Each sensor's newest reading is one seek (`services.readings.latest_per_sensor`).
        Index("ix_reading_field_sensor_time", "field_id", "sensor_id", "measured_at", "id"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    field_id: Mapped[int] = mapped_column(ForeignKey("field.id", ondelete="CASCADE"))
    cruise_id: Mapped[int | None] = mapped_column(
        ForeignKey("cruise.id", ondelete="CASCADE"), nullable=True
    )
    sensor_id: Mapped[str] = mapped_column(String(100))
    measured_at: Mapped[datetime] = mapped_column(UTCDateTime())
    lat: Mapped[float] = mapped_column(Float)
    lon: Mapped[float] = mapped_column(Float)
    row: Mapped[int] = mapped_column(Integer)
    col: Mapped[int] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(20))
    value: Mapped[float] = mapped_column(Float)
    drought: Mapped[float] = mapped_column(Float)
    samples: Mapped[int] = mapped_column(Integer, default=1)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
