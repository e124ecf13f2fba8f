"""The mission builder: a stored round result becomes items PX4 runs and stops we make."""

import math

import numpy as np
import pytest

from app.report import round_to_dict
from app.rover.builder import (
    LEAD_IN_M,
    CrampedStart,
    MissionError,
    MissionSettings,
    build_mission,
    irrigation_of,
    set_off_from,
    waypoints,
)
from app.rover.geo import distance_m
from app.rover.protocol import (
    DO_CHANGE_SPEED,
    DO_SET_ACTUATOR,
    FORBIDDEN_COMMANDS,
    NAV_DELAY,
    NAV_WAYPOINT,
    checksum,
    first_difference,
)
from planner import GeoReference, IrrigationParams, PlanParams, parse_text, plan
from planner.colony import ColonyParams
from planner.vehicle import Vehicle, acceptance_radius

GEO = GeoReference(20.0, 110.0, 1.0)
STRIP = parse_text("\n".join(["~~.........cccccccc...."] * 9))


def round_result(field, start, target, **irrigation):  # type: ignore[no-untyped-def]
    params = PlanParams(
        colony=ColonyParams(ants=10, iterations=10), irrigation=IrrigationParams(**irrigation)
    )
    result = plan(field, start, target, params=params, seed=3, vehicle=Vehicle())
    return round_to_dict(result.rounds[0], GEO, shape=field.shape)


def test_a_round_becomes_speed_pump_and_waypoint_items_in_px4_frames() -> None:
    result = round_result(STRIP, (4, 4), (4, 21), tank_litres=200.0)
    built = build_mission(
        STRIP, GEO, result, MissionSettings(), vehicle=Vehicle(), pump_l_per_s=0.2
    )
    items = built.items
    assert items[0].command == DO_CHANGE_SPEED and items[0].param2 == 1.0
    assert items[1].command == DO_SET_ACTUATOR and items[1].param1 == -1.0
    assert items[-1].command == DO_SET_ACTUATOR and items[-1].param1 == -1.0
    assert not {it.command for it in items} & (FORBIDDEN_COMMANDS | {NAV_DELAY})
    assert all(it.frame == 6 for it in waypoints(items))
    assert all(it.frame == 2 for it in items if it.command != NAV_WAYPOINT)
    assert [it.seq for it in items] == list(range(len(items)))
    assert [it.current for it in items] == [1] + [0] * (len(items) - 1)
    # The pump runs over the crop (columns 11..18, and one cell beyond for the spray
    # radius) and is off elsewhere: actuator values between off (-1) and on (+1).
    pump = -1.0
    on_over: list[float] = []
    for it in items:
        if it.command == DO_SET_ACTUATOR:
            pump = it.param1
        elif it.command == NAV_WAYPOINT and pump > -1.0:
            on_over.append(GEO.latlon_to_grid([it.x / 1e7], [it.y / 1e7])[1][0])
    assert on_over and 10 <= min(on_over) and max(on_over) <= 21
    # Wet soil is not watered: nothing left to stop for when the plan's dose is small.
    assert built.forecast()["litres"] == pytest.approx(result["litres"], rel=0.15)


def test_the_mission_is_cut_into_parts_that_end_at_the_stops() -> None:
    result = round_result(STRIP, (4, 4), (4, 21), tank_litres=200.0, pump_l_per_s=0.2)
    built = build_mission(
        STRIP, GEO, result, MissionSettings(), vehicle=Vehicle(), pump_l_per_s=0.2
    )
    assert built.stops, "1 L/m2 on 3 cells a step is more than 0.2 L/s gives in a second"
    assert len(built.parts) == len(built.stops) + 1  # the route does not end on a stop here
    for k, part in enumerate(built.parts):
        assert [it.seq for it in part] == list(range(len(part)))
        assert part[0].command == DO_CHANGE_SPEED and part[-1].command == DO_SET_ACTUATOR
        if k:  # each part sets off from where the previous one stopped
            stopped = [it for it in built.parts[k - 1] if it.command == NAV_WAYPOINT][-1]
            first, second = waypoints(part)[:2]
            leg = distance_m(stopped.latlon, second.latlon)
            lead = distance_m(stopped.latlon, first.latlon)
            assert lead == pytest.approx(min(LEAD_IN_M, leg / 2), abs=0.02)
            assert distance_m(first.latlon, second.latlon) == pytest.approx(leg - lead, abs=0.02)
    for stop in built.stops:
        # Spraying standing: the part leaves the pump at full flow when it ends.
        assert built.parts[stop.part][-1].param1 == 1.0 and not stop.refill
    assert built.parts[-1][-1].param1 == -1.0  # and off at the end of the route
    water = irrigation_of(result)
    held = sum(s.seconds for s in built.stops)
    assert held == pytest.approx(float(water.dwell.sum()), rel=1e-3)
    flat = built.items
    assert [it.seq for it in flat] == list(range(len(flat)))
    assert len(flat) == sum(len(p) for p in built.parts)


def test_the_rover_facing_away_gets_a_turn_first_and_the_forecast_says_so() -> None:
    result = round_result(STRIP, (4, 4), (4, 21), tank_litres=200.0)
    ahead = build_mission(
        STRIP, GEO, result, MissionSettings(), vehicle=Vehicle(), pump_l_per_s=0.2, heading_deg=90
    )
    behind = build_mission(
        STRIP, GEO, result, MissionSettings(), vehicle=Vehicle(), pump_l_per_s=0.2, heading_deg=270
    )
    assert behind.waypoints > ahead.waypoints
    assert behind.forecast()["metres"] > ahead.forecast()["metres"] + 2.0
    assert behind.forecast()["incursion_m"] == 0.0


def _local(origin: tuple[float, float], point: tuple[float, float]) -> tuple[float, float]:
    """Metres north and east of ``origin`` (lat, lon)."""
    east_per_deg = 111_320.0 * math.cos(math.radians(origin[0]))
    return (point[0] - origin[0]) * 111_320.0, (point[1] - origin[1]) * east_per_deg


def _moved(origin: tuple[float, float], north: float, east: float) -> tuple[float, float]:
    east_per_deg = 111_320.0 * math.cos(math.radians(origin[0]))
    return origin[0] + north / 111_320.0, origin[1] + east / east_per_deg


@pytest.mark.parametrize("heading", [0.0, 90.0])
def test_the_first_waypoint_is_reached_at_once_as_a_straight_on_one(heading: float) -> None:
    # PX4 takes the leg into the first waypoint from where the rover stands, and checks
    # the waypoints after it against its radius until the controller sends the next: a
    # first waypoint a few centimetres from the rover gets a radius that depends on which
    # side of it the rover stands (up to 3 m, every waypoint within it cut). Set off
    # from, it is 0.5 m: only a waypoint that close to the rover is passed with it.
    result = round_result(STRIP, (4, 4), (4, 21), tank_litres=200.0)
    built = build_mission(
        STRIP,
        GEO,
        result,
        MissionSettings(),
        vehicle=Vehicle(),
        pump_l_per_s=0.2,
        heading_deg=heading,
    )
    v = Vehicle()
    lat, lon = GEO.cell_to_latlon(built.route.points[:1, 0], built.route.points[:1, 1])
    start = (float(lat[0]), float(lon[0]))
    for dn, de in [(0.0, 0.0), (0.05, 0.0), (0.0, 0.05), (-0.05, 0.03), (0.2, -0.2)]:
        rover = _moved(start, dn, de)
        for part in (built.starting_at(*rover).parts[0], set_off_from(built.parts[-1], *rover)):
            first, second = (_local(rover, it.latlon) for it in waypoints(part)[:2])
            radius = acceptance_radius(v, (0.0, 0.0), first, second)
            assert radius == v.nav_acc_rad
            lead = min(LEAD_IN_M, math.hypot(*second) / 2)
            assert math.hypot(*first) == pytest.approx(lead, abs=0.02)
            assert math.hypot(*first) < radius  # reached at once
    # The planned start as first waypoint, the rover 5 cm ahead of it: a 3 m radius.
    second = _local(start, waypoints(built.parts[0])[1].latlon)
    unit = np.array(second) / math.hypot(*second)
    assert acceptance_radius(v, tuple(0.05 * unit), (0.0, 0.0), second) == v.acc_rad_max


def test_a_rover_that_cannot_turn_is_told_so() -> None:
    lane = parse_text("#" * 12 + "\n" + "." * 12 + "\n" + "#" * 12)
    result = round_result(lane, (1, 0), (1, 11))
    with pytest.raises(CrampedStart, match="no room to turn within the field"):
        build_mission(
            lane,
            GEO,
            result,
            MissionSettings(),
            vehicle=Vehicle(),
            pump_l_per_s=0.2,
            heading_deg=270,
        )


def test_capacity_and_checksum() -> None:
    result = round_result(STRIP, (4, 4), (4, 21), tank_litres=200.0)
    with pytest.raises(MissionError, match="more than the vehicle's capacity of 5"):
        build_mission(
            STRIP, GEO, result, MissionSettings(capacity=5), vehicle=Vehicle(), pump_l_per_s=0.2
        )
    a = build_mission(
        STRIP, GEO, result, MissionSettings(), vehicle=Vehicle(), pump_l_per_s=0.2
    ).items
    assert len(checksum(a)) == 8 and checksum(a) == checksum(list(a))
    b = [*a[:-1], type(a[-1])(**{**a[-1].as_dict(), "param1": 0.5})]
    assert checksum(a) != checksum(b)
    assert (
        first_difference(a, b)
        == f"item {a[-1].seq} (DO_SET_ACTUATOR): param1 sent -1.0, read back 0.5"
    )
    assert first_difference(a, a[:-1]).startswith("the vehicle holds")  # type: ignore[union-attr]


def test_the_pump_value_maps_flow_onto_the_actuator_range() -> None:
    s = MissionSettings(pump_on=1.0, pump_off=-1.0)
    assert [s.pump_value(f) for f in (0.0, 0.5, 1.0)] == [-1.0, 0.0, 1.0]
    assert MissionSettings(pump_on=0.8, pump_off=0.0).pump_value(0.5) == 0.4
    assert math.isclose(np.float64(s.pump_value(0.25)), -0.5)
