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
    holding: str | None = Field(description="why the rover stands: refill or spray")
    hold_left_s: float | None
    status_text: str | None = Field(description="the vehicle's last status message")
    lost_for_s: float | None = Field(description="seconds since the rover last answered")
    speed: float | None = Field(description="ground speed, m/s")
    vehicle_mission: int | None = Field(
        description="checksum of the mission the vehicle holds (MISSION_CURRENT's mission_id)"
    )
    phase: str | None = Field(description="the mission's phase (docs/rover.md)")
    time_left_s: float | None = Field(
        description="seconds the running mission's forecast says are left, stops included"
    )
    moved_after_end_m: float | None = Field(
        description="metres the rover moved after its last mission ended (then held)"
    )
    manoeuvre: str | None = Field(
        description="a manoeuvre under way outside a mission, e.g. backing out of a corner"
    )


class RoverHalted(RoverStateRead):
    """The rover's state once stopped, and how it was held."""

    stopped: str = Field(description="hold, or clear when the vehicle would not hold")
