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

__all__ = ["clearance_at", "clearance_map", "room_to_turn"]

SUPERSAMPLE = 8


def clearance_map(field: FieldGrid) -> NDArray[np.float64]:
    """Signed distance (metres) to the edge of drivable ground, ``SUPERSAMPLE`` per cell.

    Positive on drivable ground, negative inside obstacles, water or beyond the field's
    edge (the raster has a one-cell border of undrivable ground). Cached per field.
    """
    cached = field._cache.get("clearance")
    if cached is not None:
        return cached  # type: ignore[no-any-return]
    k = SUPERSAMPLE
    block = np.ones((k, k), dtype=bool)
    free = np.pad(np.kron(field.traversable, block), k, constant_values=False)
    pixel = field.cell_size / k
    inside = ndimage.distance_transform_edt(free) * pixel
    outside = ndimage.distance_transform_edt(~free) * pixel
    signed: NDArray[np.float64] = np.where(free, inside, -outside) - pixel / 2
    field._cache["clearance"] = signed
    return signed


def clearance_at(
    field: FieldGrid, rows: NDArray[np.float64], cols: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Clearance (metres) at cell-centre coordinates (an integer pair is a cell's centre)."""
    raster = clearance_map(field)
    k = SUPERSAMPLE
    # Cell (r, c) covers [r - 0.5, r + 0.5) and the raster starts one cell before row 0.
    i = np.clip(np.floor((np.asarray(rows) + 1.5) * k).astype(np.int64), 0, raster.shape[0] - 1)
    j = np.clip(np.floor((np.asarray(cols) + 1.5) * k).astype(np.int64), 0, raster.shape[1] - 1)
    return raster[i, j]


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
