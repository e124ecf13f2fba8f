from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Float, ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.db import Base, UTCDateTime, utcnow

UPLOADED, RUNNING, COMPLETE, STOPPED, INTERRUPTED = (
    "uploaded",
    "running",
    "complete",
    "stopped",
    "interrupted",
)
ENDED = (COMPLETE, STOPPED, INTERRUPTED)


class Mission(Base):
    """A plan round uploaded to the rover and verified by read-back, or a transit (no
    plan, round 0): the rover driven to a cell with the pump off.

    ``state``: uploaded, running, complete, stopped or interrupted; ``phase`` says more
    (starting, driving, spraying, refilling, ...: `app.rover.machine`). ``stops`` are the holds
    the ground station makes (`app.rover.builder.Stop`); ``forecast`` is what the route
    model says the rover will do (metres, seconds, litres).
    """

    __tablename__ = "mission"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    field_id: Mapped[int] = mapped_column(ForeignKey("field.id", ondelete="CASCADE"), index=True)
    plan_id: Mapped[int | None] = mapped_column(
        ForeignKey("plan.id", ondelete="CASCADE"), index=True, nullable=True
    )
    round: Mapped[int] = mapped_column(Integer)
    state: Mapped[str] = mapped_column(String(20))
    items: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    count: Mapped[int] = mapped_column(Integer)
    waypoints: Mapped[int] = mapped_column(Integer)
    checksum: Mapped[str] = mapped_column(String(16))
    rover_url: Mapped[str] = mapped_column(String(200))
    upload_seconds: Mapped[float] = mapped_column(Float)
    uploaded_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    ended_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    cruise_id: Mapped[int | None] = mapped_column(
        ForeignKey("cruise.id", ondelete="SET NULL"), nullable=True
    )
    stop_method: Mapped[str | None] = mapped_column(Text, nullable=True)
    parts: Mapped[list[list[dict[str, Any]]]] = mapped_column(JSON, default=list)
    stops: Mapped[list[dict[str, Any]]] = mapped_column(JSON, default=list)
    forecast: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    reason: Mapped[str | None] = mapped_column(Text, nullable=True)
    #: the rover state machine's phase (`app.rover.machine.Phase`) and where the mission
    #: is (`app.rover.pilot.MissionPilot._save`): part, item, a stop's seconds left
    phase: Mapped[str] = mapped_column(String(20), default="uploaded", server_default="uploaded")
    progress: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)

    @property
    def part_count(self) -> int:
        return len(self.parts)


class MissionSample(Base):
    """One point of a mission's driven track, written while the rover drives.

    ``flow`` is the pump's share of full flow read back from the vehicle; ``drought`` the
    rover sensor's reading taken there, when the sample is a reading.
    """

    __tablename__ = "mission_sample"
    __table_args__ = (Index("ix_mission_sample_mission_t", "mission_id", "t"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    mission_id: Mapped[int] = mapped_column(ForeignKey("mission.id", ondelete="CASCADE"))
    t: Mapped[float] = mapped_column(Float)
    lat: Mapped[float] = mapped_column(Float)
    lon: Mapped[float] = mapped_column(Float)
    flow: Mapped[float] = mapped_column(Float)
    drought: Mapped[float | None] = mapped_column(Float, nullable=True)
