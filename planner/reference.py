"""A plain per-ant Python implementation of the colony: the oracle for small maps.

It follows docs/specification.md sections 3-5 one cell and one ant at a time, with no numpy in its
loops, and draws the same numbers as `planner._kernels` (each iteration's ant seeds from
the generator, then each ant's own splitmix64 stream), so that for the same ``eta`` and
seed it must find the very same paths. Two parts are shared on
purpose, and documented here so nobody mistakes them for independent checks:
``corridor_shortest_path`` (the local search, tested on its own) and the field's
``info`` total (numpy's pairwise sum, so both sides normalise by the same float).
`fieldant bench` times this against the compiled planner.
"""

from __future__ import annotations

import heapq
import math
from collections import deque

import numpy as np

from planner.grid import FieldGrid
from planner.optimal import corridor_shortest_path, shortest_path

DIRS = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]


def legal(field: FieldGrid, r: int, c: int, d: int) -> bool:
    rows, cols = field.shape
    free = field.traversable
    dr, dc = DIRS[d]
    a, b = r + dr, c + dc
    if not (0 <= a < rows and 0 <= b < cols) or not free[r, c] or not free[a, b]:
        return False
    return not (dr and dc) or (bool(free[a, c]) and bool(free[r, b]))


def square(rows: int, cols: int, j: tuple[int, int], d: int, side: int) -> list[tuple[int, int]]:
    """In-grid cells of FW(j) for a move in direction d (docs/specification.md section 3)."""
    dr, dc = DIRS[d]

    def along(x: int, step: int) -> range:
        if step > 0:
            return range(x, x + side)
        if step < 0:
            return range(x - side + 1, x + 1)
        return range(x - (side - 1) // 2, x + side // 2 + 1)

    return [
        (a, b) for a in along(j[0], dr) for b in along(j[1], dc) if 0 <= a < rows and 0 <= b < cols
    ]


def components(cells: set[tuple[int, int]]) -> int:
    """8-connected components of a set of cells, by breadth-first search."""
    seen: set[tuple[int, int]] = set()
    count = 0
    for cell in cells:
        if cell in seen:
            continue
        count += 1
        queue = deque([cell])
        seen.add(cell)
        while queue:
            r, c = queue.popleft()
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    n = (r + dr, c + dc)
                    if n in cells and n not in seen:
                        seen.add(n)
                        queue.append(n)
    return count


def driving_distance(field: FieldGrid, target: tuple[int, int]) -> list[list[float]]:
    """Distance in cells from every cell to ``target`` over legal moves (heap Dijkstra).

    Cells cut off from the target get the largest finite distance plus one.
    """
    rows, cols = field.shape
    dist = [[math.inf] * cols for _ in range(rows)]
    dist[target[0]][target[1]] = 0.0
    heap = [(0.0, target)]
    while heap:
        here, (r, c) = heapq.heappop(heap)
        if here > dist[r][c]:
            continue
        for d in range(8):
            # Every legal move is legal backwards too, so distances *to* the target are
            # distances *from* it.
            if legal(field, r, c, d):
                a, b = r + DIRS[d][0], c + DIRS[d][1]
                there = here + (math.sqrt(2.0) if DIRS[d][0] and DIRS[d][1] else 1.0)
                if there < dist[a][b]:
                    dist[a][b] = there
                    heapq.heappush(heap, (there, (a, b)))
    far = max((x for row in dist for x in row if x < math.inf), default=0.0) + 1.0
    return [[x if x < math.inf else far for x in row] for row in dist]


def eta_table(
    field: FieldGrid,
    target: tuple[int, int],
    weights: tuple[float, float, float, float],
    beta: float,
    wmap: np.ndarray,
    drought: np.ndarray,
    loss_unexplored: float,
    use_risk: bool,
    side: int,
) -> list[list[float]]:
    """``eta[i][d] = L**beta / R`` for every cell and direction, one square at a time."""
    rows, cols = field.shape
    free = field.traversable
    l1, l2, l3, l4 = weights
    table = [[0.0] * 8 for _ in range(rows * cols)]
    dist = driving_distance(field, target)
    for r in range(rows):
        for c in range(cols):
            for d in range(8):
                if not legal(field, r, c, d):
                    continue
                j = (r + DIRS[d][0], c + DIRS[d][1])
                cells = square(rows, cols, j, d, side)
                ms = len(cells)
                blocked = {x for x in cells if not free[x]}
                znum = components(blocked)
                step = dist[j[0]][j[1]] - dist[r][c]
                f1 = math.exp(-min(max(step, -2.0), 2.0))
                f2 = 1.0 if znum == 0 else 1.0 / (znum + len(blocked))
                f3 = sum(float(drought[x]) for x in cells if free[x]) / ms
                f4 = sum(float(wmap[x]) for x in cells if free[x]) / ms
                likelihood = max(l1 * f1 + l2 * f2 + l3 * f3 + l4 * f4, 1e-9)
                risk = 1.0
                if use_risk:
                    p_u = sum(1 for x in cells if free[x] and wmap[x] == 1) / ms
                    risk = loss_unexplored * p_u + 1.0 * (1.0 - p_u)
                table[r * cols + c][d] = likelihood**beta / risk
    return table


def _neighbours(field: FieldGrid) -> list[list[int]]:
    rows, cols = field.shape
    return [
        [
            (r + DIRS[d][0]) * cols + c + DIRS[d][1] if legal(field, r, c, d) else -1
            for d in range(8)
        ]
        for r in range(rows)
        for c in range(cols)
    ]


def _length(path: list[int], cols: int) -> float:
    total = 0.0
    for a, b in zip(path, path[1:], strict=False):
        total += math.sqrt(2.0) if (a // cols != b // cols and a % cols != b % cols) else 1.0
    return total


def _gain(path: list[int], rows: int, cols: int, radius: int, info: list[float]) -> float:
    covered: set[int] = set()
    gain = 0.0
    for cell in path:
        r0, c0 = divmod(cell, cols)
        for r in range(max(r0 - radius, 0), min(r0 + radius + 1, rows)):
            for c in range(max(c0 - radius, 0), min(c0 + radius + 1, cols)):
                if r * cols + c not in covered:
                    covered.add(r * cols + c)
                    gain += info[r * cols + c]
    return gain


_MASK = (1 << 64) - 1


def uniform(state: int) -> tuple[int, float]:
    """splitmix64, as `planner._kernels.uniform`: the next state and a draw in [0, 1)."""
    state = (state + 0x9E3779B97F4A7C15) & _MASK
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    z ^= z >> 31
    return state, (z >> 11) * 2.0**-53


def walk(
    nb: list[list[int]],
    eta: list[list[float]],
    tau: list[list[float]],
    alpha: float,
    start: int,
    target: int,
    q0: float,
    max_moves: int,
    seed: int,
) -> list[int] | None:
    """One ant: candidates, q0 choice or roulette (one draw a move), step back at dead ends."""
    state = seed
    path = [start]
    visited = {start}
    moves = 0
    while path and path[-1] != target:
        if moves >= max_moves:
            return None
        moves += 1
        cur = path[-1]
        weights = [0.0] * 8
        total, best_w, best_d = 0.0, -1.0, -1
        for d in range(8):
            j = nb[cur][d]
            if j < 0 or j in visited:
                continue
            t = tau[cur][d]
            weights[d] = eta[cur][d] * (t if alpha == 1.0 else t**alpha)
            total += weights[d]
            if weights[d] > best_w:
                best_w, best_d = weights[d], d
        if best_d < 0:
            path.pop()
            continue
        state, u = uniform(state)
        if u < q0:
            choice = best_d
        else:
            x = (u - q0) / (1.0 - q0) * total
            acc, choice = 0.0, best_d
            for d in range(8):
                if weights[d] > 0.0:
                    acc += weights[d]
                    choice = d
                    if acc > x:
                        break
        nxt = nb[cur][choice]
        visited.add(nxt)
        path.append(nxt)
    return path or None


def run_colony_reference(
    field: FieldGrid,
    start: tuple[int, int],
    target: tuple[int, int],
    eta: list[list[float]],
    info: np.ndarray,
    *,
    ants: int,
    iterations: int,
    rng: np.random.Generator,
    alpha: float = 1.0,
    q: float = 0.02,
    rho: float = 0.2,
    tau0: float = 0.1,
    tau_min: float = 0.01,
    tau_max: float = 10.0,
    elite: float = 10.0,
    q0: float = 0.2,
    kappa: float = 0.0,
    spray_radius: int = 1,
) -> tuple[list[int], float, list[tuple[float, float, int]]]:
    """Best path (flat cells), its length and per-iteration (best cost, best length, arrived)."""
    optimal, _ = shortest_path(field, start, target)
    rows, cols = field.shape
    n = rows * cols
    nb = _neighbours(field)
    s, t = start[0] * cols + start[1], target[0] * cols + target[1]
    tau = [[tau0] * 8 for _ in range(n)]
    info_list = [float(v) for v in np.ravel(info)]
    info_total = float(np.sum(info))
    share = kappa / info_total if info_total > 0 else 0.0
    best: list[int] | None = None
    best_cost = best_length = math.inf
    record: list[tuple[float, float, int]] = []
    for _ in range(iterations):
        seeds = rng.integers(0, 2**63, size=ants).tolist()
        paths = [walk(nb, eta, tau, alpha, s, t, q0, n, seed) for seed in seeds]
        lengths = [_length(p, cols) if p else math.inf for p in paths]
        gains = [
            _gain(p, rows, cols, spray_radius, info_list) if p and share > 0 else 0.0 for p in paths
        ]
        costs = [length * (1.0 - share * g) for length, g in zip(lengths, gains, strict=True)]
        for row in tau:
            for d in range(8):
                row[d] *= 1.0 - rho
        if any(p is not None for p in paths):
            ib = min(range(ants), key=lambda k: costs[k])
            chosen = paths[ib]
            assert chosen is not None  # an arrived ant has the least (finite) cost
            cells = np.array([divmod(x, cols) for x in chosen])
            better = corridor_shortest_path(field, cells)
            straightened = [int(a) * cols + int(b) for a, b in better]
            paths[ib] = straightened
            lengths[ib] = _length(straightened, cols)
            gains[ib] = _gain(straightened, rows, cols, spray_radius, info_list)
            costs[ib] = lengths[ib] * (1.0 - share * gains[ib])
            for k, p in enumerate(paths):
                if p is not None:
                    _deposit(tau, nb, p, q * optimal / costs[k])
            kb = min(range(ants), key=lambda k: costs[k])
            if costs[kb] < best_cost:
                best, best_cost, best_length = list(paths[kb]), costs[kb], lengths[kb]  # type: ignore[arg-type]
        if best is not None and elite > 0:
            _deposit(tau, nb, best, elite * q * optimal / best_cost)
        for row in tau:
            for d in range(8):
                row[d] = min(max(row[d], tau_min), tau_max)
        record.append((best_cost, best_length, sum(p is not None for p in paths)))
    assert best is not None, "no ant arrived"
    return best, best_length, record


def _deposit(tau: list[list[float]], nb: list[list[int]], path: list[int], amount: float) -> None:
    for a, b in zip(path, path[1:], strict=False):
        tau[a][nb[a].index(b)] += amount
