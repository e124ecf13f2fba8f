"""Routes a PX4 rover can drive: waypoints, stops, turn manoeuvres, checked by the model."""

import math
from pathlib import Path

import numpy as np
import pytest

import planner
from planner import IrrigationParams, parse_text
from planner.clearance import clearance_at, room_to_turn
from planner.irrigation import irrigation_plan
from planner.route import MANOEUVRE, STOP, WAYPOINT, plan_route

OPEN = parse_text("\n".join(["." * 14] * 10))


def straight_plan(field, cells, drought=0.0, **params):  # type: ignore[no-untyped-def]
    return irrigation_plan(
        field, np.array(cells), np.full(field.shape, drought), IrrigationParams(**params)
    )


def test_a_dry_straight_run_is_two_waypoints_and_drives_clear() -> None:
    route = plan_route(OPEN, straight_plan(OPEN, [(5, c) for c in range(2, 12)]))
    assert route.points.tolist() == [[5.0, 2.0], [5.0, 11.0]]
    assert route.kind.tolist() == [WAYPOINT, WAYPOINT]
    assert route.incursion == 0.0 and route.track.completed
    assert route.metres == pytest.approx(9.0, abs=0.6)


def test_stops_hold_the_rover_on_their_cells_with_the_pump_on() -> None:
    field = parse_text("\n".join(["c" * 14] * 10))
    plan = straight_plan(field, [(5, c) for c in range(2, 12)], drought=1.0, tank_litres=100.0)
    assert (plan.dwell[1:] > 0).all()  # 3 L a step, 0.2 L/s over 1 s of driving: stop
    route = plan_route(field, plan)
    stops = np.flatnonzero(route.kind == STOP)
    # A stop every cell would be a mission part every metre, which PX4 drives badly:
    # the stops (the start's included) are min_stop_gap (3 m) apart and spray the
    # seconds of those between.
    assert len(stops) == 4 and (route.hold_flow[stops] == 1.0).all()
    assert (np.diff(route.points[stops, 1]) >= 3.0 - 0.5).all()
    assert route.hold[stops].sum() == pytest.approx(plan.dwell.sum())
    # Where the model holds the rover, it stands within 0.45 m of the cell centre.
    for k in stops[:-1]:
        at = route.track_cells[route.track.held & (route.track.target == k)]
        assert np.hypot(at[:, 0] - 5, at[:, 1] - np.round(route.points[k, 1])).max() < 0.45
    dt = np.diff(route.track.t, append=route.track.t[-1])
    litres = float((route.pump_flow() * dt).sum() * 0.2)
    assert litres == pytest.approx(plan.total_litres, rel=0.1)


def test_a_refill_reversal_gets_a_loop_that_keeps_clear_of_the_water() -> None:
    field = parse_text("\n".join(["~~......cccccccc"] * 10))
    cells = [(5, c) for c in range(11, 7, -1)]
    plan = irrigation_plan(
        field, np.array(cells), np.full(field.shape, 1.0), IrrigationParams(tank_litres=5.0)
    )
    assert plan.refills >= 1
    route = plan_route(field, plan)
    assert (route.kind == MANOEUVRE).any()
    assert route.incursion == 0.0 and route.track.completed
    refill = np.flatnonzero((route.kind == STOP) & (route.hold_flow == 0.0))
    assert len(refill) == plan.refills
    depth = clearance_at(field, route.track_cells[:, 0], route.track_cells[:, 1])
    assert depth.min() > 0.0


def test_a_rover_facing_away_turns_round_first_when_there_is_room() -> None:
    plan = straight_plan(OPEN, [(5, c) for c in range(5, 12)])
    route = plan_route(OPEN, plan, heading=-math.pi / 2)  # facing west, the route goes east
    assert route.kind[1] == MANOEUVRE and route.incursion == 0.0
    assert route.track.completed


def test_a_spur_with_no_room_to_turn_is_cut_short_and_its_cells_stay_dry() -> None:
    # A dead-end lane one cell wide off the row the route follows: the colony's path
    # goes up it and back, which no curve of 1.5 m radius can drive.
    field = parse_text(
        "\n".join(["c" * 14] * 4 + ["cccccc###ccccc"] + ["cccccc#c#ccccc"] * 2 + ["c" * 14] * 4)
    )
    lane = [(7, 7), (6, 7), (5, 7), (6, 7), (7, 7)]
    cells = [(8, c) for c in range(1, 7)] + lane + [(8, c) for c in range(8, 13)]
    dry = np.full(field.shape, 0.3)  # with a large pump: the rover sprays on the move
    plan = irrigation_plan(field, np.array(cells), dry, IrrigationParams(pump_l_per_s=2.0))
    assert (plan.dwell[1:] == 0).all()
    route = plan_route(field, plan)
    assert route.incursion == 0.0 and route.track.completed
    assert (route.kind == MANOEUVRE).any()
    assert route.track_cells[:, 0].min() > 7.4  # it never enters the lane
    wet = route.sprayed(field.shape, 0)
    # The pump is off on the manoeuvre that cuts the lane's mouth (cells 6 to 8).
    assert not wet[5:8, 7].any() and wet[8, 2:5].all() and wet[8, 9:12].all()


def test_a_route_says_whether_its_end_leaves_room_to_turn_round() -> None:
    """The clearance at the last point, against a turning circle (2 x 1.5 m)."""
    by_the_corner = plan_route(OPEN, straight_plan(OPEN, [(1, c) for c in range(5, 13)]))
    assert by_the_corner.end_room == pytest.approx(clearance_at(OPEN, [1.0], [12.0])[0])
    assert by_the_corner.end_room < 1.6 and by_the_corner.cramped_end
    in_the_open = plan_route(OPEN, straight_plan(OPEN, [(5, c) for c in range(2, 8)]))
    assert in_the_open.end_room > 4.0 and not in_the_open.cramped_end


def test_no_room_to_turn_is_an_error_that_names_the_cell() -> None:
    lane = parse_text("#####\n.....\n#####")
    plan = straight_plan(lane, [(1, c) for c in range(0, 5)])
    facing_west = r"faces 270 deg at cell \(1, 0\).*with no room to turn within the field"
    with pytest.raises(planner.CrampedStartError, match=facing_west):
        plan_route(lane, plan, heading=-math.pi / 2)


def test_headland_beyond_the_edge_lets_a_rover_in_a_corner_turn_round() -> None:
    """A rover parked in a corner facing into it (where a cruise ended) cannot turn
    round within the field; with ``edge_m`` of headland beyond the edge it can, keeping
    ``clearance`` from the line ``edge_m`` out and from water and obstacles."""
    from planner.clearance import beyond_edge
    from planner.route import RouteParams

    plan = straight_plan(OPEN, [(1, c) for c in range(12, 4, -1)])  # west along row 1
    facing_north_east = math.pi / 4
    with pytest.raises(planner.CrampedStartError, match="no room to turn"):
        plan_route(OPEN, plan, heading=facing_north_east)
    route = plan_route(OPEN, plan, heading=facing_north_east, params=RouteParams(edge_m=1.5))
    assert route.kind[1] == MANOEUVRE and route.track.completed
    track = route.track_cells
    beyond = beyond_edge(OPEN, track[:, 0], track[:, 1])
    assert 0 < beyond.max() < 1.5  # the forecast track used the headland, not past its end
    assert route.incursion == 0.0


def test_room_to_turn_needs_a_circle_on_drivable_ground() -> None:
    field = parse_text("\n".join(["~......"] * 6))
    corner, bank, inland = (0, 1), (3, 1), (3, 4)
    cells = np.array([corner, bank, inland])
    # A 1.75 m circle through the corner cell's centre leaves the field or wets a wheel.
    assert room_to_turn(field, cells, 1.75).tolist() == [False, True, True]
    assert room_to_turn(field, cells, 3.5).tolist() == [False, False, False]


def test_the_bundled_farm_is_drivable_with_default_settings() -> None:
    from planner import PlanParams, load_map, plan
    from planner.vehicle import Vehicle

    farm = load_map(Path(planner.__file__).parent / "maps" / "farm.txt")
    # Seed 1's rounds once had a turn in a one-cell gap and a spur into a dead end.
    result = plan(
        farm,
        farm.start,
        farm.target,
        params=PlanParams(),
        seed=1,
        rounds=2,
        vehicle=Vehicle(speed=1.0),
    )
    for r in result.rounds:
        assert r.route is not None, r.route_error
        assert r.route.incursion == 0.0 and r.route.track.completed
        # Stops a turn cuts out spray at the next stop: only the pump-off manoeuvres lose.
        planned = r.irrigation.total_litres
        assert 0.97 * planned < r.route.litres(0.2) < 1.02 * planned
        stops = r.route.points[(r.route.kind == STOP) & (r.route.hold_flow > 0)]
        assert len(stops) < 25  # a part every few metres, not every cell


@pytest.mark.parametrize("tank", [5.0, 8.0])
def test_one_refill_stop_per_refill_trip(tank: float) -> None:
    """Each refill trip stops once at the water: a reversal whose curve sets off from
    the refill point loops back through it, and stopping there again made a second 60 s
    refill 13 cm from the first (a plan of 2 refill trips drove 4 refill stops). A
    refill point that is itself a cell to water refills first, then sprays, in one stop
    (spraying, refilling and spraying again there had become one stop that sprayed
    through its refill)."""
    from tests.data import FARM, FARM_START, FARM_TARGET

    field = parse_text("\n".join(FARM))
    _, path = planner.shortest_path(field, FARM_START, FARM_TARGET)
    drought = np.where(field.crop, 0.9, 0.0)
    plan = irrigation_plan(field, path, drought, IrrigationParams(tank_litres=tank))
    assert plan.refills >= 2
    route = plan_route(field, plan)
    refills = np.flatnonzero((route.kind == STOP) & (route.refill > 0))
    assert len(refills) == plan.refills
    assert route.refill.sum() == pytest.approx(plan.refills * 60.0)
    assert (route.refill <= route.hold).all()
    # The pump is off while the rover refills: the forecast's litres are the plan's.
    assert route.litres(0.2) == pytest.approx(plan.total_litres, rel=0.1)


def test_a_rover_backed_out_of_a_corner_sets_off_from_where_it_stands() -> None:
    """Parked in the corner facing into it, the rover has no turn onto a route west
    along row 1; 2.5 m backed out (the way it faces, reversed) it has, and the route
    sets off from there, dry, in place of the plan's first cell."""
    plan = straight_plan(OPEN, [(1, c) for c in range(12, 4, -1)], drought=0.0)
    facing_north_east = math.pi / 4
    with pytest.raises(planner.CrampedStartError):
        plan_route(OPEN, plan, heading=facing_north_east)
    back = 2.5
    at = (1 + back * math.cos(facing_north_east), 12 - back * math.sin(facing_north_east))
    route = plan_route(OPEN, plan, heading=facing_north_east, start_at=at)
    assert route.points[0] == pytest.approx(at)
    assert route.kind[1] == MANOEUVRE and route.track.completed and route.incursion == 0.0
    assert route.flow[1 : int(np.flatnonzero(route.kind == WAYPOINT)[1]) + 1].max() == 0.0
    assert np.allclose(route.points[-1], [1, 5])
