from __future__ import annotations

from datetime import datetime
from typing import Any

from app.rover.builder import BuiltMission
from app.schemas.common import Strict


class MissionRead(Strict):
    id: int
    field_id: int
    plan_id: int
    round: int
    state: str
    count: int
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
    stops: list[dict[str, Any]]
    forecast: dict[str, Any]
    reason: str | None


class MissionUploaded(MissionRead):
    """The upload result, with what the confirmation dialog shows."""

    distance_m: float
    seconds: float
    litres: float
    verified: bool


class MissionPreview(Strict):
    """What an upload would send and what the rover will do with it."""

    count: int
    waypoints: int
    stops: int
    distance_m: float
    seconds: float
    litres: float
    incursion_m: float
    route: list[list[float]]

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
