"""The route guard's geometry: distance to a part, and the rest of a part to resend."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from app.rover.builder import LEAD_IN_M
from app.rover.geo import LocalFrame, distance_m
from app.rover.guard import (
    KeepOut,
    clearance_onto_next_leg,
    distance_to_route,
    past_waypoint,
    rest_of_part,
)
from app.rover.protocol import (
    DO_CHANGE_SPEED,
    DO_SET_ACTUATOR,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_MISSION,
    NAV_WAYPOINT,
    MissionItemSpec,
)
from planner import OBSTACLE, FieldGrid, GeoReference, parse_text
from planner.dubins import words

LAT, LON = 20.0, 110.0
# Degrees a metre north and east at the test's origin (the rover package's geodesy).
_ORIGIN = LocalFrame(LAT, LON)
M_LAT = float(_ORIGIN.to_geo([1.0], [0.0])[0][0] - LAT)
M_LON = float(_ORIGIN.to_geo([0.0], [1.0])[1][0] - LON)


def wp(seq: int, north: float, east: float) -> MissionItemSpec:
    return MissionItemSpec(
        seq,
        FRAME_GLOBAL_RELATIVE_ALT_INT,
        NAV_WAYPOINT,
        0,
        1,
        0.0,
        0.5,
        0.0,
        math.nan,
        round((LAT + north * M_LAT) * 1e7),
        round((LON + east * M_LON) * 1e7),
        0.0,
    )


def do(seq: int, command: int, value: float) -> MissionItemSpec:
    p2 = value if command == DO_CHANGE_SPEED else math.nan
    p1 = 1.0 if command == DO_CHANGE_SPEED else value
    return MissionItemSpec(seq, FRAME_MISSION, command, 0, 1, p1, p2, -1.0, 0.0, 0, 0, 0.0)


# Speed, pump off, start; pump 0.4 on the way east to 10 m; pump 0.8 on to 20 m.
PART = [
    do(0, DO_CHANGE_SPEED, 1.0),
    do(1, DO_SET_ACTUATOR, -1.0),
    wp(2, 0.0, 0.0),
    do(3, DO_SET_ACTUATOR, 0.4),
    wp(4, 0.0, 10.0),
    do(5, DO_SET_ACTUATOR, 0.8),
    wp(6, 0.0, 20.0),
]


def test_distance_to_the_part_is_to_its_nearest_leg() -> None:
    assert distance_to_route(LAT + 3 * M_LAT, LON + 5 * M_LON, PART) == pytest.approx(3, abs=0.01)
    assert distance_to_route(LAT, LON + 25 * M_LON, PART) == pytest.approx(5, abs=0.01)


def test_the_rest_of_a_part_turns_the_rover_back_onto_the_leg_it_missed() -> None:
    # Heading for item 4 (10 m east), the rover overshot it: 4 m north of 12 m east,
    # facing north-east.
    lat, lon = LAT + 4 * M_LAT, LON + 12 * M_LON
    rest = rest_of_part(PART, 4, lat, lon, heading_deg=45.0)
    assert [it.seq for it in rest] == list(range(len(rest)))
    assert [it.current for it in rest] == [1] + [0] * (len(rest) - 1)
    assert rest[0].command == DO_CHANGE_SPEED
    # From here: the first waypoint is on the way to the next, at the rover's front.
    first, second = [it.latlon for it in rest if it.command == NAV_WAYPOINT][:2]
    lead = distance_m((lat, lon), first)
    assert lead == pytest.approx(min(LEAD_IN_M, distance_m((lat, lon), second) / 2), abs=0.01)
    straight = distance_m((lat, lon), second)
    assert lead + distance_m(first, second) == pytest.approx(straight, abs=0.01)
    assert rest[2].command == DO_SET_ACTUATOR and rest[2].param1 == -1.0  # pump off: turning
    turn = [it for it in rest[3:] if it.command == NAV_WAYPOINT][:-2]
    assert len(turn) >= 2  # a loop, not straight back at the missed waypoint
    # Then the pump as planned for the leg into item 4, and the rest of the part.
    k = 3 + len(turn)
    assert rest[k].command == DO_SET_ACTUATOR and rest[k].param1 == 0.4
    tail = [(it.command, it.param1, it.x, it.y) for it in rest[k + 1 :]]
    assert tail == [(it.command, it.param1, it.x, it.y) for it in PART[4:]]
    # The turn stays near the rover and the leg (within a few turning radii).
    for it in turn:
        north = (it.x / 1e7 - LAT) / M_LAT
        east = (it.y / 1e7 - LON) / M_LON
        assert -5 < north < 9 and 2 < east < 18


def test_without_a_heading_the_rest_starts_straight_from_the_rover() -> None:
    rest = rest_of_part(PART, 4, LAT, LON + 3 * M_LON)
    assert [it.command for it in rest] == [
        DO_CHANGE_SPEED,
        NAV_WAYPOINT,
        DO_SET_ACTUATOR,
        NAV_WAYPOINT,
        DO_SET_ACTUATOR,
        NAV_WAYPOINT,
    ]
    assert rest[2].param1 == 0.4


def test_the_turn_back_keeps_out_of_obstacles_when_another_turn_can() -> None:
    """Where the shortest turn back onto the leg crosses an obstacle, another Dubins word
    that stays clear is sent instead (and without a map, the shortest)."""
    lat, lon, heading = LAT + 4 * M_LAT, LON + 12 * M_LON, 45.0
    georef = GeoReference(LAT + 20 * M_LAT, LON - 10 * M_LON, 1.0)  # row 20 - north
    clear = parse_text("\n".join(["." * 40] * 40))
    start, goal = (0.0, 0.0, math.radians(heading)), (-4.0, -2.0, math.pi / 2)
    shortest_first = words(start, goal, 1.5)

    def turn_driven(rest: list[MissionItemSpec]) -> np.ndarray:
        """The polyline from where the rover stands to the missed waypoint, every 0.1 m."""
        pts = [
            ((it.x / 1e7 - LAT) / M_LAT, (it.y / 1e7 - LON) / M_LON)
            for it in rest
            if it.command == NAV_WAYPOINT
        ]
        corners = np.array(pts[: len(pts) - 1])  # up to item 4; item 6 is the next leg
        return np.vstack(
            [
                a + (b - a) * t
                for a, b in zip(corners[:-1], corners[1:], strict=True)
                for t in np.linspace(0, 1, 50)
            ]
        )

    # An obstacle on the shortest turn, at a point some other turn does not pass.
    for n, e in shortest_first[0].sample(0.5)[4:-4]:
        row, col = int(math.floor(20 - (4 + n))), int(math.floor(e + 12 + 10))
        terrain = clear.terrain.copy()
        terrain[row - 1 : row + 2, col - 1 : col + 2] = OBSTACLE
        field = FieldGrid(terrain, cell_size=1.0)
        keep_out = KeepOut(field, georef)
        alternatives = [
            c
            for c in shortest_first[1:]
            if keep_out.deepest(
                lat + np.vstack([c.sample(0.25), c.polygon()])[:, 0] * M_LAT,
                lon + np.vstack([c.sample(0.25), c.polygon()])[:, 1] * M_LON,
            )
            == 0.0
        ]
        if alternatives:
            break
    else:
        pytest.fail("no obstacle placement leaves another turn clear")

    def depth(pts: np.ndarray) -> float:
        return keep_out.deepest(LAT + pts[:, 0] * M_LAT, LON + pts[:, 1] * M_LON)

    blind = turn_driven(rest_of_part(PART, 4, lat, lon, heading))
    seeing = turn_driven(rest_of_part(PART, 4, lat, lon, heading, keep_out=keep_out))
    assert depth(blind) > 0.0  # the shortest turn cuts into the obstacle
    assert depth(seeing) == 0.0  # the one sent keeps out of it


def test_how_far_past_a_waypoint_the_rover_is_along_the_leg_into_it() -> None:
    # Item 4 (10 m east) is a corner-free waypoint between two legs: 1 m beyond it,
    # whatever the side; 2 m before it is -2. The first waypoint of a part is never
    # passed (the rover sets off from it); the last, a stop, can be (PX4 missed one).
    assert past_waypoint(PART, 4, LAT + 0.7 * M_LAT, LON + 11 * M_LON) == pytest.approx(1, abs=0.01)
    assert past_waypoint(PART, 4, LAT - 2 * M_LAT, LON + 8 * M_LON) == pytest.approx(-2, abs=0.01)
    assert past_waypoint(PART, 2, LAT, LON + 1 * M_LON) is None
    assert past_waypoint(PART, 6, LAT, LON + 21 * M_LON) == pytest.approx(1, abs=0.01)
    assert past_waypoint(PART, 3, LAT, LON + 11 * M_LON) is None  # not a waypoint


def test_the_way_back_onto_the_next_leg_after_a_wide_pass_is_checked_for_obstacles() -> None:
    """As in a PX4 farm run: the rover passed item 4 1.2 m wide (to the north, heading
    north-east); moved on, PX4 steers from there at the leg from item 4 to item 6. A tree
    the route clears by 1 m lies on that way: its clearance is negative (the link then
    turns the rover onto the leg itself, and the turn it sends keeps out of the tree)."""
    georef = GeoReference(LAT + 20 * M_LAT, LON - 10 * M_LON, 1.0)  # row 20 - north
    open_field = parse_text("\n".join(["." * 40] * 40))
    terrain = open_field.terrain.copy()
    terrain[20 - 2, 11 + 10] = OBSTACLE  # the cell north [1, 2) x east [11, 12)
    keep_out = KeepOut(FieldGrid(terrain, cell_size=1.0), georef)
    lat, lon, heading = LAT + 1.2 * M_LAT, LON + 10.4 * M_LON, 45.0
    route = np.linspace(0, 20, 201)
    assert keep_out.least_clearance(np.full(201, LAT), LON + route * M_LON) > 0.9

    assert clearance_onto_next_leg(PART, 4, lat, lon, heading, KeepOut(open_field, georef)) > 5
    assert clearance_onto_next_leg(PART, 4, lat, lon, heading, keep_out) < 0
    # Facing the leg, the rover turns onto it before the tree.
    assert clearance_onto_next_leg(PART, 4, lat, lon, 135.0, keep_out) > 0.3
    assert clearance_onto_next_leg(PART, 6, lat, lon, heading, keep_out) == math.inf

    rest = rest_of_part(PART, 6, lat, lon, heading, keep_out=keep_out)
    corners = np.array(
        [(it.x / 1e7, it.y / 1e7) for it in rest if it.command == NAV_WAYPOINT], dtype=float
    )
    legs = zip(corners[:-1], corners[1:], strict=True)
    dense = np.vstack([a + (b - a) * t for a, b in legs for t in np.linspace(0, 1, 40)])
    assert keep_out.deepest(dense[:, 0], dense[:, 1]) == 0.0


def test_keep_out_tells_water_and_obstacles_from_the_field_s_edge() -> None:
    """Water and obstacles are kept out of from their edge on; the map's edge only from
    ``edge_m`` beyond it (a rover turning back at the edge goes past it)."""
    georef = GeoReference(LAT + 20 * M_LAT, LON - 10 * M_LON, 1.0)  # row 20 - north
    terrain = parse_text("\n".join(["." * 40] * 40)).terrain.copy()
    terrain[20 - 2, 11 + 10] = OBSTACLE  # the cell north [1, 2) x east [11, 12)
    keep_out = KeepOut(FieldGrid(terrain, cell_size=1.0), georef, edge_m=1.5)
    in_tree = (LAT + 1.3 * M_LAT, LON + 11.5 * M_LON)
    past_edge = (LAT + 21.0 * M_LAT, LON + 5.0 * M_LON)  # 1 m north of row 0's edge
    row = float(georef.latlon_to_grid([in_tree[0]], [in_tree[1]])[0][0])
    assert 18.5 < row < 18.75  # 0.25-0.5 m into the tree, from its side facing row 19
    assert keep_out.depth(*in_tree) == pytest.approx(19 - row, abs=0.07)
    assert keep_out.beyond(*in_tree) == 0.0
    assert keep_out.depth(*past_edge) == 0.0
    assert keep_out.beyond(*past_edge) == pytest.approx(1.0, abs=0.02)

    def deepest(point: tuple[float, float], k: KeepOut = keep_out) -> float:
        return k.deepest(np.array([point[0]]), np.array([point[1]]))

    assert deepest(past_edge) == 0.0  # within the 1.5 m allowed
    assert deepest(past_edge, replace(keep_out, edge_m=0.25)) == pytest.approx(0.75, abs=0.02)
    assert deepest(in_tree) == keep_out.depth(*in_tree)
    # Inside the field, 2 m from its edge and far from the tree: 2 + 1.5 m to the limit.
    inside = (np.array([LAT + 18.0 * M_LAT]), np.array([LON + 5.0 * M_LON]))
    assert keep_out.least_clearance(*inside) == pytest.approx(3.5, abs=0.05)
