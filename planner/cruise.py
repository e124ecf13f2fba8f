"""Multi-round planning: the state tables carried between cruises (docs/specification.md 2 and 6).

`plan` runs one colony per round. After each round the cells sprayed from its path count
as visited, the readings it took update the drought map, and the "maximum risk" rule
lowers the loss of moving into unexplored ground while unexplored crop remains, so the
next cruise is pushed into what earlier cruises missed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner.colony import ColonyParams, Convergence, Progress, moves_allowed, run_colony
from planner.errors import CellError, NoPathError, ParameterError, PlanCancelled, TurnError
from planner.estimate import DroughtEstimate, EstimateParams, drought_estimate
from planner.factors import map_factors, move_weights
from planner.grid import WATER, Cell, FieldGrid
from planner.irrigation import (
    REFILL,
    SPRAY,
    IrrigationParams,
    IrrigationPlan,
    irrigated_mask,
    irrigation_plan,
    with_drive_back,
)
from planner.optimal import require_reachable, shortest_path
from planner.route import Route, RouteParams, plan_route
from planner.vehicle import Vehicle

__all__ = [
    "Algorithm",
    "Continuation",
    "FieldState",
    "PlanParams",
    "PlanResult",
    "RoundResult",
    "drought_grid",
    "drought_truth",
    "plan",
]

Algorithm = Literal["bayes", "classic"]
#: How a plan's rounds follow one another on the ground: ``none``, every round from start
#: to target; ``return``, each round then drives back to its start, pump off;
#: ``alternate``, rounds go start to target, then target to start, and so on.
Continuation = Literal["none", "return", "alternate"]
FloatGrid = NDArray[np.float64]


@dataclass(frozen=True)
class PlanParams:
    """Everything that shapes a plan besides the map, with docs/specification.md's defaults."""

    colony: ColonyParams = field(default_factory=ColonyParams)
    irrigation: IrrigationParams = field(default_factory=IrrigationParams)
    first_weights: tuple[float, float, float, float] = (0.5, 0.5, 0.0, 0.0)
    later_weights: tuple[float, float, float, float] = (0.25, 0.25, 0.1, 0.4)
    spray_radius: int = 1
    idw_radius: float = 5.0
    risk_decay: float = 0.5
    risk_floor: float = 0.05
    lookahead: int | None = None
    estimate: EstimateParams = field(default_factory=EstimateParams)
    continuation: Continuation = "none"

    def __post_init__(self) -> None:
        for name in ("first_weights", "later_weights"):
            w = getattr(self, name)
            if len(w) != 4 or not all(math.isfinite(v) and 0 <= v <= 10 for v in w):
                raise ParameterError(f"{name} must be four weights in [0, 10], got {w!r}")
        if not (isinstance(self.spray_radius, int) and 0 <= self.spray_radius <= 10):
            raise ParameterError(f"spray_radius must be 0..10 cells, got {self.spray_radius!r}")
        if not (math.isfinite(self.idw_radius) and 0 < self.idw_radius <= 100):
            raise ParameterError(f"idw_radius must be in (0, 100] cells, got {self.idw_radius!r}")
        if not (0 < self.risk_decay <= 1):
            raise ParameterError(f"risk_decay must be in (0, 1], got {self.risk_decay!r}")
        if not (0 < self.risk_floor <= 1):
            raise ParameterError(f"risk_floor must be in (0, 1], got {self.risk_floor!r}")
        if self.continuation not in ("none", "return", "alternate"):
            raise ParameterError(
                f"continuation must be 'none', 'return' or 'alternate', got {self.continuation!r}"
            )


@dataclass(frozen=True)
class FieldState:
    """State tables of a field between cruises.

    ``visits``: earlier cruises that irrigated each cell; ``measured``: the latest drought
    reading of each cell (NaN where none); ``loss_unexplored``: the decision-table loss of
    moving into unexplored ground; ``measured_age_days``: days since each reading was
    taken (None: all just taken), which the dose's estimate ages them by.
    """

    visits: NDArray[np.int64]
    measured: FloatGrid
    loss_unexplored: float = 1.0
    measured_age_days: FloatGrid | None = None
    #: the drought each cell is watered for, when the field's water balance gives it
    #: (`planner.balance`); None: the readings' best estimate (`estimate`)
    dose: FloatGrid | None = None

    def estimate(self, field: FieldGrid, params: EstimateParams | None = None) -> DroughtEstimate:
        """The best estimate of each cell's drought (`planner.estimate`), for the dose."""
        return drought_estimate(field, self.measured, self.measured_age_days, params)

    @classmethod
    def empty(cls, shape: tuple[int, int]) -> FieldState:
        return cls(np.zeros(shape, dtype=np.int64), np.full(shape, np.nan))

    def explored_w(self, field: FieldGrid) -> FloatGrid:
        """``W = 1 - min(visits, 2)`` on traversable cells, 0 elsewhere."""
        return np.where(field.traversable, 1.0 - np.minimum(self.visits, 2), 0.0)


#: Where a cell's drought index comes from (`drought_basis`).
BASIS_NONE, BASIS_READING, BASIS_NEARBY, BASIS_UNEXPLORED, BASIS_UNKNOWN = range(5)
BASIS_NAMES = (
    "not drivable",
    "its own reading",
    "readings nearby",
    "assumed driest: never explored",
    "assumed driest: no reading nearby",
)


def _idw(
    field: FieldGrid, state: FieldState, idw_radius: float
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], FloatGrid]:
    """Which cells have a reading, which have one within ``idw_radius``, and the
    1/d^2-weighted mean of those (1 where none)."""
    has = np.isfinite(state.measured)
    reach = int(math.floor(idw_radius))
    off = np.arange(-reach, reach + 1)
    d2 = off[:, None] ** 2 + off[None, :] ** 2
    kernel = np.where((d2 > 0) & (d2 <= idw_radius**2), 1.0 / np.maximum(d2, 1), 0.0)
    values = np.where(has, state.measured, 0.0)
    num = ndimage.correlate(values, kernel, mode="constant")
    den = ndimage.correlate(has.astype(float), kernel, mode="constant")
    with np.errstate(invalid="ignore", divide="ignore"):
        idw = np.where(den > 0, num / den, 1.0)
    return has, den > 0, idw


def drought_grid(field: FieldGrid, state: FieldState, idw_radius: float = 5.0) -> FloatGrid:
    """Drought index D of every cell from the readings (docs/specification.md section 2).

    A cell's own latest reading wins; an unexplored cell without one is assumed driest
    (D = 1, "maximum risk"); the others take the 1/d^2-weighted mean of readings within
    ``idw_radius`` cells, or 1 when there is none.

    Parameters
    ----------
    field : FieldGrid
    state : FieldState
        Visits and the latest reading of each cell (NaN where none).
    idw_radius : float, optional
        Cells around a cell whose readings its estimate weighs.

    Returns
    -------
    ndarray of float, shape ``field.shape``
        D in [0, 1] on traversable cells, 0 elsewhere.
    """
    has, _, idw = _idw(field, state, idw_radius)
    d = np.where(has, state.measured, np.where(state.visits == 0, 1.0, idw))
    result: FloatGrid = np.where(field.traversable, np.clip(d, 0.0, 1.0), 0.0)
    return result


def drought_basis(field: FieldGrid, state: FieldState, idw_radius: float = 5.0) -> NDArray[np.int8]:
    """Where each cell's `drought_grid` value comes from, so a reader can tell a
    measured value from an assumed one.

    Parameters
    ----------
    field : FieldGrid
    state : FieldState
        Visits and latest readings, as `drought_grid` reads them.
    idw_radius : float, optional
        Cells within which readings count as nearby (default 5, as `drought_grid`).

    Returns
    -------
    ndarray of int8, shape ``field.shape``
        `BASIS_READING` (its own reading), `BASIS_NEARBY` (readings within
        ``idw_radius``), `BASIS_UNEXPLORED` (assumed driest: never visited, the
        maximum-risk rule), `BASIS_UNKNOWN` (assumed driest: visited, no reading near) or
        `BASIS_NONE` (not traversable).
    """
    has, near, _ = _idw(field, state, idw_radius)
    basis = np.select(
        [~field.traversable, has, state.visits == 0, near],
        [BASIS_NONE, BASIS_READING, BASIS_UNEXPLORED, BASIS_NEARBY],
        BASIS_UNKNOWN,
    )
    return basis.astype(np.int8)


def drought_truth(field: FieldGrid, seed: int | None = 0, noise: float = 0.08) -> FloatGrid:
    """A simulated ground truth: drier further from water (paper Fig. 5), plus noise.

    Without water on the map, dryness grows from the west edge instead.

    Parameters
    ----------
    field : FieldGrid
    seed : int or None, optional
        Seed of the noise (None: a fresh one).
    noise : float, optional
        Standard deviation of the Gaussian noise added to the distance trend.

    Returns
    -------
    ndarray of float, shape ``field.shape``
        Drought in [0, 1], from 0.15 beside water to 0.95 furthest from it.
    """
    rng = np.random.default_rng(seed)
    water = field.terrain == WATER
    rows, cols = field.shape
    if water.any():
        dist = ndimage.distance_transform_edt(~water)
    else:
        dist = np.broadcast_to(np.arange(cols, dtype=float), (rows, cols))
    scale = max(float(dist.max()), 1.0)
    base = 0.15 + 0.8 * dist / scale
    truth: FloatGrid = np.clip(base + rng.normal(0.0, noise, (rows, cols)), 0.0, 1.0)
    return truth


@dataclass(frozen=True)
class RoundResult:
    """One cruise: its path, metrics (docs/specification.md section 8) and convergence curve."""

    round: int
    path: NDArray[np.int64]
    length: float
    optimal_length: float
    coverage: float
    total_coverage: float
    drought_served: float
    irrigation: IrrigationPlan
    convergence: Convergence
    seconds: float
    weights: tuple[float, float, float, float]
    loss_unexplored: float
    route: Route | None = None
    route_error: str | None = None
    #: share of the round's litres dosed on cells with no reading of their own
    estimated_share: float = 0.0

    @property
    def ratio(self) -> float:
        return self.length / self.optimal_length if self.optimal_length else 1.0

    @property
    def iterations_to_converge(self) -> int:
        return self.convergence.iterations_to_converge


@dataclass(frozen=True)
class PlanResult:
    algorithm: Algorithm
    seed: int | None
    start: Cell
    target: Cell
    rounds: tuple[RoundResult, ...]
    state: FieldState


def after_cruise(
    field: FieldGrid,
    state: FieldState,
    sprayed: NDArray[np.bool_],
    readings: FloatGrid | None = None,
    params: PlanParams | None = None,
) -> FieldState:
    """The state tables once a cruise has sprayed ``sprayed`` and read ``readings``.

    The one home of the maximum-risk rule's update (docs/specification.md section 2): every
    sprayed cell counts one visit more, a reading replaces the cell's last, and while
    unexplored crop remains the decision-table loss of unexplored ground decays by
    ``risk_decay`` down to ``risk_floor``.

    Parameters
    ----------
    field : FieldGrid
        The field the cruise drove.
    state : FieldState
        The tables before the cruise.
    sprayed : ndarray of bool, shape ``field.shape``
        Cells the cruise watered.
    readings : ndarray of float, optional
        Drought read per cell on the way (NaN where none).
    params : PlanParams, optional
        Supplies ``risk_decay`` and ``risk_floor`` (defaults if omitted).

    Returns
    -------
    FieldState
        The tables after the cruise; ``state`` is unchanged.
    """
    params = params or PlanParams()
    visits = state.visits + sprayed
    measured, age = state.measured, state.measured_age_days
    if readings is not None:
        fresh = np.isfinite(readings)
        measured = np.where(fresh, readings, measured)
        age = None if age is None else np.where(fresh, 0.0, age)
    loss = state.loss_unexplored
    if (field.crop & (visits == 0)).any():
        loss = max(loss * params.risk_decay, params.risk_floor)
    # A watered cell's deficit was refilled: a later round of the same plan gives it none.
    dose = None if state.dose is None else np.where(sprayed, 0.0, state.dose)
    return FieldState(visits, measured, loss, age, dose)


def plan(
    field: FieldGrid,
    start: Cell,
    target: Cell,
    *,
    rounds: int = 1,
    algorithm: Algorithm = "bayes",
    params: PlanParams | None = None,
    seed: int | None = None,
    state: FieldState | None = None,
    truth: FloatGrid | None = None,
    callback: Progress | None = None,
    vehicle: Vehicle | None = None,
    route_params: RouteParams | None = None,
) -> PlanResult:
    """Plan ``rounds`` cruises from ``start`` to ``target``.

    ``params.continuation`` says how the rounds follow one another on the ground: with
    ``"alternate"`` every second round runs from ``target`` back to ``start``; with
    ``"return"`` each round's irrigation plan (and route) ends with the shortest drive
    back to its start, pump off.

    ``state`` carries the field's history (default: nothing explored, no readings);
    ``truth``, when given, is read at every cell of each cruise's path as a simulated
    sensor. ``callback(done, total, best_length)`` is called after every iteration with
    iterations counted over all rounds; returning False raises `PlanCancelled`. With a
    ``vehicle``, each round also gets the route that vehicle drives (`plan_route`, the
    rover assumed to face along the first leg); a round whose route cannot be driven
    keeps ``route=None`` and says why in ``route_error``.

    Parameters
    ----------
    field : FieldGrid
    start, target : tuple of int
        ``(row, col)`` cells, traversable and different.
    rounds : int, optional
        Cruises to plan, 1 to 100.
    algorithm : {"bayes", "classic"}, optional
        The paper's Bayesian colony (maximum-risk rule, drought and exploration factors
        after the first round) or the classic one (distance and obstacles only).
    params : PlanParams, optional
    seed : int or None, optional
    state : FieldState, optional
    truth : ndarray of float, optional
    callback : callable, optional
    vehicle : Vehicle, optional
    route_params : RouteParams, optional

    Returns
    -------
    PlanResult
        Every round, and the state tables after the last.

    Raises
    ------
    ParameterError
        For an unknown algorithm, a rounds count out of range, or shapes that do not fit.
    CellError
        If ``start`` or ``target`` is not a traversable cell, or they are the same.
    NoPathError
        If the target cannot be reached from the start.
    SearchError
        If no ant reached the target.
    PlanCancelled
        When ``callback`` returns False.

    Examples
    --------
    >>> from planner import parse_text
    >>> f = parse_text("S....\\n.###.\\n....T")
    >>> small = PlanParams(colony=ColonyParams(ants=10, iterations=5))
    >>> result = plan(f, f.start, f.target, params=small, seed=1)
    >>> result.rounds[0].length, result.rounds[0].optimal_length
    (6.0, 6.0)
    """
    p = params or PlanParams()
    if algorithm not in ("bayes", "classic"):
        raise ParameterError(f"algorithm must be 'bayes' or 'classic', got {algorithm!r}")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= 100:
        raise ParameterError(f"rounds must be a whole number from 1 to 100, got {rounds!r}")
    start = field.check_cell(start, "start")
    target = field.check_cell(target, "target")
    if start == target:
        raise CellError(f"start and target are the same cell {start}")
    state = state or FieldState.empty(field.shape)
    if state.visits.shape != field.shape or state.measured.shape != field.shape:
        raise ParameterError(f"field state must have the field's shape {field.shape}")
    if truth is not None and np.shape(truth) != field.shape:
        raise ParameterError(f"drought truth must have the field's shape {field.shape}")
    require_reachable(field, start, target)
    optimal, _ = shortest_path(field, start, target)
    factors = map_factors(field, p.lookahead)
    rng = np.random.default_rng(seed)
    crop = field.crop
    crop_total = max(int(crop.sum()), 1)
    iterations = p.colony.iterations
    results: list[RoundResult] = []
    for m in range(rounds):
        began = time.perf_counter()
        # Where this round sets off and ends (``alternate``: every other round comes back).
        here, there = (
            (target, start) if p.continuation == "alternate" and m % 2 else (start, target)
        )
        history = bool(state.visits.any()) or m > 0
        if algorithm == "classic":
            weights, kappa, use_risk = (1.0, 0.0, 0.0, 0.0), 0.0, False
        else:
            weights = p.later_weights if history else p.first_weights
            kappa, use_risk = p.colony.kappa, history
        w = state.explored_w(field)
        d = drought_grid(field, state, p.idw_radius)
        eta = move_weights(
            field,
            factors,
            there,
            weights=weights,
            beta=p.colony.beta,
            wmap=w,
            drought=d,
            loss_unexplored=state.loss_unexplored,
            use_risk=use_risk,
        )
        info = np.where(crop, weights[2] * d + weights[3] * np.maximum(w, 0.0), 0.0)
        progress = None
        if callback is not None:
            done = m * iterations
            progress = _offset(callback, done, rounds * iterations)
        colony = run_colony(
            field,
            here,
            there,
            eta,
            info,
            p.colony,
            rng,
            spray_radius=p.spray_radius,
            kappa=kappa,
            # No information to gather (round 1): no path longer than the best can win.
            max_moves=moves_allowed(field, optimal, kappa if info.any() else 0.0),
            optimal=optimal,
            callback=progress,
        )
        sprayed = irrigated_mask(field.shape, colony.path, p.spray_radius)
        crop_sprayed = sprayed & crop
        readings = None
        if truth is not None:
            readings = np.full(field.shape, np.nan)
            readings[colony.path[:, 0], colony.path[:, 1]] = truth[
                colony.path[:, 0], colony.path[:, 1]
            ]
        # The ants chose the route by the maximum-risk D; the dose follows the best
        # estimate, or the water balance where the field has one.
        estimate = state.estimate(field, p.estimate)
        dose = estimate.dose if state.dose is None else state.dose
        back = shortest_path(field, there, here)[1] if p.continuation == "return" else None
        water = _water(field, colony.path, dose, p, back=back)
        crop_d = float(estimate.mean[crop].sum())
        new_state = after_cruise(field, state, sprayed, readings, p)
        route, route_error = None, None
        if vehicle is not None:
            water, route, route_error = _drivable(
                field, colony.path, dose, p, vehicle, route_params, back
            )
        results.append(
            RoundResult(
                round=m + 1,
                path=colony.path,
                length=colony.length,
                optimal_length=optimal,
                coverage=float(crop_sprayed.sum()) / crop_total,
                total_coverage=float((crop & (new_state.visits > 0)).sum()) / crop_total,
                drought_served=float(estimate.mean[crop_sprayed].sum()) / crop_d if crop_d else 0.0,
                estimated_share=_estimated_share(field, crop_sprayed, estimate, p.irrigation),
                irrigation=water,
                convergence=colony.convergence,
                seconds=time.perf_counter() - began,
                weights=weights,
                loss_unexplored=state.loss_unexplored,
                route=route,
                route_error=route_error,
            )
        )
        state = new_state
    return PlanResult(algorithm, seed, start, target, tuple(results), state)


def _drivable(
    field: FieldGrid,
    path: NDArray[np.int64],
    drought: FloatGrid,
    p: PlanParams,
    vehicle: Vehicle,
    route_params: RouteParams | None,
    back: NDArray[np.int64] | None,
) -> tuple[IrrigationPlan, Route | None, str | None]:
    """The irrigation plan and its route, refilling elsewhere where the rover cannot turn."""
    avoid: frozenset[tuple[int, int]] = frozenset()
    for _ in range(6):
        water = _water(field, path, drought, p, back=back, avoid=avoid)
        try:
            return water, plan_route(field, water, vehicle=vehicle, params=route_params), None
        except TurnError as exc:
            refill = _refill_of_turn(water, exc.cell)
            if refill is None:
                return water, None, str(exc)
            avoid = avoid | {refill}
        except NoPathError as exc:
            return water, None, str(exc)
    return water, None, "no refill point beside the water leaves the rover room to turn"


def _refill_of_turn(water: IrrigationPlan, cell: tuple[int, int]) -> tuple[int, int] | None:
    """The refill point whose detour (from the cell it leaves the route at, to the water
    and back) needs the turn at ``cell``, or None when no detour does."""
    sprays = np.flatnonzero(water.action == SPRAY)
    for k in np.flatnonzero(water.action == REFILL):
        left = sprays[sprays < k].max(initial=0)
        back = sprays[sprays > k].min(initial=len(water.cells) - 1)
        if cell in {tuple(map(int, c)) for c in water.cells[left : back + 1]}:
            return int(water.cells[k, 0]), int(water.cells[k, 1])
    return None


def _water(
    field: FieldGrid,
    path: NDArray[np.int64],
    dose: FloatGrid,
    p: PlanParams,
    *,
    back: NDArray[np.int64] | None,
    avoid: frozenset[tuple[int, int]] = frozenset(),
) -> IrrigationPlan:
    """The round's irrigation plan, and the drive ``back`` to its start after it."""
    water = irrigation_plan(
        field, path, dose, p.irrigation, spray_radius=p.spray_radius, avoid_refills=avoid
    )
    return water if back is None else with_drive_back(water, back, field.cell_size)


def _estimated_share(
    field: FieldGrid,
    sprayed: NDArray[np.bool_],
    estimate: DroughtEstimate,
    p: IrrigationParams,
) -> float:
    """Share of the litres dosed on ``sprayed`` cells that go to cells without a reading."""
    dose = estimate.dose
    litres = np.where(sprayed & (dose >= p.dry_threshold), dose, 0.0)
    total = float(litres.sum())
    return float(litres[~estimate.measured].sum()) / total if total else 0.0


def _offset(callback: Progress, done: int, total: int) -> Progress:
    def progress(iteration: int, _iterations: int, best: float) -> bool | None:
        if callback(done + iteration, total, best) is False:
            raise PlanCancelled(f"cancelled after iteration {done + iteration} of {total}")
        return None

    return progress
