"""Shortest paths on the 8-connected grid (scipy.sparse.csgraph).

The Dijkstra optimum is the lower bound every plan is measured against; the same graph
serves the connectivity check, the refill detours and the colony's local search.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, dijkstra

from planner import _kernels
from planner.errors import NoPathError
from planner.grid import STEP_LENGTHS, Cell, FieldGrid

__all__ = [
    "corridor_shortest_path",
    "distance_to",
    "grid_graph",
    "path_length",
    "require_reachable",
    "shortest_path",
]


def grid_graph(field: FieldGrid) -> csr_matrix:
    """Sparse ``(n, n)`` matrix of legal moves weighted 1 or sqrt(2) (cached per field)."""
    cached = field._cache.get("graph")
    if cached is not None:
        return cached
    nb = field.neighbours()
    src, d = np.nonzero(nb >= 0)
    n = nb.shape[0]
    graph = csr_matrix((STEP_LENGTHS[d], (src, nb[src, d])), shape=(n, n))
    field._cache["graph"] = graph
    return graph


def path_length(path: NDArray[np.int64] | list[Cell]) -> float:
    """Length in cells of a path of (row, col) cells (1 a straight step, sqrt(2) a diagonal)."""
    cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    if len(cells) < 2:
        return 0.0
    steps = np.abs(np.diff(cells, axis=0))
    return float(np.where(steps.sum(axis=1) == 2, np.sqrt(2.0), 1.0).sum())


def require_reachable(field: FieldGrid, start: Cell, target: Cell) -> None:
    """Check that a rover can drive from ``start`` to ``target`` (breadth-first, csgraph).

    Parameters
    ----------
    field : FieldGrid
        The map; obstacles and water are impassable, corners are not cut.
    start, target : tuple of int
        ``(row, col)`` cells.

    Raises
    ------
    NoPathError
        When obstacles or water cut ``target`` off; the message names both cells.
    """
    cols = field.shape[1]
    reached = breadth_first_order(
        grid_graph(field), start[0] * cols + start[1], directed=True, return_predecessors=False
    )
    if target[0] * cols + target[1] not in set(reached.tolist()):
        raise NoPathError(
            f"target {tuple(target)} cannot be reached from start {tuple(start)}: "
            "obstacles or water cut it off"
        )


def distance_to(field: FieldGrid, target: Cell) -> NDArray[np.float64]:
    """``(rows, cols)`` driving distance in cells from every cell to ``target``.

    Dijkstra from ``target`` on the grid graph (moves are legal both ways, so the graph is
    symmetric); cells cut off from the target get the largest finite distance plus one.
    Cached per field and target: every round of a plan steers towards the same target.
    """
    key = f"distance_to {target[0]},{target[1]}"
    if key not in field._cache:
        cols = field.shape[1]
        dist = dijkstra(grid_graph(field), indices=target[0] * cols + target[1])
        finite = np.isfinite(dist)
        dist[~finite] = (dist[finite].max() if finite.any() else 0.0) + 1.0
        field._cache[key] = dist.reshape(field.shape)
    result: NDArray[np.float64] = field._cache[key]
    return result


def shortest_path(field: FieldGrid, start: Cell, target: Cell) -> tuple[float, NDArray[np.int64]]:
    """The shortest 8-connected path from ``start`` to ``target`` (Dijkstra, csgraph).

    Parameters
    ----------
    field : FieldGrid
        The map; obstacles and water are impassable, diagonal moves cost sqrt(2).
    start, target : tuple of int
        ``(row, col)`` cells.

    Returns
    -------
    length : float
        In cells.
    path : ndarray of int, shape (k, 2)
        The cells from ``start`` to ``target``.

    Raises
    ------
    CellError
        If ``start`` or ``target`` is outside the field or not traversable.
    NoPathError
        If obstacles or water cut ``target`` off from ``start``.
    """
    field.check_cell(start, "start")
    field.check_cell(target, "target")
    cols = field.shape[1]
    s, t = start[0] * cols + start[1], target[0] * cols + target[1]
    dist, pred = dijkstra(grid_graph(field), indices=s, return_predecessors=True)
    if not np.isfinite(dist[t]):
        raise NoPathError(
            f"target {tuple(target)} cannot be reached from start {tuple(start)}: "
            "obstacles or water cut it off"
        )
    return float(dist[t]), _unwind(pred, s, t, np.arange(pred.size), cols)


def _unwind(
    pred: NDArray[np.int32], s: int, t: int, nodes: NDArray[np.int64], cols: int
) -> NDArray[np.int64]:
    flat = nodes[_kernels.unwind(pred, s, t)]  # compiled: a spiral's route is 10,000 cells
    return np.stack([flat // cols, flat % cols], axis=1)


def corridor_shortest_path(
    field: FieldGrid, path: NDArray[np.int64], width: int = 1
) -> NDArray[np.int64]:
    """Shortest path between the ends of ``path`` using only cells near it.

    The corridor is every traversable cell within Chebyshev distance ``width`` of a cell of
    ``path``; the result is never longer than ``path`` itself (which lies in the corridor).
    """
    rows, cols = field.shape
    near = np.zeros((rows + 2 * width, cols + 2 * width), dtype=bool)
    r, c = path[:, 0] + width, path[:, 1] + width
    for dr in range(-width, width + 1):
        for dc in range(-width, width + 1):
            near[r + dr, c + dc] = True
    corridor = near[width : width + rows, width : width + cols] & field.traversable
    nodes = np.flatnonzero(corridor)
    # The corridor's own graph, straight from the neighbour table (cheaper than slicing
    # the field's sparse matrix twice): moves whose both ends lie in the corridor.
    local = np.full(rows * cols + 1, -1, dtype=np.int64)  # slot -1 catches illegal moves
    local[nodes] = np.arange(nodes.size)
    dest = local[field.neighbours()[nodes]]
    src, d = np.nonzero(dest >= 0)
    sub = csr_matrix((STEP_LENGTHS[d], (src, dest[src, d])), shape=(nodes.size, nodes.size))
    s = int(local[path[0, 0] * cols + path[0, 1]])
    t = int(local[path[-1, 0] * cols + path[-1, 1]])
    _, pred = dijkstra(sub, indices=s, return_predecessors=True)
    return _unwind(pred, s, t, nodes, cols)
