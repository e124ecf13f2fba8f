"""Dubins curves: every word ends on the goal pose; the shortest is the shortest."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.dubins import shortest, words

coord = st.floats(-6, 6)
angle = st.floats(-math.pi, math.pi)


@settings(max_examples=200, deadline=None)
@given(coord, coord, angle, coord, coord, angle, st.floats(0.5, 2.0))
def test_every_word_ends_on_the_goal_pose(n0, e0, h0, n1, e1, h1, radius) -> None:  # type: ignore[no-untyped-def]
    found = words((n0, e0, h0), (n1, e1, h1), radius)
    assert found, "some Dubins word always exists"
    assert [c.length for c in found] == sorted(c.length for c in found)
    for curve in found:
        n, e, h = curve.at(curve.length)
        assert math.hypot(n - n1, e - e1) < 1e-6
        assert abs((h - h1 + math.pi) % (2 * math.pi) - math.pi) < 1e-6
        # As tight as the end pose above: a curve may end 1e-9 short of a goal 3e-9 away.
        assert curve.length >= math.hypot(n1 - n0, e1 - e0) - 1e-6


def test_a_u_turn_is_half_a_circle_and_a_straight() -> None:
    curve = shortest((0.0, 0.0, 0.0), (0.0, 3.0, math.pi), radius=1.0)
    assert curve.word == "RSR"
    assert curve.length == pytest.approx(math.pi + 1.0)
    pts = curve.sample(0.25)
    assert pts[0].tolist() == [0.0, 0.0] and np.allclose(pts[-1], [0.0, 3.0])
    # Never further from the start line than the radius: it turns right, to the east.
    assert pts[:, 0].max() == pytest.approx(1.0, abs=0.05) and pts[:, 1].min() > -1e-9


def test_straight_ahead_is_a_straight_line() -> None:
    curve = shortest((0.0, 0.0, 0.0), (4.0, 0.0, 0.0), radius=1.0)
    assert curve.length == pytest.approx(4.0)


@settings(max_examples=200, deadline=None)
@given(coord, coord, angle, st.floats(0.5, 2.0))
def test_the_polygon_has_a_waypoint_only_where_the_rover_turns(n1, e1, h1, radius) -> None:  # type: ignore[no-untyped-def]
    # Every interior point is a corner of at most 60 degrees: none where an arc meets a
    # straight (a waypoint just past a corner is one PX4 passes wide, SITL).
    for curve in words((0.0, 0.0, 0.0), (n1, e1, h1), radius):
        pts = curve.polygon()
        assert np.allclose(pts[0], [0, 0]) and np.allclose(pts[-1], [n1, e1], atol=1e-6)
        seg = np.diff(pts, axis=0)
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        turn = np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)
        assert (turn > 1e-6).all()
        assert (turn <= math.pi / 3 + 1e-6).all()
