"""Keeping a PX4 rover on its route: how far it strayed, and the rest of a part to resend.

PX4's rover (SIH Ackermann, SITL) sometimes overshoots a waypoint outside its acceptance
radius and then drives straight on for good (a farm run ended 390 m off the field, an
orchard run drove through the pond). The link watches the distance from the rover to
the part it drives, how deep it is inside water or obstacles and how far beyond the
field's edge (`KeepOut`); past any limit it holds the rover and sends the rest of the part
again, starting where the rover stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from app.rover.builder import set_off_from
from app.rover.geo import LocalFrame, frame_near
from app.rover.protocol import (
    DO_CHANGE_SPEED,
    DO_SET_ACTUATOR,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    NAV_WAYPOINT,
    MissionItemSpec,
)
from planner import FieldGrid, GeoReference
from planner.clearance import beyond_edge, clearance_at
from planner.dubins import Curve, words
from planner.vehicle import State, Vehicle, acceptance_radius, step


@dataclass(frozen=True)
class KeepOut:
    """Where the rover must not go: water and obstacles, and more than ``edge_m`` metres
    beyond the field's edge.

    The map's edge is not a wall: past it lies a headland, a track or the next field, and
    a forward-only rover that turns back at the edge (1.5 m turns) goes past it. A farm
    run was ended by holding at the edge: the rover stood 0.7 m past it facing out, and
    every turn back went deeper. A fence or a ditch at the edge belongs on the map.
    """

    field: FieldGrid
    georef: GeoReference
    edge_m: float = 1.5

    def depth(self, lat: float, lon: float) -> float:
        """Metres inside water or obstacles at ``lat, lon`` (0 elsewhere)."""
        return max(-float(self._hazard_clearance(np.array([lat]), np.array([lon])).min()), 0.0)

    def beyond(self, lat: float, lon: float) -> float:
        """Metres beyond the field's edge at ``lat, lon`` (0 inside it)."""
        r, c = self._cells(np.array([lat]), np.array([lon]))
        return float(beyond_edge(self.field, r, c)[0])

    def deepest(self, lat: NDArray[np.float64], lon: NDArray[np.float64]) -> float:
        """How far (metres) the worst of the points ``lat, lon`` is into water or
        obstacles, or beyond ``edge_m`` past the field's edge (0 when none is)."""
        return max(-self.least_clearance(lat, lon), 0.0)

    def least_clearance(self, lat: NDArray[np.float64], lon: NDArray[np.float64]) -> float:
        """The least clearance (metres, negative inside) of the points ``lat, lon`` from
        water, obstacles and the line ``edge_m`` beyond the field's edge."""
        clear = clearance_at(self.field, *self._cells(lat, lon), edge_m=self.edge_m)
        return float(clear.min(initial=np.inf))

    def _hazard_clearance(
        self, lat: NDArray[np.float64], lon: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return clearance_at(self.field, *self._cells(lat, lon), edge=False)

    def _cells(
        self, lat: NDArray[np.float64], lon: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Cell-centre coordinates (`planner.clearance`) of ``lat, lon``."""
        r, c = self.georef.latlon_to_grid(lat, lon)
        return np.asarray(r, dtype=np.float64) - 0.5, np.asarray(c, dtype=np.float64) - 0.5


def _frame(lat: float, lon: float) -> _Frame:
    return _Frame(LocalFrame(lat, lon))


@dataclass(frozen=True)
class _Frame:
    """Metres north and east of a point (`app.rover.geo.LocalFrame` about it)."""

    local: LocalFrame

    def of(self, it: MissionItemSpec) -> tuple[float, float]:
        """An item's position in the frame."""
        return self.local.point(it.x / 1e7, it.y / 1e7)

    def latlon(self, ne: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Latitudes and longitudes of ``(k, 2)`` north, east metres."""
        return self.local.to_geo(ne[:, 0], ne[:, 1])


def _about(lat: float, lon: float, items: list[MissionItemSpec]) -> NDArray[np.float64]:
    """``(k, 2)`` north, east metres of the items from ``lat, lon`` (a cached frame near
    the point: this runs for every position the rover reports)."""
    frame = frame_near(lat, lon)
    here = np.array(frame.point(lat, lon), dtype=np.float64)
    north, east = frame.to_local([it.x / 1e7 for it in items], [it.y / 1e7 for it in items])
    out: NDArray[np.float64] = np.stack([north, east], axis=1) - here
    return out


def distance_to_route(lat: float, lon: float, items: list[MissionItemSpec]) -> float:
    """Metres from ``lat, lon`` to the polyline of the items' waypoints (inf without any)."""
    wps = [it for it in items if it.command == NAV_WAYPOINT]
    if not wps:
        return math.inf
    pts = _about(lat, lon, wps)
    if len(pts) == 1:
        return float(np.hypot(*pts[0]))
    a, b = pts[:-1], pts[1:]
    ab = b - a
    length2 = np.maximum((ab**2).sum(axis=1), 1e-12)
    t = np.clip(-(a * ab).sum(axis=1) / length2, 0.0, 1.0)  # the point is the origin
    nearest = a + ab * t[:, None]
    return float(np.hypot(nearest[:, 0], nearest[:, 1]).min())


def past_waypoint(items: list[MissionItemSpec], seq: int, lat: float, lon: float) -> float | None:
    """How far (metres) ``lat, lon`` lies beyond waypoint ``seq`` along the leg into it.

    None when item ``seq`` is not a waypoint with a leg into it (the first waypoint of a
    part is where the rover sets off).

    PX4 (the SITL build, PX4 main of August 2025) accepts a waypoint only inside its
    acceptance radius; a rover that passes one wider (it cut the corner before, or set
    off facing away) circles back to it, or, once more than the pure-pursuit lookahead
    beyond it, follows the leg's extension for good. ArduPilot and later PX4 take a
    waypoint as passed once the rover crosses the line through it square to the leg;
    the pilot does that for PX4 (`app.rover.keeper`). The last waypoint of a part is a
    stop PX4 brakes onto, and usually stops 0.2-0.5 m short of; once in SITL it came in
    on a 45-degree turn 0.95 m before the stop, missed it and drove straight on."""
    nav = [k for k, it in enumerate(items) if it.command == NAV_WAYPOINT]
    if seq not in nav or nav.index(seq) == 0:
        return None
    prev, wp = _about(lat, lon, [items[nav[nav.index(seq) - 1]], items[seq]])
    leg = wp - prev
    length = math.hypot(*leg)
    if length < 1e-6:
        return None
    here = -wp  # the rover is the origin
    return float(here[0] * leg[0] + here[1] * leg[1]) / length


def clearance_onto_next_leg(
    items: list[MissionItemSpec],
    seq: int,
    lat: float,
    lon: float,
    heading_deg: float,
    keep_out: KeepOut,
    vehicle: Vehicle | None = None,
) -> float:
    """The least clearance (metres; negative: how deep into no-go ground) of the way the
    rover would drive from ``lat, lon``, facing ``heading_deg``, onto the leg from
    waypoint ``seq`` to the next waypoint and along it to that waypoint, once it is
    moved on past ``seq`` (`past_waypoint`). inf when no waypoint follows ``seq``.

    PX4 steers by pure pursuit at the leg from where it is: from a waypoint passed 1 m
    wide, that cut across a tree's corner in a farm run (the guard held the rover 0.3 m
    into the tree, and it braked on to 0.44 m). The way is `planner.vehicle`'s model of
    PX4, at the speed then in force."""
    nav = [k for k, it in enumerate(items) if it.command == NAV_WAYPOINT]
    after = [k for k in nav if k > seq]
    if seq not in nav or not after:
        return math.inf
    v = vehicle or Vehicle()
    speed_item = next(
        (it for it in reversed(items[: after[0]]) if it.command == DO_CHANGE_SPEED), None
    )
    speed = speed_item.param2 if speed_item is not None and speed_item.param2 > 0 else v.speed
    frame = _frame(lat, lon)
    start, target = frame.of(items[seq]), frame.of(items[after[0]])
    beyond = frame.of(items[after[1]]) if len(after) > 1 else None
    radius = acceptance_radius(v, start, target, beyond)
    state = State(0.0, 0.0, math.radians(heading_deg), speed)
    dt = 0.05
    far = math.hypot(*target) + math.hypot(*start)
    way = [(0.0, 0.0)]
    for _ in range(int((3 * far / max(speed, 0.1) + 5.0) / dt)):
        step(v, state, target=target, leg_start=start, target_speed=speed, dt=dt)
        way.append((state.north, state.east))
        if math.hypot(target[0] - state.north, target[1] - state.east) <= radius:
            break
    return keep_out.least_clearance(*frame.latlon(np.array(way)))


def rest_of_part(
    items: list[MissionItemSpec],
    seq: int,
    lat: float,
    lon: float,
    heading_deg: float | None = None,
    turn_radius: float = 1.5,
    keep_out: KeepOut | None = None,
) -> list[MissionItemSpec]:
    """The part from item ``seq`` (where the vehicle was heading) on, setting off from
    where the rover stands (`set_off_from`), with the speed and pump settings then in
    force.

    With the rover's heading, a turn comes first: the tangent polygon of the Dubins curve
    from the rover's pose onto the leg of the waypoint it missed, pump off (the rover
    has usually overshot it: sent straight back at it, PX4 overshoots again). Of the six
    Dubins words, the shortest whose polygon and arcs keep out of ``keep_out`` (or, when
    all of them cross it, the one that goes least deep)."""
    seq = max(seq, 0)
    target = next((k for k in range(seq, len(items)) if items[k].command == NAV_WAYPOINT), None)
    start = target if target is not None else seq
    before = items[:start]
    speed = next((it for it in reversed(before) if it.command == DO_CHANGE_SPEED), None)
    pump = next((it for it in reversed(before) if it.command == DO_SET_ACTUATOR), None)
    off = next((it for it in items if it.command == DO_SET_ACTUATOR), None)
    first = next(it for it in items if it.command == NAV_WAYPOINT)
    here = replace(
        first, frame=FRAME_GLOBAL_RELATIVE_ALT_INT, x=round(lat * 1e7), y=round(lon * 1e7)
    )
    turn: list[MissionItemSpec] = []
    if heading_deg is not None and target is not None and math.isfinite(heading_deg):
        turn = _turn_onto(items, target, here, lat, lon, heading_deg, turn_radius, keep_out)
    head = [it for it in (speed, here) if it is not None]
    if turn and off is not None:
        head += [off, *turn]
    if pump is not None:
        head.append(pump)
    rest = [replace(it, seq=k, current=int(k == 0)) for k, it in enumerate([*head, *items[start:]])]
    return set_off_from(rest, lat, lon)


def _turn_onto(
    items: list[MissionItemSpec],
    target: int,
    template: MissionItemSpec,
    lat: float,
    lon: float,
    heading_deg: float,
    radius: float,
    keep_out: KeepOut | None,
) -> list[MissionItemSpec]:
    frame = _frame(lat, lon)
    goal = frame.of(items[target])
    prev = next(
        (items[k] for k in range(target - 1, -1, -1) if items[k].command == NAV_WAYPOINT), None
    )
    origin = frame.of(prev) if prev is not None else (0.0, 0.0)
    if math.hypot(goal[0] - origin[0], goal[1] - origin[1]) < 1e-3:
        return []
    leg = math.atan2(goal[1] - origin[1], goal[0] - origin[0])
    curves = words((0.0, 0.0, math.radians(heading_deg)), (*goal, leg), radius)

    def depth(curve: Curve) -> float:
        if keep_out is None:
            return 0.0
        # PX4 drives between the polygon and the arcs (it cuts corners): check both.
        ne = np.vstack([curve.sample(0.25), _densified(curve.polygon(), 0.25)])
        return keep_out.deepest(*frame.latlon(ne))

    curve = next((c for c in curves if depth(c) == 0.0), None) or min(curves, key=depth)
    corner_lat, corner_lon = frame.latlon(curve.polygon()[1:-1])
    return [
        replace(template, x=round(float(a) * 1e7), y=round(float(b) * 1e7))
        for a, b in zip(corner_lat, corner_lon, strict=True)
    ]


def _densified(corners: NDArray[np.float64], spacing: float) -> NDArray[np.float64]:
    """Points about every ``spacing`` metres along the polyline through ``corners``."""
    out = [corners[:1]]
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        steps = max(int(math.ceil(float(np.hypot(*(b - a))) / spacing)), 1)
        out.append(a + (b - a) * (np.arange(1, steps + 1) / steps)[:, None])
    return np.vstack(out)
