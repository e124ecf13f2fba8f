"""A campaign's chosen target: across the largest unexplored crop, else the driest."""

import numpy as np
import pytest

from planner import FieldState, NoPathError, parse_text
from planner.clearance import clearance_at
from planner.targets import choose_target
from tests.data import FARM

FIELD = parse_text(
    "\n".join(
        [
            "cccc#......",
            "cccc#..ccc.",
            "cccc#..ccc.",
            "....#......",
            "...........",
        ]
    )
)


def test_the_largest_unexplored_crop_region_holds_the_target() -> None:
    # 12 crop cells west of the wall, 6 east: the west region, at its far corner (the
    # wall is passed on row 4).
    cell, why = choose_target(FIELD, FieldState.empty(FIELD.shape), (4, 10), turn_radius=0)
    assert why == "unexplored"
    assert cell == (0, 0)


def test_irrigated_or_read_crop_is_explored() -> None:
    state = FieldState.empty(FIELD.shape)
    state.visits[:3, :2] = 1  # half the west region irrigated...
    state.measured[:3, 2] = 0.3  # ...and a column read: 3 unexplored cells left there
    cell, why = choose_target(FIELD, state, (4, 10), turn_radius=0)
    assert why == "unexplored"
    assert cell == (1, 7)  # the east region is now the larger: its far corner


def test_with_all_crop_explored_the_driest_region_holds_it() -> None:
    state = FieldState.empty(FIELD.shape)
    state.measured[FIELD.crop] = 0.2
    state.measured[1:3, 7:10] = 0.9  # the east patch is dry
    cell, why = choose_target(FIELD, state, (4, 0), turn_radius=0)
    assert why == "driest"
    assert cell == (1, 9)


def test_the_target_is_never_the_start_and_must_be_reachable() -> None:
    one = parse_text("c..\n...")
    with pytest.raises(NoPathError, match="no crop cell can be reached"):
        choose_target(one, FieldState.empty(one.shape), (0, 0))
    walled = parse_text("c#.\n##.\n...")
    with pytest.raises(NoPathError):
        choose_target(walled, FieldState.empty(walled.shape), (2, 2))


def test_the_target_leaves_the_rover_room_to_turn() -> None:
    # From the farm's far corner the farthest crop cell is the corner by the river: a
    # rover arriving there facing into it could not turn round for the next cruise.
    farm = parse_text("\n".join(FARM))
    corner = (0, 2)
    assert choose_target(farm, FieldState.empty(farm.shape), (7, 15), turn_radius=0)[0] == corner
    cell, _ = choose_target(farm, FieldState.empty(farm.shape), (7, 15))
    assert (
        farm.crop[cell]
        and clearance_at(farm, np.array([cell[0]]), np.array([cell[1]]))[0] >= 3 - 1.5 / 8
    )
    # A field with no room anywhere: the roomiest cells.
    strip = parse_text("cccccccc\ncccccccc")
    assert choose_target(strip, FieldState.empty(strip.shape), (0, 0))[0] in {(0, 7), (1, 7)}
