from __future__ import annotations

from datetime import datetime

from sqlalchemy import Boolean, Float, Integer, String, Text, true
from sqlalchemy.orm import Mapped, mapped_column

from app.db import Base, UTCDateTime, utcnow


class Field(Base):
    """A field map: terrain in the text format, cell size, geo-reference and soil."""

    __tablename__ = "field"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    rows: Mapped[int] = mapped_column(Integer)
    cols: Mapped[int] = mapped_column(Integer)
    terrain: Mapped[str] = mapped_column(Text)
    cell_size: Mapped[float] = mapped_column(Float)
    lat: Mapped[float] = mapped_column(Float)
    lon: Mapped[float] = mapped_column(Float)
    rotation: Mapped[float] = mapped_column(Float, default=0.0)
    field_capacity: Mapped[float] = mapped_column(Float, default=35.0)
    wilting_point: Mapped[float] = mapped_column(Float, default=12.0)
    #: drought index the soil gains a day without water: ages readings for the dose, and
    #: the water balance's crop water use on days without weather (`services.balance`)
    dry_rate_per_day: Mapped[float] = mapped_column(Float, default=0.05, server_default="0.05")
    #: FAO-56's root zone (`planner.balance.SoilWater`): total available water in mm (a
    #: unit of drought takes ``taw_mm / irrigation_efficiency`` litres a square metre),
    #: the root depth it was computed from (null: given as such), the crop coefficient
    #: and the drought index where stress begins
    taw_mm: Mapped[float] = mapped_column(Float, default=1.0, server_default="1.0")
    root_depth_m: Mapped[float | None] = mapped_column(Float, nullable=True)
    crop_kc: Mapped[float] = mapped_column(Float, default=1.0, server_default="1.0")
    stress_p: Mapped[float] = mapped_column(Float, default=0.5, server_default="0.5")
    irrigation_efficiency: Mapped[float] = mapped_column(
        Float, default=1.0, server_default="1.0"
    )
    #: counts edits of what plans depend on (cell size, corner, rotation, soil): a plan
    #: records the revision it was made for (`services.fields.update`)
    revision: Mapped[int] = mapped_column(Integer, default=1, server_default="1")
    #: whether the corner was given; false: the field sits at the demo location
    located: Mapped[bool] = mapped_column(Boolean, default=True, server_default=true())
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
