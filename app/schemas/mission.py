from __future__ import annotations

from datetime import datetime
from enum import StrEnum

from pydantic import Field

from app.rover.builder import BuiltMission
from app.schemas.common import Cell, LatLon, Read, Strict


class MissionState(StrEnum):
    uploaded = "uploaded"
    running = "running"
    complete = "complete"
    stopped = "stopped"
    interrupted = "interrupted"


class MissionPhase(StrEnum):
    """The rover state machine's phases (`app.rover.machine`, docs/rover.md)."""

    uploaded = "uploaded"
    starting = "starting"
    driving = "driving"
    recovering = "recovering"
    spraying = "spraying"
    refilling = "refilling"
    advancing = "advancing"
    braking = "braking"
    complete = "complete"
    stopped = "stopped"
    interrupted = "interrupted"


class Forecast(Read):
    """What the route model says the rover will do: driven metres, seconds (stops and
    refills included), litres sprayed, and how deep a turn cuts into no-go ground."""

    metres: float
    seconds: float
    litres: float
    incursion_m: float = 0.0


class MissionStop(Read):
    """After part ``part`` the rover stands ``seconds`` (at the pond when ``refill``: the
    first ``refill_s`` of them refilling, pump off, then spraying at ``spray_value`` when
    the refill point is itself a cell to water)."""

    part: int
    seconds: float
    refill: bool
    refill_s: float = 0.0
    spray_value: float | None = None


class MissionRead(Read):
    """A mission: a plan's round, or a transit (``plan_id`` null, ``round`` 0)."""

    id: int
    field_id: int
    plan_id: int | None
    round: int
    state: MissionState
    phase: MissionPhase = Field(
        description="where it is in the rover's state machine (docs/rover.md)"
    )
    count: int = Field(description="mission items on the vehicle")
    waypoints: int
    checksum: str
    rover_url: str
    upload_seconds: float
    uploaded_at: datetime
    started_at: datetime | None
    ended_at: datetime | None
    cruise_id: int | None
    stop_method: str | None
    part_count: int
    stops: list[MissionStop]
    forecast: Forecast
    reason: str | None


class MissionUploaded(MissionRead):
    """The upload result, with what the confirmation dialog shows."""

    distance_m: float
    seconds: float
    litres: float
    verified: bool


class MissionPreview(Read):
    """What an upload would send and what the rover will do with it."""

    count: int
    waypoints: int
    stops: int
    distance_m: float
    seconds: float
    litres: float
    incursion_m: float
    route: list[LatLon] = Field(description="[lat, lon] of every waypoint")

    @classmethod
    def of(cls, built: BuiltMission) -> MissionPreview:
        f = built.forecast()
        route = [[it.x / 1e7, it.y / 1e7] for it in built.items if it.command == 16]
        return cls(
            count=len(built.items),
            waypoints=built.waypoints,
            stops=len(built.stops),
            distance_m=f["metres"],
            seconds=f["seconds"],
            litres=f["litres"],
            incursion_m=f["incursion_m"],
            route=route,
        )


class TransitCreate(Strict):
    """Drive the rover to ``to`` (a drivable cell of the field), pump off, on the shortest
    way it can drive from where it stands."""

    to: Cell
