"""One colony run: ants walk, pheromone evaporates and is deposited, the best path wins.

docs/specification.md sections 4-5. The per-map work (move weights ``eta``) is done by the caller in
numpy; the ants' walks run in the compiled loops of `planner._kernels`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, fields

import numba
import numpy as np
from numpy.typing import NDArray

from planner import _kernels
from planner.errors import ParameterError, PlanCancelled, SearchError
from planner.grid import Cell, FieldGrid
from planner.optimal import corridor_shortest_path, shortest_path

__all__ = [
    "ColonyParams",
    "ColonyResult",
    "Convergence",
    "Progress",
    "load_kernels",
    "run_colony",
]

#: An iteration whose ants walk at least this many moves (ants x the optimum's cells)
#: walks them in parallel threads; a shorter one walks them in this thread, where
#: starting the threads would cost more than they save (30x30: 0.4 ms an iteration).
PARALLEL_MOVES = 20_000

#: ``callback(iteration, iterations, best_length)``; return False to cancel the plan.
Progress = Callable[[int, int, float], "bool | None"]


@dataclass(frozen=True)
class ColonyParams:
    """Colony parameters with the defaults of docs/specification.md; every value range-checked."""

    ants: int = 100
    iterations: int = 100
    alpha: float = 1.0
    beta: float = 1.0
    q: float = 0.02
    rho: float = 0.2
    tau0: float = 0.1
    tau_min: float = 0.01
    tau_max: float = 10.0
    elite: float = 10.0
    q0: float = 0.2
    kappa: float = 0.5
    patience: int = 30

    def __post_init__(self) -> None:
        ranges: dict[str, tuple[float, float]] = {
            "ants": (1, 10_000),
            "iterations": (1, 10_000),
            "alpha": (0.0, 10.0),
            "beta": (0.0, 10.0),
            "q": (1e-9, 1e9),
            "rho": (1e-9, 1.0),
            "tau0": (1e-9, 1e9),
            "tau_min": (1e-12, 1e9),
            "tau_max": (1e-12, 1e12),
            "elite": (0.0, 1e6),
            "q0": (0.0, 1.0),
            "kappa": (0.0, 1.0),
            "patience": (0, 10_000),
        }
        for f in fields(self):
            value = getattr(self, f.name)
            lo, hi = ranges[f.name]
            if f.type == "int" and (isinstance(value, bool) or not isinstance(value, int)):
                raise ParameterError(f"{f.name} must be a whole number, got {value!r}")
            if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
                raise ParameterError(f"{f.name} must be in [{lo:g}, {hi:g}], got {value!r}")
        if self.tau_min > self.tau_max:
            raise ParameterError(f"tau_min {self.tau_min} must not exceed tau_max {self.tau_max}")


@dataclass(frozen=True)
class Convergence:
    """Per-iteration record (paper Fig. 4): best-so-far cost J and length, mean, arrivals."""

    best_cost: NDArray[np.float64]
    best_length: NDArray[np.float64]
    mean_length: NDArray[np.float64]
    arrived: NDArray[np.int64]

    @property
    def iterations_to_converge(self) -> int:
        """First iteration (1-based) whose best-so-far cost is within 1 % of the final one."""
        final = self.best_cost[-1]
        return int(np.argmax(self.best_cost <= final * 1.01)) + 1


@dataclass(frozen=True)
class ColonyResult:
    path: NDArray[np.int64]
    length: float
    cost: float
    gain: float
    convergence: Convergence
    seconds: float


def moves_allowed(field: FieldGrid, optimal: float, kappa: float) -> int:
    """Moves an ant may make before it is lost (docs/specification.md section 4).

    A path longer than ``optimal / (1 - kappa)`` can never be a plan's best: its cost
    ``J = L (1 - kappa g)`` with ``g <= 1`` exceeds the shortest route's. An ant may make
    four times that many moves (room for steps back out of dead ends), and never more
    than ``rows * cols``. Without the bound, an ant that strays costs its iteration up to
    ``rows * cols`` moves: on a 400x400 random field 1.5 % of the ants took three quarters
    of the time.
    """
    rows, cols = field.shape
    if kappa >= 1.0:
        return rows * cols
    return int(min(rows * cols, math.ceil(4.0 * optimal / (1.0 - kappa)) + 8))


def run_colony(
    field: FieldGrid,
    start: Cell,
    target: Cell,
    eta: NDArray[np.float64],
    info: NDArray[np.float64],
    params: ColonyParams,
    rng: np.random.Generator,
    *,
    spray_radius: int = 1,
    kappa: float = 0.0,
    max_moves: int | None = None,
    optimal: float | None = None,
    parallel: bool | None = None,
    callback: Progress | None = None,
) -> ColonyResult:
    """Run ``params.iterations`` iterations of ``params.ants`` ants from a fresh colony.

    ``eta`` is the move weight table of `planner.factors.move_weights`; ``info`` the
    per-cell information an ant gathers (``l3*D + l4*max(W, 0)`` on crop cells). The
    caller has checked that ``target`` is reachable. An ant is lost after ``max_moves``
    moves (default ``rows * cols``; `plan` passes `moves_allowed`). ``optimal`` is the
    shortest route's length in cells (found here when not given): an ant deposits
    ``Q * optimal / J``, so pheromone has one scale on every field size (docs/specification.md
    section 5). ``parallel`` walks the ants in threads or in this one (None: threads when an
    iteration's walks make `PARALLEL_MOVES` moves or more); the result is the same.
    """
    began = time.perf_counter()
    if optimal is None:
        optimal, _ = shortest_path(field, start, target)
    unit = params.q * optimal
    rows, cols = field.shape
    n = rows * cols
    nb = field.neighbours()
    s, t = start[0] * cols + start[1], target[0] * cols + target[1]
    max_size = int(field.traversable.sum()) + 1
    tau = np.full((n, 8), params.tau0)
    # The iteration's choice weights tau**alpha * eta, updated where tau is clipped.
    choice = eta * tau if params.alpha == 1.0 else eta * tau**params.alpha
    paths = np.zeros((params.ants, max_size), dtype=np.int64)
    sizes = np.zeros(params.ants, dtype=np.int64)
    lengths = np.zeros(params.ants)
    gains = np.zeros(params.ants)
    # Threads pay off only when an iteration's walks are long (docs/planner.md).
    if parallel is None:
        parallel = params.ants * optimal >= PARALLEL_MOVES
    lanes = min(params.ants, numba.get_num_threads()) if parallel else 1
    # Stamps: one per ant and local search, at most 10^8 + 10^4 a round; int32 halves
    # what an ant's walk keeps in cache on a large field. A lane (thread) has its own.
    visited = np.zeros((lanes, n), dtype=np.int32)
    covered = np.zeros((lanes, n), dtype=np.int32)
    info = np.ascontiguousarray(info, dtype=np.float64).ravel()
    info_total = float(info.sum())
    share = kappa / info_total if info_total > 0 else 0.0
    record = np.zeros((params.iterations, 4))
    best_flat: NDArray[np.int64] | None = None
    best_cost = best_length = best_gain = math.inf
    stamp = 1
    improved_at = 0
    improved_cache: dict[bytes, tuple[NDArray[np.int64], float, float]] = {}

    for it in range(params.iterations):
        seeds = rng.integers(0, 2**63, size=params.ants)
        walk = (
            nb,
            choice,
            s,
            t,
            float(params.q0),
            n if max_moves is None else max_moves,
            seeds,
            visited,
            covered,
            stamp,
            paths,
            sizes,
            lengths,
            gains,
            rows,
            cols,
            spray_radius if share > 0 else -1,
            info,
        )
        if parallel:
            with _kernels.LAUNCH:
                _kernels.walk_colony(*walk)
        else:
            _kernels.walk_lane(*walk[:7], visited[0], covered[0], *walk[9:], 0, 1)
        stamp += params.ants
        arrived = sizes > 0
        costs = lengths * (1.0 - share * gains)
        tau *= 1.0 - params.rho
        if arrived.any():
            # Local search: the iteration's best path becomes the shortest path in its
            # corridor before it deposits (docs/specification.md section 5).
            ib = int(np.argmin(costs))
            key = paths[ib, : sizes[ib]].tobytes()
            if key not in improved_cache:
                cells = np.stack(np.divmod(paths[ib, : sizes[ib]], cols), axis=1)
                better = corridor_shortest_path(field, cells)
                flat = better[:, 0] * cols + better[:, 1]
                length = _kernels.flat_path_length(flat, flat.size, cols)
                gain = _kernels.path_gain(
                    flat, flat.size, rows, cols, spray_radius, info, covered[0], stamp
                )
                stamp += 1
                improved_cache[key] = (flat, length, gain)
            flat, length, gain = improved_cache[key]
            paths[ib, : flat.size] = flat
            sizes[ib], lengths[ib], gains[ib] = flat.size, length, gain
            costs[ib] = length * (1.0 - share * gain)
            _kernels.deposit_all(tau, cols, paths, sizes, unit / costs)
            kb = int(np.argmin(costs))
            if costs[kb] < best_cost:
                improved_at = it
                best_flat = paths[kb, : sizes[kb]].copy()
                best_cost, best_length, best_gain = float(costs[kb]), lengths[kb], gains[kb]
        if best_flat is not None and params.elite > 0:
            _kernels.deposit(tau, cols, best_flat, best_flat.size, params.elite * unit / best_cost)
        if parallel and params.alpha == 1.0:
            with _kernels.LAUNCH:
                _kernels.clip_and_weigh(tau, eta, params.tau_min, params.tau_max, choice)
        else:
            np.clip(tau, params.tau_min, params.tau_max, out=tau)
            choice = eta * tau if params.alpha == 1.0 else eta * tau**params.alpha
        mean = float(lengths[arrived].mean()) if arrived.any() else math.nan
        record[it] = (best_cost, best_length, mean, int(arrived.sum()))
        done = it + 1
        if params.patience and it - improved_at >= params.patience and best_flat is not None:
            done = params.iterations  # stagnated: the round's remaining iterations are skipped
        if params.patience and share == 0.0 and best_length <= optimal * (1.0 + 1e-9):
            # Nothing to gather, so the cost is the length, and the best is the shortest
            # route there is: no later ant can beat it (docs/specification.md section 5).
            done = params.iterations
        if callback is not None and callback(done, params.iterations, best_length) is False:
            raise PlanCancelled(f"cancelled after iteration {it + 1} of {params.iterations}")
        if done == params.iterations:
            record = record[: it + 1]
            break

    if best_flat is None:
        raise SearchError(
            f"no ant reached target {tuple(target)} in {params.iterations} iterations of "
            f"{params.ants} ants; raise ants or iterations"
        )
    convergence = Convergence(
        record[:, 0].copy(), record[:, 1].copy(), record[:, 2].copy(), record[:, 3].astype(np.int64)
    )
    path = np.stack(np.divmod(best_flat, cols), axis=1)
    return ColonyResult(
        path,
        float(best_length),
        best_cost,
        best_gain / info_total if info_total else 0.0,
        convergence,
        time.perf_counter() - began,
    )


def load_kernels() -> None:
    """Run every compiled kernel once, on a 3x3 field, in this thread and in threads.

    numba then loads them from its disk cache (or compiles them, the first time on a
    machine): a process that calls this, and every process forked from it, plans its
    first iteration without that wait (`app.jobs.preload`, `fieldant bench`).
    """
    from planner.factors import map_factors, move_weights
    from planner.grid import parse_text

    field = parse_text("...\n...\n...")
    ones = np.ones(field.shape)
    eta = move_weights(
        field,
        map_factors(field),
        (2, 2),
        weights=(0.5, 0.5, 0.0, 0.0),
        beta=1.0,
        wmap=ones,
        drought=ones,
        loss_unexplored=1.0,
        use_risk=False,
    )
    for parallel in (False, True):
        params = ColonyParams(ants=10, iterations=1)
        run_colony(
            field,
            (0, 0),
            (2, 2),
            eta,
            ones,
            params,
            np.random.default_rng(0),
            kappa=0.5,
            parallel=parallel,
        )
