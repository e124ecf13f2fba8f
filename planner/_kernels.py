"""Compiled inner loops of the colony (numba, cached on disk).

Everything per map is precomputed in numpy (`planner.factors`); these loops only look up
the iteration's choice weights ``tau**alpha * eta`` and draw random numbers. The ants of
an iteration are independent (pheromone changes only between iterations), so they walk
in parallel threads; each ant draws from its own splitmix64 stream, seeded from the
plan's `numpy.random.Generator`, so a seed reproduces a plan exactly whatever the number
of threads. `planner.reference` is a plain-Python twin of these loops, draw for draw.
"""

from __future__ import annotations

import math
import threading

import numba
import numpy as np
from numba import njit, prange

# Numba's default layer here would be GNU OpenMP, which deadlocks a process forked after a
# parallel region; the workqueue layer is fork-safe but not thread-safe, so launches are
# serialised by LAUNCH (two plans in one process take turns; worker processes each have
# their own).
if numba.config.THREADING_LAYER == "default":  # type: ignore[attr-defined]
    numba.config.THREADING_LAYER = "workqueue"  # type: ignore[attr-defined]
LAUNCH = threading.Lock()

# Shared with the reference implementation: clockwise from north, as grid.DIRECTIONS.
_DR = np.array([-1, -1, 0, 1, 1, 1, 0, -1], dtype=np.int64)
_DC = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)
# The direction of a step from its row and column differences, at (dr + 1) * 3 + (dc + 1).
_DIR_OF = np.array([7, 0, 1, 6, -1, 2, 5, 4, 3], dtype=np.int64)
_SQRT2 = math.sqrt(2.0)
# splitmix64 (Steele, Lea and Flood 2014): a 64-bit state per ant, 53 bits a draw.
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_UNIT = 2.0**-53


@njit(cache=True)
def uniform(state):  # type: ignore[no-untyped-def]
    """The next splitmix64 state and a uniform draw in [0, 1) from it."""
    state = state + _GOLDEN
    z = state
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    z = z ^ (z >> np.uint64(31))
    return state, float(z >> np.uint64(11)) * _UNIT


@njit(cache=True)
def walk_ant(  # type: ignore[no-untyped-def]
    nb, choice_weight, start, target, q0, max_moves, seed, visited, stamp, path, weights
):
    """Walk one ant from ``start``; return its path size, or -1 if it is lost.

    ``choice_weight[cell, d]`` is ``tau**alpha * eta`` of the move (fixed for an
    iteration, so the caller multiplies once: one table to read per step, not two).

    ``visited[cell] == stamp`` marks cells this ant entered (dead ends included, so a
    dead end is never re-entered); ``path`` receives the cells of its simple path. One
    draw ``u`` a move decides both ways: ``u < q0`` takes the best move, otherwise
    ``(u - q0) / (1 - q0)``, uniform again, spins the roulette wheel.
    """
    state = np.uint64(seed)
    path[0] = start
    size = 1
    visited[start] = stamp
    cur = start
    moves = 0
    while cur != target:
        if moves >= max_moves:
            return -1
        moves += 1
        total = 0.0
        best_w = -1.0
        best_d = -1
        for d in range(8):
            j = nb[cur, d]
            if j < 0 or visited[j] == stamp:
                weights[d] = 0.0
                continue
            w = choice_weight[cur, d]
            weights[d] = w
            total += w
            if w > best_w:
                best_w = w
                best_d = d
        if best_d < 0:
            # Dead end: step back; the dead end stays marked as visited.
            size -= 1
            if size == 0:
                return -1
            cur = path[size - 1]
            continue
        state, u = uniform(state)
        if u < q0:
            choice = best_d
        else:
            x = (u - q0) / (1.0 - q0) * total
            acc = 0.0
            choice = best_d
            for d in range(8):
                if weights[d] > 0.0:
                    acc += weights[d]
                    choice = d
                    if acc > x:
                        break
        cur = nb[cur, choice]
        visited[cur] = stamp
        path[size] = cur
        size += 1
    return size


@njit(cache=True)
def flat_path_length(path, size, cols):  # type: ignore[no-untyped-def]
    """Length in cells of the first ``size`` flat cells of ``path``."""
    length = 0.0
    for k in range(1, size):
        a = path[k - 1]
        b = path[k]
        if a // cols != b // cols and a % cols != b % cols:
            length += _SQRT2
        else:
            length += 1.0
    return length


@njit(cache=True)
def path_gain(path, size, rows, cols, radius, info, covered, stamp):  # type: ignore[no-untyped-def]
    """Sum of ``info`` over cells within Chebyshev ``radius`` of the path, each once."""
    gain = 0.0
    for k in range(size):
        r0 = path[k] // cols
        c0 = path[k] % cols
        for r in range(max(r0 - radius, 0), min(r0 + radius + 1, rows)):
            for c in range(max(c0 - radius, 0), min(c0 + radius + 1, cols)):
                cell = r * cols + c
                if covered[cell] != stamp:
                    covered[cell] = stamp
                    gain += info[cell]
    return gain


@njit(cache=True)
def walk_lane(  # type: ignore[no-untyped-def]
    nb,
    choice_weight,
    start,
    target,
    q0,
    max_moves,
    seeds,
    visited,
    covered,
    stamp0,
    paths,
    sizes,
    lengths,
    gains,
    rows,
    cols,
    radius,
    info,
    lane,
    lanes,
):
    """Walk ants ``lane, lane + lanes, ...`` of one iteration in this thread; fill their
    ``sizes`` (-1 lost), ``lengths`` and ``gains``. Ant ``k`` draws from ``seeds[k]``;
    ``visited`` and ``covered`` are this lane's stamp arrays. ``radius < 0`` skips the
    information gain (cruise 1 and the classic colony weigh none)."""
    weights = np.zeros(8)
    for k in range(lane, paths.shape[0], lanes):
        stamp = stamp0 + k
        size = walk_ant(
            nb,
            choice_weight,
            start,
            target,
            q0,
            max_moves,
            seeds[k],
            visited,
            stamp,
            paths[k],
            weights,
        )
        sizes[k] = size
        if size > 0:
            lengths[k] = flat_path_length(paths[k], size, cols)
            if radius >= 0:
                gains[k] = path_gain(paths[k], size, rows, cols, radius, info, covered, stamp)
        else:
            lengths[k] = np.inf
            gains[k] = 0.0


@njit(cache=True, parallel=True)
def walk_colony(  # type: ignore[no-untyped-def]
    nb,
    choice_weight,
    start,
    target,
    q0,
    max_moves,
    seeds,
    visited,
    covered,
    stamp0,
    paths,
    sizes,
    lengths,
    gains,
    rows,
    cols,
    radius,
    info,
):
    """`walk_lane` for every lane at once, a thread each (``lanes`` the rows of
    ``visited`` and ``covered``). The ants are the same whatever the lanes: each has its
    own stream and stamps. Call under `LAUNCH`."""
    lanes = visited.shape[0]
    for lane in prange(lanes):
        walk_lane(
            nb,
            choice_weight,
            start,
            target,
            q0,
            max_moves,
            seeds,
            visited[lane],
            covered[lane],
            stamp0,
            paths,
            sizes,
            lengths,
            gains,
            rows,
            cols,
            radius,
            info,
            lane,
            lanes,
        )


@njit(cache=True)
def deposit(tau, cols, path, size, amount):  # type: ignore[no-untyped-def]
    """Add ``amount`` to the pheromone of every directed edge of ``path``.

    A step's direction comes from the difference of its flat cells (`_DIR_OF`), not
    from a search of the neighbour table: a 10,000-cell route deposits 100 times an
    iteration. A neighbour differs by ``dr * cols + dc`` with ``dr, dc`` in -1..1, so
    with three columns or more a difference below -1 is a row up and above 1 a row down;
    narrower grids divide.
    """
    for k in range(1, size):
        a = path[k - 1]
        b = path[k]
        step = b - a
        if cols < 3:
            d = _DIR_OF[(b // cols - a // cols + 1) * 3 + (b % cols - a % cols + 1)]
        elif step < -1:
            d = _DIR_OF[step + cols + 1]
        elif step > 1:
            d = _DIR_OF[step - cols + 7]
        else:
            d = _DIR_OF[step + 4]
        tau[a, d] += amount


@njit(cache=True)
def deposit_all(tau, cols, paths, sizes, amounts):  # type: ignore[no-untyped-def]
    """`deposit` for every ant with ``sizes[k] > 0``."""
    for k in range(paths.shape[0]):
        if sizes[k] > 0:
            deposit(tau, cols, paths[k], sizes[k], amounts[k])


@njit(cache=True)
def unwind(pred, s, t):  # type: ignore[no-untyped-def]
    """The nodes from ``s`` to ``t`` along a predecessor array (scipy.sparse.csgraph's)."""
    count = 1
    v = t
    while v != s:
        v = pred[v]
        count += 1
    order = np.empty(count, dtype=np.int64)
    v = t
    for k in range(count - 1, -1, -1):
        order[k] = v
        if k:
            v = pred[v]
    return order


@njit(cache=True, parallel=True)
def clip_and_weigh(tau, eta, tau_min, tau_max, choice):  # type: ignore[no-untyped-def]
    """Clip ``tau`` to [tau_min, tau_max] in place and set ``choice = eta * tau`` (alpha 1):
    one pass over both tables instead of numpy's two and a 10 MB temporary on a 400x400
    field, with the same numbers. Call under `LAUNCH`."""
    for cell in prange(tau.shape[0]):
        for d in range(8):
            t = min(max(tau[cell, d], tau_min), tau_max)
            tau[cell, d] = t
            choice[cell, d] = eta[cell, d] * t
