from __future__ import annotations

from typing import Annotated

from pydantic import Field

from app.schemas.common import Read


class RoverStateRead(Read):
    """What FieldAnt knows of the rover: every key always present, null until known."""

    url: str | None = Field(description="the MAVLink address the link listens on")
    connected: bool
    error: str | None
    lat: float | None
    lon: float | None
    heading: float | None = Field(description="degrees clockwise from north")
    armed: bool | None
    mode: str | None = Field(description="PX4 flight mode, e.g. MISSION, HOLD")
    battery: float | None = Field(description="remaining, 0..1")
    home: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        description="[lat, lon]"
    )
    pump: float | None = Field(description="pump flow, 0..1")
    drought: float | None = Field(description="the rover's drought sensor, 0..1")
    mission_id: int | None
    recording: bool
    mission_current: int | None
    mission_total: int | None
    mission_state: str | None
    part: int | None
    parts: int | None
    holding: str | None = Field(description="why the rover stands: refill or dwell")
    hold_left_s: float | None
    status_text: str | None = Field(description="the vehicle's last status message")
    lost_for_s: float | None = Field(description="seconds since the rover last answered")
