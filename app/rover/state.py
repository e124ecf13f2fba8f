"""Plain data the rover package shares with the app: its state, mission and track samples."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from app.rover.builder import Stop
from app.rover.guard import KeepOut
from app.rover.protocol import MissionItemSpec

# MAVLink MISSION_STATE (in MISSION_CURRENT)
MISSION_STATES = {
    0: "unknown",
    1: "no_mission",
    2: "not_started",
    3: "active",
    4: "paused",
    5: "complete",
}


@dataclass
class RoverState:
    """What FieldAnt knows of the rover; every field is present, None until known."""

    url: str | None = None
    connected: bool = False
    error: str | None = None
    lat: float | None = None
    lon: float | None = None
    heading: float | None = None
    armed: bool | None = None
    mode: str | None = None
    battery: float | None = None
    home: list[float] | None = None
    pump: float | None = None
    drought: float | None = None
    mission_id: int | None = None
    recording: bool = False
    mission_current: int | None = None
    mission_total: int | None = None
    mission_state: str | None = None
    part: int | None = None
    parts: int | None = None
    holding: str | None = None
    hold_left_s: float | None = None
    status_text: str | None = None
    lost_for_s: float | None = None
    speed: float | None = None
    #: the checksum (MISSION_CURRENT mission_id) of the mission the vehicle holds
    vehicle_mission: int | None = None
    #: the mission's phase (`app.rover.machine.Phase`) and the seconds its forecast says
    #: are left
    phase: str | None = None
    time_left_s: float | None = None
    #: metres the rover moved after its last mission ended (watched for a while after)
    moved_after_end_m: float | None = None
    #: a manoeuvre under way outside a mission (backing out of a corner)
    manoeuvre: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ActiveMission:
    """A mission FieldAnt uploaded: its parts and the stops between them."""

    id: int
    parts: list[list[MissionItemSpec]]
    stops: list[Stop]
    #: the phase it was left in (`app.rover.machine.Phase`): a restarted server takes it
    #: up from there
    phase: str = "uploaded"
    #: the field's non-drivable ground, for the route guard
    keep_out: KeepOut | None = None
    #: the forecast's seconds (stops included), for the time left
    seconds: float | None = None
    #: where it was left, as the pilot last stored it (`app.rover.pilot.Progress`)
    progress: dict[str, Any] | None = None

    def stop_after(self, part: int) -> Stop | None:
        return next((s for s in self.stops if s.part == part), None)


@dataclass(frozen=True)
class Sample:
    """One point of a driven track: time (Unix s), position, pump flow, sensor reading."""

    t: float
    lat: float
    lon: float
    flow: float
    drought: float | None = None


def real_position(lat: float, lon: float) -> bool:
    """Whether a reported position is a real one (not NaN, not INT32_MIN / 1e7, in range).

    PX4 sends INT32_MAX or INT32_MIN (x 1e-7 = -214.7483648 degrees) when its estimate is
    invalid; MAVSDK passes NaN through.
    """
    if not (math.isfinite(lat) and math.isfinite(lon)):
        return False
    if abs(lat) > 90 or abs(lon) > 180:
        return False
    return not (lat == 0.0 and lon == 0.0)
