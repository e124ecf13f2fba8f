"""Plain data the rover link shares with the app: its state, mission and track samples."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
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

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ActiveMission:
    """A mission FieldAnt uploaded: its parts and the stops between them."""

    id: int
    parts: list[list[MissionItemSpec]]
    stops: list[Stop]
    running: bool = False
    #: the field's non-drivable ground, for the route guard
    keep_out: KeepOut | None = None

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


@dataclass
class Recording:
    """The track of the running mission, waiting to be written."""

    mission_id: int
    part: int = 0
    pending: list[Sample] = field(default_factory=list)
    advancing: bool = False
    #: the vehicle reported the mission active (or done after being not started): a
    #: short first part can end before anyone looks.
    started: bool = False
    last_state: int = 0
    #: items of the part on the vehicle (its MISSION_CURRENT total), and the times the
    #: rover was put back on its route in this part (`app.rover.guard`)
    total: int = 0
    recoveries: int = 0
    #: times the link turned the rover back onto a leg itself (`MissionPilot._move_on`)
    rejoins: int = 0
    #: the least depth into water or obstacles, and beyond the field's edge, since the
    #: part set off (`MissionPilot._escape_from_here`)
    escape: tuple[float, float] = (0.0, 0.0)
    recovering: bool = False
    #: the last waypoint the link took as passed (`MissionPilot._move_on`): (upload, seq)
    moved_on: tuple[int, int] | None = None
    #: where the rover last set off from and when (monotonic s): a rover that moves no
    #: more while it should drive is stalled (`RoverLink._watchdog`)
    moved_from: tuple[float, float] | None = None
    moved_at: float = field(default_factory=time.monotonic)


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
