"""Look-ahead squares and the four factors, for every cell and direction at once.

A move from cell ``i`` in direction ``d`` reaches ``j = i + d``; its look-ahead square
FW(j) (docs/specification.md section 3) is an axis-aligned rectangle, so every sum over it is a box
sum on an integral image. Arrays here are indexed ``[row, col, d]`` by the *origin* cell
``i`` of the move, which is what an ant standing on ``i`` looks up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray
from scipy import ndimage

from planner.errors import ParameterError
from planner.grid import DIRECTIONS, Cell, FieldGrid
from planner.optimal import distance_to

__all__ = [
    "MapFactors",
    "box_sums",
    "lookahead_side",
    "map_factors",
    "move_weights",
    "square_bounds",
]

FloatArray = NDArray[np.float64]
_EIGHT = np.ones((3, 3), dtype=bool)


def lookahead_side(rows: int, cols: int) -> int:
    """Default side of the look-ahead square: ``min(ceil(sqrt(max(rows, cols))) + 1, 5)``."""
    return min(math.isqrt(max(rows, cols) - 1) + 1 + 1, 5)


def square_bounds(rows: int, cols: int, side: int) -> NDArray[np.int64]:
    """``(rows, cols, 8, 4)`` unclipped ``r0, r1, c0, c1`` (half-open) of every FW(j)."""
    r = np.arange(rows)[:, None, None]
    c = np.arange(cols)[None, :, None]
    dr, dc = DIRECTIONS[:, 0], DIRECTIONS[:, 1]
    jr, jc = r + dr, c + dc
    behind, ahead = (side - 1) // 2, side // 2

    def span(j: NDArray[np.int64], step: NDArray[np.int64]) -> tuple[NDArray[np.int64], ...]:
        # Along the move the square runs side cells from j; across it, centred on j.
        lo = np.where(step > 0, j, np.where(step < 0, j - (side - 1), j - behind))
        hi = np.where(step > 0, j + side, np.where(step < 0, j + 1, j + ahead + 1))
        return lo, hi

    r0, r1 = span(jr, np.broadcast_to(dr, jr.shape))
    c0, c1 = span(jc, np.broadcast_to(dc, jc.shape))
    return np.stack(np.broadcast_arrays(r0, r1, c0, c1), axis=-1)


def _clip(bounds: NDArray[np.int64], rows: int, cols: int) -> NDArray[np.int64]:
    r0 = np.clip(bounds[..., 0], 0, rows)
    r1 = np.clip(bounds[..., 1], r0, rows)
    c0 = np.clip(bounds[..., 2], 0, cols)
    c1 = np.clip(bounds[..., 3], c0, cols)
    return np.stack([r0, r1, c0, c1], axis=-1)


def box_sums(values: FloatArray, clipped: NDArray[np.int64]) -> FloatArray:
    """Sum of ``values`` over each clipped rectangle, by an integral image."""
    integral = np.zeros((values.shape[0] + 1, values.shape[1] + 1))
    integral[1:, 1:] = values.cumsum(axis=0).cumsum(axis=1)
    r0, r1, c0, c1 = (clipped[..., k] for k in range(4))
    result: FloatArray = integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0]
    return result


@dataclass(frozen=True)
class MapFactors:
    """What the look-ahead squares see of the map itself; fixed for a field.

    ``znum``: 8-connected components of obstacle/water cells inside each square;
    ``zdx``: their cells; ``ms``: in-grid cells of the square; ``bounds``: the clipped
    rectangles, kept for the per-cruise box sums of W and D.
    """

    side: int
    bounds: NDArray[np.int64]
    ms: FloatArray
    znum: FloatArray
    zdx: FloatArray


def map_factors(field: FieldGrid, side: int | None = None) -> MapFactors:
    """Compute `MapFactors` for every cell and direction (batched labelling)."""
    rows, cols = field.shape
    side = lookahead_side(rows, cols) if side is None else side
    if not 1 <= side <= 15:
        raise ParameterError(f"lookahead must be between 1 and 15 cells, got {side}")
    raw = square_bounds(rows, cols, side)
    clipped = _clip(raw, rows, cols)
    ms = ((clipped[..., 1] - clipped[..., 0]) * (clipped[..., 3] - clipped[..., 2])).astype(float)
    blocked = ~field.traversable
    zdx = box_sums(blocked.astype(float), clipped)
    # Every look-ahead square is a side x side window of the grid (padded with free cells
    # off the grid, so clipped parts count nothing); only its corner depends on the move.
    # Count the components of every window once, then look each move's corner up.
    padded = np.pad(blocked, side)
    windows = sliding_window_view(padded, (side, side))
    count = _components_per_window(windows)
    znum = count[raw[..., 0] + side, raw[..., 2] + side].astype(float)
    return MapFactors(side, clipped, ms, znum, zdx)


def _components_per_window(windows: NDArray[np.bool_]) -> NDArray[np.int64]:
    """8-connected components of True cells in each window of shape ``(p, q, s, s)``.

    The windows are tiled into one mosaic with a free row and column between them and
    the mosaic is labelled once: a component never spans two windows.
    """
    p, q, side, _ = windows.shape
    tiles = np.zeros((p, side + 1, q, side + 1), dtype=bool)
    tiles[:, :side, :, :side] = windows.transpose(0, 2, 1, 3)
    mosaic = tiles.reshape(p * (side + 1), q * (side + 1))
    labels, count = ndimage.label(mosaic, structure=_EIGHT)
    # Each label's window, read at one of its pixels.
    window_of_label = np.zeros(count + 1, dtype=np.int64)
    pixel_window = np.arange(p)[:, None, None, None] * q + np.arange(q)[None, None, :, None]
    window_of_label[labels.ravel()] = np.broadcast_to(pixel_window, tiles.shape).ravel()
    return np.bincount(window_of_label[1:], minlength=p * q).reshape(p, q)


def move_weights(
    field: FieldGrid,
    factors: MapFactors,
    target: Cell,
    *,
    weights: tuple[float, float, float, float],
    beta: float,
    wmap: FloatArray,
    drought: FloatArray,
    loss_unexplored: float,
    use_risk: bool,
) -> FloatArray:
    """Heuristic weight ``eta = L**beta / R`` of every move, shape ``(rows*cols, 8)``.

    ``L = max(l1 f1 + l2 f2 + l3 f3 + l4 f4, 1e-9)`` (docs/specification.md section 4) and ``R`` the
    Bayes conditional risk; illegal moves get 0. The ant multiplies by ``tau**alpha``.
    """
    rows, cols = field.shape
    trav = field.traversable
    l1, l2, l3, l4 = weights
    ms = np.maximum(factors.ms, 1.0)
    # f1: progress towards the target, exp(-(dist(j) - dist(i))), dist the driving
    # distance to the target around obstacles (docs/specification.md section 4).
    dist = distance_to(field, target).ravel()
    nb = field.neighbours()
    step = np.where(nb >= 0, dist[nb] - dist[:, None], 0.0)
    f1 = np.exp(-np.clip(step, -2.0, 2.0)).reshape(rows, cols, 8)
    f2 = np.where(factors.znum == 0, 1.0, 1.0 / np.maximum(factors.znum + factors.zdx, 1.0))
    likelihood = l1 * f1 + l2 * f2
    if l3:
        likelihood += l3 * box_sums(np.where(trav, drought, 0.0), factors.bounds) / ms
    if l4:
        likelihood += l4 * box_sums(np.where(trav, wmap, 0.0), factors.bounds) / ms
    eta = np.maximum(likelihood, 1e-9) ** beta
    if use_risk and loss_unexplored != 1.0:
        unexplored = box_sums((trav & (wmap == 1)).astype(float), factors.bounds) / ms
        eta /= loss_unexplored * unexplored + (1.0 - unexplored)
    table: FloatArray = eta.reshape(rows * cols, 8)
    table[field.neighbours() < 0] = 0.0
    return table
