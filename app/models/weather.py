from __future__ import annotations

from datetime import date, datetime

from sqlalchemy import JSON, Date, Float, ForeignKey, Integer, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.db import Base, UTCDateTime, utcnow


class WeatherDay(Base):
    """A field's weather on one day: reference ET (given, or FAO-56 Penman-Monteith from
    what the station measured, which is kept) and rain. One row a day: a later upload
    of the same day replaces it."""

    __tablename__ = "weather_day"
    __table_args__ = (UniqueConstraint("field_id", "day", name="uq_weather_field_day"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    field_id: Mapped[int] = mapped_column(ForeignKey("field.id", ondelete="CASCADE"))
    day: Mapped[date] = mapped_column(Date)
    et0_mm: Mapped[float] = mapped_column(Float)
    rain_mm: Mapped[float] = mapped_column(Float, default=0.0)
    #: "given" (ET0 as sent) or "penman-monteith" (computed from the measurements)
    et0_source: Mapped[str] = mapped_column(String(20))
    tmin_c: Mapped[float | None] = mapped_column(Float, nullable=True)
    tmax_c: Mapped[float | None] = mapped_column(Float, nullable=True)
    rh_mean: Mapped[float | None] = mapped_column(Float, nullable=True)
    wind_m_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    solar_mj_m2: Mapped[float | None] = mapped_column(Float, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class HandWater(Base):
    """Water given without the rover (a hose, a can): ``litres`` on each of ``cells``."""

    __tablename__ = "hand_water"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    field_id: Mapped[int] = mapped_column(ForeignKey("field.id", ondelete="CASCADE"), index=True)
    given_at: Mapped[datetime] = mapped_column(UTCDateTime())
    litres_per_cell: Mapped[float] = mapped_column(Float)
    cells: Mapped[list[list[int]]] = mapped_column(JSON)
    note: Mapped[str] = mapped_column(String(200), default="")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
