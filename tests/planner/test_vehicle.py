"""The PX4 Ackermann rover model: acceptance radii, corner cutting, holds and starts."""

import math

import numpy as np
import pytest

from planner import ParameterError
from planner.vehicle import Vehicle, acceptance_radius, drive


def test_acceptance_radius_follows_px4_for_straight_corners_and_reversals() -> None:
    v = Vehicle()
    assert acceptance_radius(v, (0, 0), (5, 0), (10, 0)) == v.nav_acc_rad
    right_angle = acceptance_radius(v, (0, 0), (5, 0), (5, 5))
    # gain * (wheel base / sin(max steer)) / tan(45 deg)
    assert right_angle == pytest.approx(2 * 0.321 / math.sin(0.5236), rel=1e-3)
    assert acceptance_radius(v, (0, 0), (5, 0), (0, 0)) == v.acc_rad_max
    assert acceptance_radius(v, (0, 0), (5, 0), None) == v.nav_acc_rad
    assert acceptance_radius(Vehicle(acc_rad_max=0.4), (0, 0), (5, 0), (5, 5)) == 0.5


def test_a_straight_leg_is_driven_to_a_stop_on_the_last_waypoint() -> None:
    track = drive(np.array([[0.0, 0.0], [10.0, 0.0]]), heading=0.0)
    assert track.completed
    assert abs(track.north[-1] - 10.0) <= Vehicle().nav_acc_rad
    assert np.abs(track.east).max() < 1e-9
    assert track.speed.max() == pytest.approx(1.0)
    # 10 m at 1 m/s with a 1.5 m/s2 start and a braked stop: a little over 10 s.
    assert 10.0 < track.seconds < 12.5
    assert track.metres == pytest.approx(track.north[-1], abs=1e-6)


def test_px4_cuts_a_right_angle_inside_its_acceptance_radius() -> None:
    track = drive(np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 6.0]]), heading=0.0)
    assert track.completed
    closest = np.hypot(track.north - 6.0, track.east - 0.0).min()
    assert 0.2 < closest < 1.3  # it turns before the corner, not through it
    assert track.reached.tolist()[0] == 0 and (track.reached >= 0).all()


def test_a_hold_stands_the_rover_still_for_its_seconds() -> None:
    wps = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]])
    free = drive(wps, heading=0.0)
    held = drive(wps, heading=0.0, holds={1: 8.0})
    assert held.seconds == pytest.approx(free.seconds + 8.0, abs=2.5)
    during = held.held
    assert during.sum() * 0.05 == pytest.approx(8.0, abs=0.1)
    moving_while_held = np.hypot(np.diff(held.north[during]), np.diff(held.east[during])).sum()
    assert moving_while_held < 0.25  # only the braking after the hold began
    assert (held.target[during] == 1).all()


def test_a_rover_facing_away_loops_round_to_its_first_waypoint() -> None:
    track = drive(np.array([[0.0, 0.0], [-6.0, 0.0]]), heading=0.0)
    assert track.completed
    assert track.north.max() > 0.3  # it drove forward before it could turn
    assert np.abs(track.east).max() > Vehicle().turning_radius


def test_a_cruise_speed_it_cannot_start_from_is_refused() -> None:
    with pytest.raises(ParameterError, match="below 0.8 m/s"):
        Vehicle(speed=0.5)
    with pytest.raises(ParameterError, match="wheel_base must be a positive"):
        Vehicle(wheel_base=-1.0)
    with pytest.raises(ParameterError, match="at least one waypoint"):
        drive(np.empty((0, 2)), heading=0.0)


def test_waypoints_inside_the_radius_of_the_one_just_reached_are_passed_with_it() -> None:
    # The turn at (5, 0) is sharp (45 degrees between its legs): a 3 m radius, reached
    # from (2, 0). PX4's navigator checks (4, 1) against that radius before the rover's
    # controller has sent the one of (4, 1): 2.2 m away, it is passed in the same moment.
    track = drive(np.array([[0.0, 0.0], [5.0, 0.0], [4.0, 1.0], [4.0, 6.0]]), heading=0.0)
    v = Vehicle()
    assert acceptance_radius(v, (0, 0), (5, 0), (4, 1)) == v.acc_rad_max
    first, second = track.reached[1], track.reached[2]
    assert first >= 0 and track.t[second] == track.t[first]
    assert track.north[first] == pytest.approx(2.0, abs=0.1)
    assert track.completed
