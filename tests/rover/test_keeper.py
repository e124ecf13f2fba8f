"""The route keeper's rules on their own: from a position, what the pilot is told to do."""

from __future__ import annotations

import pytest

from app.rover.keeper import (
    MAX_RECOVERIES,
    GiveUp,
    MoveOn,
    PartDone,
    Resend,
    RouteKeeper,
)
from app.rover.protocol import DO_SET_ACTUATOR
from planner.vehicle import Vehicle

from .test_guard import LAT, LON, M_LAT, M_LON, PART, do


def keeper(part=PART) -> RouteKeeper:  # type: ignore[no-untyped-def]
    return RouteKeeper(None, off_route_m=3.0, keep_out_m=0.3, rejoin_clearance_m=0.1, part=part)


def at(north: float, east: float) -> tuple[float, float]:
    return LAT + north * M_LAT, LON + east * M_LON


def test_on_the_route_nothing_is_done() -> None:
    k = keeper()
    assert k.decide(*at(0.5, 5.0), 4, 90.0, Vehicle()) is None
    assert k.recoveries == 0


def test_off_the_route_the_rest_is_resent_and_the_fourth_time_it_gives_up() -> None:
    k = keeper()
    for n in range(1, MAX_RECOVERIES + 1):
        decision = k.decide(*at(4.0, 5.0), 4, 90.0, Vehicle())
        assert isinstance(decision, Resend) and decision.seq == 4 and not decision.rejoin
        assert decision.why.startswith("4 m off") and k.recoveries == n
    assert isinstance(k.decide(*at(4.0, 5.0), 4, 90.0, Vehicle()), GiveUp)
    k.holds(PART, new_part=True)  # the limits are per part
    assert isinstance(k.decide(*at(4.0, 5.0), 4, 90.0, Vehicle()), Resend)


def test_a_waypoint_passed_wide_is_moved_on_from_once() -> None:
    k = keeper()
    # 0.5 m beyond waypoint 4 (at 10 m east) along its leg, 0.7 m to the side of it.
    assert k.decide(*at(0.7, 10.5), 4, 90.0, Vehicle()) == MoveOn(5)
    assert k.decide(*at(0.7, 10.6), 4, 90.0, Vehicle()) is None  # once for this upload
    k.holds(PART, new_part=False)  # a resend: the same waypoint may be passed again
    assert k.decide(*at(0.7, 10.6), 4, 90.0, Vehicle()) == MoveOn(5)
    assert k.decide(*at(0.2, 10.1), 4, 90.0, Vehicle()) is None  # only 0.1 m beyond


def test_the_last_waypoint_passed_wide_ends_the_part_with_its_closing_pump() -> None:
    part = [*PART, do(7, DO_SET_ACTUATOR, 1.0)]  # a spray stop: full flow standing
    k = keeper(part)
    assert k.decide(*at(0.9, 20.5), 6, 90.0, Vehicle()) == PartDone(1.0)
    far = keeper(part)
    assert far.decide(*at(2.5, 20.5), 6, 90.0, Vehicle()) is None  # the guard's, not this


@pytest.mark.parametrize("heading", [90.0, 0.0])
def test_a_rejoin_near_no_go_ground_is_a_resend_from_the_next_waypoint(heading: float) -> None:
    """Where PX4's own way back onto the next leg would come too near no-go ground (here
    any way at all: 100 m of clearance asked), the keeper resends from the next waypoint
    instead of moving PX4 on; three times a part, then plain moves on."""
    from app.rover.guard import KeepOut
    from planner import GeoReference, parse_text

    field = parse_text("\n".join(["." * 30] * 20))
    ko = KeepOut(field, GeoReference(LAT + 10 * M_LAT, LON - 5 * M_LON, 1.0))
    k = RouteKeeper(ko, off_route_m=3.0, keep_out_m=0.3, rejoin_clearance_m=100.0, part=PART)
    for _ in range(3):
        decision = k.decide(*at(0.7, 10.5), 4, heading, Vehicle())
        assert isinstance(decision, Resend) and decision.rejoin and decision.seq == 5
        k.holds(PART, new_part=False)  # resent: the same waypoint can be passed again
    assert k.decide(*at(0.7, 10.5), 4, heading, Vehicle()) == MoveOn(5)
