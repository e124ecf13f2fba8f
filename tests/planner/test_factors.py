"""The four factors on hand-made look-ahead squares; every number is worked out by hand."""

import math

import numpy as np
import pytest

from planner.factors import lookahead_side, map_factors, move_weights
from planner.reference import eta_table

from .helpers import grid

N, NE, E, SE, S, SW, W, NW = range(8)

FIELD = grid(
    """
    .......
    .......
    ...##..
    .......
    ....#..
    .......
    .......
    """
)


def test_lookahead_side_follows_the_paper() -> None:
    # min(ceil(sqrt(n)) + 1, 5) with n = max(rows, cols)
    assert [lookahead_side(n, n) for n in (1, 2, 4, 5, 9, 10, 100)] == [2, 3, 3, 4, 4, 5, 5]
    assert lookahead_side(3, 16) == 5 and lookahead_side(4, 2) == 3


def test_obstacle_components_and_sizes_in_squares() -> None:
    m = map_factors(FIELD, side=3)
    # (3,1) east -> j = (3,2): rows 2..4, cols 2..4 hold {(2,3),(2,4)} and {(4,4)}.
    assert (m.znum[3, 1, E], m.zdx[3, 1, E], m.ms[3, 1, E]) == (2, 3, 9)
    # (0,1) south-east -> j = (1,2): rows 1..3, cols 2..4 hold one component of 2 cells.
    assert (m.znum[0, 1, SE], m.zdx[0, 1, SE], m.ms[0, 1, SE]) == (1, 2, 9)
    # (3,5) north -> j = (2,5): rows 0..2, cols 4..6 hold (2,4) alone.
    assert (m.znum[3, 5, N], m.zdx[3, 5, N], m.ms[3, 5, N]) == (1, 1, 9)
    # (5,5) south-east -> j = (6,6): the square is clipped to that one cell.
    assert (m.znum[5, 5, SE], m.zdx[5, 5, SE], m.ms[5, 5, SE]) == (0, 0, 1)


def test_even_side_square_is_offset_as_specified() -> None:
    # side 4, (3,6) west -> j = (3,5): cols 2..5 ahead, rows 3-1 .. 3+2 across.
    m = map_factors(FIELD, side=4)
    assert (m.znum[3, 6, W], m.zdx[3, 6, W], m.ms[3, 6, W]) == (2, 3, 16)


def test_diagonal_neighbours_join_one_component() -> None:
    f = grid(
        """
        .....
        ..#..
        ...#.
        .....
        """
    )
    m = map_factors(f, side=3)
    # (0,1) south-east -> j = (1,2): rows 1..3, cols 2..4 hold (1,2) and (2,3), touching diagonally.
    assert (m.znum[0, 1, SE], m.zdx[0, 1, SE]) == (1, 2)


def test_likelihood_and_risk_of_one_move() -> None:
    wmap = np.ones(FIELD.shape)
    wmap[3, 3] = 0.0
    wmap[3, 2] = -1.0
    drought = np.full(FIELD.shape, 0.5)
    m = map_factors(FIELD, side=3)
    eta = move_weights(
        FIELD,
        m,
        (3, 6),
        weights=(0.25, 0.25, 0.1, 0.4),
        beta=1.0,
        wmap=wmap,
        drought=drought,
        loss_unexplored=0.5,
        use_risk=True,
    ).reshape(7, 7, 8)
    # Square of (3,1) east: 9 cells, 6 traversable with W = 1,-1,0,1,1,1 and D = 0.5 each.
    f1 = math.exp(-(4.0 - 5.0))  # distance to (3,6) drops from 5 to 4: exp(1)
    f2 = 1 / (2 + 3)
    f3 = 6 * 0.5 / 9
    f4 = 3 / 9
    likelihood = 0.25 * f1 + 0.25 * f2 + 0.1 * f3 + 0.4 * f4
    p_unexplored = 4 / 9
    risk = 0.5 * p_unexplored + 1.0 * (1 - p_unexplored)
    assert eta[3, 1, E] == pytest.approx(likelihood / risk, rel=1e-12)
    # Without the risk rule (cruise 1) R = 1.
    eta1 = move_weights(
        FIELD,
        m,
        (3, 6),
        weights=(0.25, 0.25, 0.1, 0.4),
        beta=1.0,
        wmap=wmap,
        drought=drought,
        loss_unexplored=0.5,
        use_risk=False,
    ).reshape(7, 7, 8)
    assert eta1[3, 1, E] == pytest.approx(likelihood, rel=1e-12)


def test_beta_raises_the_likelihood_and_illegal_moves_weigh_nothing() -> None:
    m = map_factors(FIELD, side=3)
    ones = np.ones(FIELD.shape)
    common = {
        "weights": (0.5, 0.5, 0.0, 0.0),
        "wmap": ones,
        "drought": ones,
        "loss_unexplored": 1.0,
        "use_risk": False,
    }
    eta1 = move_weights(FIELD, m, (6, 6), beta=1.0, **common).reshape(7, 7, 8)  # type: ignore[arg-type]
    eta2 = move_weights(FIELD, m, (6, 6), beta=2.0, **common).reshape(7, 7, 8)  # type: ignore[arg-type]
    assert eta2[3, 1, E] == pytest.approx(eta1[3, 1, E] ** 2)
    assert eta1[2, 2, E] == 0.0  # into the obstacle at (2,3)
    assert eta1[0, 0, N] == 0.0  # off the grid
    assert eta1[1, 2, SE] == 0.0  # cuts past (2,3)


def test_negative_likelihood_is_floored() -> None:
    # All weight on f4 and every cell visited twice: L = -0.4 * 1 -> floored at 1e-9.
    m = map_factors(FIELD, side=3)
    eta = move_weights(
        FIELD,
        m,
        (6, 6),
        weights=(0.0, 0.0, 0.0, 1.0),
        beta=1.0,
        wmap=-np.ones(FIELD.shape),
        drought=np.zeros(FIELD.shape),
        loss_unexplored=1.0,
        use_risk=False,
    ).reshape(7, 7, 8)
    assert eta[3, 1, E] == pytest.approx(1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_vectorised_factors_match_the_per_cell_reference(seed: int) -> None:
    from .helpers import random_field

    f = random_field(11, 9, 0.3, seed)
    rng = np.random.default_rng(seed)
    wmap = rng.choice([-1.0, 0.0, 1.0], size=f.shape)
    drought = rng.random(f.shape)
    for side in (2, 3, 4, 5):
        m = map_factors(f, side=side)
        args = {
            "weights": (0.25, 0.25, 0.1, 0.4),
            "beta": 1.5,
            "wmap": wmap,
            "drought": drought,
            "loss_unexplored": 0.3,
            "use_risk": True,
        }
        fast = move_weights(f, m, (10, 8), **args)  # type: ignore[arg-type]
        slow = np.array(eta_table(f, (10, 8), side=side, **args))  # type: ignore[arg-type]
        np.testing.assert_allclose(fast, slow, rtol=1e-12)


def test_progress_is_measured_around_obstacles_not_through_them() -> None:
    # The target sits behind a wall with one opening at its west end. Stepping east from
    # (1,2) brings the ant nearer the target as the crow flies, but into the pocket in
    # front of the wall: by the driving distance it is a step away from the target.
    f = grid(
        """
        ........
        ........
        .#######
        ......T.
        """
    )
    eta = move_weights(
        f,
        map_factors(f, side=3),
        (3, 6),
        weights=(1.0, 0.0, 0.0, 0.0),
        beta=1.0,
        wmap=np.ones(f.shape),
        drought=np.zeros(f.shape),
        loss_unexplored=1.0,
        use_risk=False,
    ).reshape(f.shape + (8,))
    assert math.dist((1, 3), (3, 6)) < math.dist((1, 2), (3, 6))
    assert eta[1, 2, E] == pytest.approx(math.exp(-1.0))  # one cell further to drive
    assert eta[1, 2, W] == pytest.approx(math.exp(1.0))  # towards the opening
    assert eta[1, 0, S] == pytest.approx(math.exp(1.0))  # into it
    assert eta[1, 1, SW] == 0.0  # no cutting the wall's corner
