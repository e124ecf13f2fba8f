"""A plan round becomes missions a PX4 rover really executes (see docs/rover.md).

The round's irrigation steps become a drivable route (`planner.route.plan_route`, with the
vehicle's own parameters and the heading it faces at upload): straight legs, Dubins
curves where it must turn round, and stops. A PX4 rover stands still only at the end of
a mission (it orbits its waypoint during NAV_DELAY, and HOLD engaged on the move makes it
circle back), so the route is cut into parts that end at its stops. Each part holds

* DO_CHANGE_SPEED to the cruise speed (a PX4 rover cannot start much slower);
* a NAV_WAYPOINT (frame 6) per route point, and before each leg whose pump flow differs
  a DO_SET_ACTUATOR (frame 2) with the flow as the actuator value (``off`` .. ``on``);
  the first waypoint is not where the rover stands but `LEAD_IN_M` ahead of it on the
  first leg (`set_off_from`);
* after its last waypoint, the pump as the stop wants it (full flow to spray standing,
  off to refill), or off at the end of the route.

The ground station waits out each stop and then uploads and starts the next part
(`BuiltMission.stops` says how long). No TAKEOFF, LAND, DO_SET_SERVO or DO_SET_RELAY ever
(PX4 rovers refuse or misbehave on them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.rover.geo import frame_near
from app.rover.protocol import (
    DO_CHANGE_SPEED,
    DO_SET_ACTUATOR,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_MISSION,
    NAV_WAYPOINT,
    MissionItemSpec,
)
from planner import (
    ACTIONS,
    CrampedStartError,
    FieldGrid,
    GeoReference,
    IrrigationPlan,
    PlannerError,
    irrigation_plan,
)
from planner.route import Route, RouteParams, plan_route
from planner.vehicle import Vehicle

NAN = math.nan
LEAD_IN_M = 0.4


@dataclass(frozen=True)
class MissionSettings:
    """How the rover's pump is wired and how many items it holds."""

    pump_actuator_index: int = 0
    pump_on: float = 1.0
    pump_off: float = -1.0
    capacity: int = 2000
    acceptance_radius_m: float = 0.5

    def pump_value(self, flow: float) -> float:
        """The actuator value that runs the pump at ``flow`` (0..1) of its full flow."""
        return round(self.pump_off + flow * (self.pump_on - self.pump_off), 4)


@dataclass(frozen=True)
class Stop:
    """After part ``part`` of the mission the rover stands ``seconds`` (pump as the part
    left it). A ``refill`` stop begins with ``refill_s`` seconds of refilling, pump off
    (all of it when ``spray_value`` is None); a refill point that is itself a cell to
    water then sprays the rest with the pump at ``spray_value`` (the actuator's)."""

    part: int
    seconds: float
    refill: bool
    refill_s: float = 0.0
    spray_value: float | None = None

    @property
    def segments(self) -> list[tuple[str, float, float | None]]:
        """What the rover does standing, in order: (refill or spray, seconds, the pump's
        actuator value to set first, None: as the part left it)."""
        if not self.refill:
            return [("spray", self.seconds, None)]
        refill = self.refill_s or self.seconds  # stops stored before refill_s: all refill
        if self.spray_value is None or refill >= self.seconds:
            return [("refill", self.seconds, None)]
        return [("refill", refill, None), ("spray", self.seconds - refill, self.spray_value)]

    def as_dict(self) -> dict[str, Any]:
        return {
            "part": self.part,
            "seconds": self.seconds,
            "refill": self.refill,
            "refill_s": self.refill_s,
            "spray_value": self.spray_value,
        }


@dataclass(frozen=True)
class BuiltMission:
    parts: list[list[MissionItemSpec]]
    stops: list[Stop]
    route: Route
    litres: float

    @property
    def items(self) -> list[MissionItemSpec]:
        """Every part's items in one numbered list (the record, and mission files)."""
        flat = [it for part in self.parts for it in part]
        return [
            MissionItemSpec(**{**it.as_dict(), "seq": k, "current": int(k == 0)})
            for k, it in enumerate(flat)
        ]

    def starting_at(self, lat: float, lon: float) -> BuiltMission:
        """The mission with its first part setting off from where the rover stands."""
        first = set_off_from(self.parts[0], lat, lon)
        return replace(self, parts=[first, *self.parts[1:]])

    @property
    def waypoints(self) -> int:
        return sum(1 for it in self.items if it.command == NAV_WAYPOINT)

    def forecast(self) -> dict[str, float]:
        """What the rover will do: metres, seconds (stops included) and litres sprayed."""
        return {
            "metres": round(self.route.metres, 2),
            "seconds": round(self.route.seconds, 1),
            "litres": round(self.litres, 3),
            "incursion_m": round(self.route.incursion, 3),
        }


class MissionError(ValueError):
    """The round cannot become a valid mission; the message says why."""


class CrampedStart(MissionError):
    """The rover faces away from the route with no room to turn onto it where it stands
    (`planner.CrampedStartError`): backing out may make the room."""


def set_off_from(part: list[MissionItemSpec], lat: float, lon: float) -> list[MissionItemSpec]:
    """The part with its first waypoint `LEAD_IN_M` from ``lat, lon`` towards its second.

    PX4 takes the leg into a mission's first waypoint from where the rover stands and
    accepts a waypoint inside a radius that grows as the turn it starts gets sharper
    (`planner.vehicle.acceptance_radius`); its navigator checks the next waypoint against
    the radius of the one just reached until the rover's controller has sent the new one.
    A first waypoint on the rover makes that turn noise: in SITL it was accepted 2.8 m
    wide, and with it every waypoint within 2.8 m of the start, which cut the test
    field's start loop and sent the rover off the field (1 run in 6). A point on the
    first leg, inside NAV_ACC_RAD of the rover, is reached at once as a straight-on
    waypoint (0.5 m), and the first leg runs from it.
    """
    k = next((i for i, it in enumerate(part) if it.command == NAV_WAYPOINT), None)
    if k is None:
        return part
    toward = next((it for it in part[k + 1 :] if it.command == NAV_WAYPOINT), None)
    at = (lat, lon)
    if toward is not None:
        frame = frame_near(lat, lon)
        n0, e0 = frame.point(lat, lon)
        n1, e1 = frame.point(toward.x / 1e7, toward.y / 1e7)
        leg = math.hypot(n1 - n0, e1 - e0)
        if leg > 1e-6:
            ahead = min(LEAD_IN_M, leg / 2) / leg
            at = frame.geo(n0 + (n1 - n0) * ahead, e0 + (e1 - e0) * ahead)
    first = replace(part[k], x=round(at[0] * 1e7), y=round(at[1] * 1e7))
    return [*part[:k], first, *part[k + 1 :]]


def irrigation_of(result: dict[str, Any]) -> IrrigationPlan:
    """The planner's irrigation plan back from a stored round result."""
    steps = result["irrigation"]
    if not steps:
        raise MissionError("the round has no irrigation steps")
    action = {name: k for k, name in enumerate(ACTIONS)}
    return IrrigationPlan(
        cells=np.array([[s["row"], s["col"]] for s in steps], dtype=np.int64),
        metres=np.array([s["metres"] for s in steps], dtype=np.float64),
        litres=np.array([s["litres"] for s in steps], dtype=np.float64),
        flow=np.array([s["flow"] for s in steps], dtype=np.float64),
        dwell=np.array([s["dwell"] for s in steps], dtype=np.float64),
        action=np.array([action[s["action"]] for s in steps], dtype=np.int64),
        uniform_litres=float(result.get("uniform_litres", 0.0)),
        refills=int(result.get("refills", 0)),
        shortfall_litres=float(result.get("shortfall_litres", 0.0)),
        speed=float(result.get("speed", 1.0)),
    )


def build_mission(
    field: FieldGrid,
    georef: GeoReference,
    result: dict[str, Any],
    settings: MissionSettings,
    *,
    vehicle: Vehicle,
    pump_l_per_s: float,
    heading_deg: float | None = None,
    route_params: RouteParams | None = None,
    start_at: tuple[float, float] | None = None,
) -> BuiltMission:
    """The mission for a stored round result; ``heading_deg`` is the rover's, from north,
    and ``start_at`` its latitude and longitude when it stands away from the round's
    first cell (the route then sets off from there).

    Raises
    ------
    CrampedStart
        When the rover has no room to turn onto the route where it stands.
    MissionError
        When the route cannot be driven or the mission would not fit the vehicle.
    """
    route = _routed(
        field, georef, irrigation_of(result), vehicle, heading_deg, route_params, start_at
    )
    return mission_of_route(route, georef, settings, speed=vehicle.speed, pump_l_per_s=pump_l_per_s)


def _routed(
    field: FieldGrid,
    georef: GeoReference,
    water: IrrigationPlan,
    vehicle: Vehicle,
    heading_deg: float | None,
    route_params: RouteParams | None,
    start_at: tuple[float, float] | None = None,
) -> Route:
    """The route the vehicle drives for ``water``, from a rover facing ``heading_deg``
    (degrees from north; the field may be rotated) at ``start_at`` (lat, lon; None: on
    the first cell)."""
    heading = None
    if heading_deg is not None and math.isfinite(heading_deg):
        heading = math.radians(heading_deg - georef.rotation)
    at = None
    if start_at is not None:
        r, c = georef.latlon_to_grid([start_at[0]], [start_at[1]])
        at = (float(r[0]) - 0.5, float(c[0]) - 0.5)  # cell-centre coordinates
    try:
        return plan_route(
            field, water, vehicle=vehicle, heading=heading, params=route_params, start_at=at
        )
    except CrampedStartError as exc:
        raise CrampedStart(str(exc)) from None
    except PlannerError as exc:
        raise MissionError(str(exc)) from None


def transit_mission(
    field: FieldGrid,
    georef: GeoReference,
    path: NDArray[np.int64],
    settings: MissionSettings,
    *,
    vehicle: Vehicle,
    heading_deg: float | None = None,
    route_params: RouteParams | None = None,
    start_at: tuple[float, float] | None = None,
) -> BuiltMission:
    """The mission that drives ``path`` (cells) with the pump off: the route builder's
    turns and legs, no spraying, no stops (``start_at`` as for `build_mission`).

    Raises
    ------
    CrampedStart
        When the rover has no room to turn onto the route where it stands.
    MissionError
        When the route cannot be driven or the mission would not fit the vehicle.
    """
    dry = irrigation_plan(field, path, np.zeros(field.shape), spray_radius=0)
    route = _routed(field, georef, dry, vehicle, heading_deg, route_params, start_at)
    return mission_of_route(route, georef, settings, speed=vehicle.speed, pump_l_per_s=0.0)


def mission_of_route(
    route: Route,
    georef: GeoReference,
    settings: MissionSettings,
    *,
    speed: float,
    pump_l_per_s: float,
) -> BuiltMission:
    """The mission that drives ``route`` (`planner.route`): one part per stop.

    Raises
    ------
    MissionError
        When a point is off the globe or a part would not fit the vehicle.
    """
    lat, lon = georef.cell_to_latlon(route.points[:, 0], route.points[:, 1])
    for value, name, limit in ((lat, "latitude", 90), (lon, "longitude", 180)):
        bad = ~np.isfinite(value) | (np.abs(value) > limit)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise MissionError(f"route point {k} has {name} {value[k]}, out of range")
    stops_at = [int(k) for k in np.flatnonzero(route.hold > 0)]
    bounds = sorted({*stops_at, len(route.points) - 1})
    parts: list[list[MissionItemSpec]] = []
    stops: list[Stop] = []
    begin = 0
    for end in bounds:
        part = _part(route, begin, end, lat, lon, settings, speed)
        if len(part) > settings.capacity:
            raise MissionError(
                f"part {len(parts) + 1} of the mission has {len(part)} items, more than the "
                f"vehicle's capacity of {settings.capacity}"
            )
        if route.hold[end] > 0:
            hold, refill = float(route.hold[end]), float(route.refill[end])
            sprays = route.hold_flow[end] > 0 and refill < hold
            stops.append(
                Stop(
                    len(parts),
                    round(hold, 2),
                    refill > 0,
                    round(refill, 2),
                    settings.pump_value(float(route.hold_flow[end])) if refill and sprays else None,
                )
            )
        parts.append(part)
        begin = end
    return BuiltMission(parts, stops, route, route.litres(pump_l_per_s))


def _part(
    route: Route,
    begin: int,
    end: int,
    lat: NDArray[np.float64],
    lon: NDArray[np.float64],
    settings: MissionSettings,
    speed: float,
) -> list[MissionItemSpec]:
    """Items of the part from route point ``begin`` to the stop (or end) at ``end``."""
    idx = float(settings.pump_actuator_index)
    off = settings.pump_value(0.0)
    raw: list[tuple[int, int, tuple[float, float, float, float], int, int, float]] = []

    def do(command: int, params: tuple[float, float, float, float]) -> None:
        raw.append(
            (command, FRAME_MISSION, params, 0, 0, idx if command == DO_SET_ACTUATOR else 0.0)
        )

    do(DO_CHANGE_SPEED, (1.0, speed, -1.0, 0.0))  # 1 = ground speed
    pump: float | None = None
    for k in range(begin, end + 1):
        flow = settings.pump_value(float(route.flow[k])) if k > begin else off
        if flow != pump:
            do(DO_SET_ACTUATOR, (flow, NAN, NAN, NAN))
            pump = flow
        raw.append(
            (
                NAV_WAYPOINT,
                FRAME_GLOBAL_RELATIVE_ALT_INT,
                (0.0, settings.acceptance_radius_m, 0.0, NAN),
                round(float(lat[k]) * 1e7),
                round(float(lon[k]) * 1e7),
                0.0,
            )
        )
    # Standing, the pump as the stop begins: off for a refill (a refill point's own
    # water follows it: the ground station switches the pump on then, `Stop.segments`).
    held = float(route.hold[end]) > 0 and float(route.refill[end]) == 0
    standing = settings.pump_value(float(route.hold_flow[end])) if held else off
    do(DO_SET_ACTUATOR, (standing, NAN, NAN, NAN))
    items = [
        MissionItemSpec(seq, frame, command, int(seq == 0), 1, *params, x, y, z)
        for seq, (command, frame, params, x, y, z) in enumerate(raw)
    ]
    return set_off_from(items, float(lat[begin]), float(lon[begin]))


def waypoints(items: list[MissionItemSpec]) -> list[MissionItemSpec]:
    return [it for it in items if it.command == NAV_WAYPOINT]
