"""Where the next cruise should go: a target across the ground the field needs most.

A campaign that is not told where to drive ends each cruise in the largest region of
crop that no cruise has irrigated and no sensor has read, at the region's cell farthest
from the start by driving distance, so the cruise crosses the region rather than
stopping at its edge; once every crop cell has been watered or read, the same in the
largest region of the driest crop by the best estimate (`planner.estimate`). The paper's
maximum-risk rule then steers the ants through the unexplored ground on the way.

A target in a corner strands the rover: facing into it, with no room to turn, the next
cruise cannot leave (the dashboard test's campaign, cruise 2: "no room to turn within
the field"), so the target must have room to turn round. The region's middle was tried
first: after one cruise to the middle of an unexplored
block, the rest of the block is a ring around that cruise's route whose middle is next
to where the rover stands (a 2.4 m second cruise on the dashboard test's field).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse.csgraph import connected_components

from planner.clearance import SUPERSAMPLE, clearance_at
from planner.cruise import FieldState
from planner.errors import NoPathError
from planner.grid import Cell, FieldGrid
from planner.optimal import distance_to, grid_graph

__all__ = ["choose_target", "reachable_from"]

_EIGHT = np.ones((3, 3), dtype=bool)


def choose_target(
    field: FieldGrid,
    state: FieldState,
    start: Cell,
    *,
    dry_share: float = 0.25,
    turn_radius: float = 1.5,
) -> tuple[Cell, str]:
    """The cell a cruise from ``start`` should end at, and why (``"unexplored"`` or
    ``"driest"``).

    Parameters
    ----------
    field
        The field.
    state
        Its state after the cruises so far (visits and readings).
    start
        Where the cruise begins; the target is a crop cell reachable from it, not it.
    dry_share
        With no unexplored crop left: the driest share of reachable crop cells (by the
        estimate's mean) whose largest 8-connected region holds the target.
    turn_radius
        The rover's turning circle (`planner.route.RouteParams.turn_radius`): the target
        must have ``2 * turn_radius`` metres of drivable ground all round, so that a
        rover arriving there facing any way can turn round for the next cruise; where
        no cell of the region has that much, the cells with the most (to the clearance's
        sampling).
        0 for no such rule.

    Returns
    -------
    (cell, reason)
        The region's cell farthest from ``start`` by driving distance, of those with
        room to turn round.

    Raises
    ------
    NoPathError
        When no crop cell other than ``start`` can be reached from it.
    """
    reachable = reachable_from(field, start)
    crop = field.crop & reachable
    crop[start] = False
    if not crop.any():
        raise NoPathError(f"no crop cell can be reached from {start}: nothing to irrigate")
    unexplored = crop & (state.visits == 0) & ~np.isfinite(state.measured)
    if unexplored.any():
        region, why = _largest(unexplored), "unexplored"
    else:
        mean = state.estimate(field).mean
        cut = np.quantile(mean[crop], 1.0 - dry_share)
        region, why = _largest(crop & (mean >= cut)), "driest"
    cells = np.argwhere(region)
    room = clearance_at(field, cells[:, 0].astype(np.float64), cells[:, 1].astype(np.float64))
    # The clearance is sampled SUPERSAMPLE times a cell: equal room must not hang on it.
    slack = 1.5 * field.cell_size / SUPERSAMPLE
    cells = cells[room >= min(2 * turn_radius, float(room.max())) - slack]
    far = distance_to(field, start)[cells[:, 0], cells[:, 1]]
    row, col = cells[int(np.argmax(far))]
    return (int(row), int(col)), why


def reachable_from(field: FieldGrid, start: Cell) -> NDArray[np.bool_]:
    """The drivable cells connected to ``start``."""
    _, labels = connected_components(grid_graph(field), directed=False)
    labels = labels.reshape(field.shape)
    reachable: NDArray[np.bool_] = (labels == labels[start]) & field.traversable
    return reachable


def _largest(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The largest 8-connected region of ``mask`` (the first of equals)."""
    labels, _ = ndimage.label(mask, structure=_EIGHT)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    region: NDArray[np.bool_] = labels == int(np.argmax(sizes))
    return region
