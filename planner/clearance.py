"""Clearance: how far a point is from the edge of drivable ground, on a fine raster.

Routes are checked against it (how deep a predicted track enters obstacles or water) and
refill points are chosen with it (a rover that drives up to the water must have room to
turn round there).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner.grid import FieldGrid

__all__ = ["beyond_edge", "clearance_at", "clearance_map", "room_to_turn"]

SUPERSAMPLE = 8
#: Clearances are exact up to this many metres and clamped to +-REACH_M beyond it: every
#: question the planner and the rover guard ask is about a few metres.
REACH_M = 10.0
_TILE = 32  # cells a side of one lazily computed tile


def clearance_map(field: FieldGrid, *, edge: bool = True) -> NDArray[np.float64]:
    """Signed distance (metres) to the edge of drivable ground, ``SUPERSAMPLE`` per cell.

    Positive on drivable ground, negative inside obstacles, water or (with ``edge``)
    beyond the field's edge (the raster has a one-cell border of undrivable ground, or
    of drivable ground without ``edge``), clamped to ``+-REACH_M``. The whole raster,
    computed at once and cached per field: for a caller that must not compute it later
    (the rover link's thread). `clearance_at` computes only the tiles it is asked about.
    """
    key = _key(edge)
    if key not in field._cache:
        rows, cols = field.shape
        field._cache[key] = _signed_distance(field, 0, rows + 2, 0, cols + 2, edge)
    whole: NDArray[np.float64] = field._cache[key]
    return whole


def _key(edge: bool) -> str:
    return "clearance" if edge else "hazard clearance"


def _signed_distance(
    field: FieldGrid, r0: int, r1: int, c0: int, c1: int, edge: bool = True
) -> NDArray[np.float64]:
    """`clearance_map` over cells ``[r0, r1) x [c0, c1)`` of the one-cell-padded field, for
    pixels at least ``REACH_M`` inside the window (or at the field's edge): any undrivable
    pixel nearer than that lies inside the window."""
    k = SUPERSAMPLE
    padded = np.pad(field.traversable, 1, constant_values=not edge)
    free = np.kron(padded[r0:r1, c0:c1], np.ones((k, k), dtype=bool))
    pixel = field.cell_size / k
    far = REACH_M + pixel
    inside = ndimage.distance_transform_edt(free) * pixel if (~free).any() else far
    outside = ndimage.distance_transform_edt(~free) * pixel if free.any() else far
    # A pixel's distance to the nearest pixel of the other kind is one pixel more than
    # its centre's distance to the edge between them, on either side of it.
    signed = np.where(free, inside - pixel / 2, pixel / 2 - outside)
    return np.clip(signed, -REACH_M, REACH_M)


def _tile(field: FieldGrid, ti: int, tj: int, edge: bool) -> NDArray[np.float64]:
    tiles: dict[tuple[int, int], NDArray[np.float64]] = field._cache.setdefault(
        f"{_key(edge)} tiles", {}
    )
    if (ti, tj) not in tiles:
        rows, cols = field.shape
        margin = math.ceil(REACH_M / field.cell_size) + 1
        r0, c0 = ti * _TILE, tj * _TILE
        wr0, wc0 = max(r0 - margin, 0), max(c0 - margin, 0)
        window = _signed_distance(
            field,
            wr0,
            min(r0 + _TILE + margin, rows + 2),
            wc0,
            min(c0 + _TILE + margin, cols + 2),
            edge,
        )
        k = SUPERSAMPLE
        top, left = (r0 - wr0) * k, (c0 - wc0) * k
        tiles[ti, tj] = window[top : top + _TILE * k, left : left + _TILE * k]
    return tiles[ti, tj]


def clearance_at(
    field: FieldGrid,
    rows: NDArray[np.float64],
    cols: NDArray[np.float64],
    *,
    edge: bool = True,
    edge_m: float = 0.0,
) -> NDArray[np.float64]:
    """Clearance (metres) at cell-centre coordinates (an integer pair is a cell's centre).

    The values of `clearance_map` (``edge`` as there), computed tile by tile where asked
    (a 400x400 field's whole raster is 10 million pixels; a route or a pond's shore
    touches a few tiles). With ``edge_m``, the field's edge counts as ``edge_m`` metres
    further out than it is (headland a rover may use), water and obstacles as they are.
    """
    if edge and edge_m > 0:
        hazards = clearance_at(field, rows, cols, edge=False)
        n_rows, n_cols = field.shape
        r, c = np.asarray(rows, dtype=np.float64), np.asarray(cols, dtype=np.float64)
        inside = np.minimum(
            np.minimum(r + 0.5, n_rows - 0.5 - r), np.minimum(c + 0.5, n_cols - 0.5 - c)
        )
        to_edge = np.where(inside > 0, inside * field.cell_size, -beyond_edge(field, r, c))
        edged: NDArray[np.float64] = np.minimum(hazards, to_edge + edge_m)
        return edged
    k = SUPERSAMPLE
    n_rows, n_cols = field.shape
    # Cell (r, c) covers [r - 0.5, r + 0.5) and the raster starts one cell before row 0.
    shape = np.shape(rows)
    i = np.clip(np.floor((np.ravel(rows) + 1.5) * k).astype(np.int64), 0, (n_rows + 2) * k - 1)
    j = np.clip(np.floor((np.ravel(cols) + 1.5) * k).astype(np.int64), 0, (n_cols + 2) * k - 1)
    whole = field._cache.get(_key(edge))
    if whole is not None:
        return np.asarray(whole[i, j]).reshape(shape)
    out = np.empty(i.shape)
    side = _TILE * k
    ti, tj = i // side, j // side
    for a, b in set(zip(ti.tolist(), tj.tolist(), strict=True)):
        here = (ti == a) & (tj == b)
        out[here] = _tile(field, a, b, edge)[i[here] - a * side, j[here] - b * side]
    return out.reshape(shape)


def beyond_edge(
    field: FieldGrid, rows: NDArray[np.float64], cols: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Metres beyond the field's edge (0 inside it) at cell-centre coordinates."""
    n_rows, n_cols = field.shape
    r, c = np.asarray(rows, dtype=np.float64), np.asarray(cols, dtype=np.float64)
    dr = np.maximum(np.maximum(-0.5 - r, r - (n_rows - 0.5)), 0.0)
    dc = np.maximum(np.maximum(-0.5 - c, c - (n_cols - 0.5)), 0.0)
    out: NDArray[np.float64] = np.hypot(dr, dc) * field.cell_size
    return out


def room_to_turn(field: FieldGrid, cells: NDArray[np.int64], radius: float) -> NDArray[np.bool_]:
    """Whether a circle of ``radius`` metres through each cell's centre fits on drivable ground.

    A rover that stops on such a cell can drive a loop from it and come back along the
    way it came; the loop may lie on any side of the cell.
    """
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if radius <= 0 or not len(cells):
        return np.ones(len(cells), dtype=bool)
    angles = np.arange(16) * (2 * math.pi / 16)
    # Centres of circles tangent at the cell centre, 16 around it, in cell units.
    dr = -np.cos(angles) * radius / field.cell_size
    dc = np.sin(angles) * radius / field.cell_size
    rows = cells[:, 0, None] + dr[None, :]
    cols = cells[:, 1, None] + dc[None, :]
    fits = clearance_at(field, rows.ravel(), cols.ravel()).reshape(rows.shape) >= radius
    return np.asarray(fits.any(axis=1))
