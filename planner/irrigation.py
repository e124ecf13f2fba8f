"""Irrigation plan of a path: litres per cell, tank refills, pump flow and stops.

Every crop cell within ``spray_radius`` of the path is watered once, from the first path
step that reaches it, with ``cell_area * litres_per_m2 * D`` litres (none below
``dry_threshold``). When the tank cannot cover a step, the rover sprays what it has, drives
to the nearest refill point, refills, comes back and sprays the rest. A refill point is
within ``refill_reach`` metres of water (the hose) but ``refill_clearance`` metres clear of
it and of obstacles: a PX4 rover brakes past its stop and creeps while it stands, and
next to the water that put it in the pond (farm SITL run: 2 m in, for the whole refill).

The rover drives at one cruise speed (a PX4 rover cannot start below about 0.8 m/s, so
water cannot come from creeping): the pump runs at the share of its full flow that
delivers a step's litres while crossing it, and where even full flow is not enough the
rover stops on the cell and sprays the rest at full flow (``dwell``). Refills stop the
rover for ``refill_seconds`` with the pump off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from planner.clearance import REACH_M, clearance_at, room_to_turn
from planner.errors import ParameterError
from planner.grid import CROP, DIRECTIONS, WATER, FieldGrid
from planner.optimal import grid_graph

__all__ = [
    "SPRAY",
    "DETOUR",
    "REFILL",
    "RETURN",
    "IrrigationParams",
    "IrrigationPlan",
    "irrigated_mask",
    "irrigation_plan",
    "with_drive_back",
]

SPRAY, DETOUR, REFILL, RETURN = 0, 1, 2, 3
ACTIONS = ("spray", "detour", "refill", "return")


@dataclass(frozen=True)
class IrrigationParams:
    litres_per_m2: float = 1.0
    dry_threshold: float = 0.2
    tank_litres: float = 20.0
    pump_l_per_s: float = 0.2
    speed: float = 1.0
    refill_seconds: float = 60.0
    turn_room: float = 2.25
    refill_reach: float = 3.0
    refill_clearance: float = 1.25

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            at_least_zero = ("dry_threshold", "refill_seconds", "turn_room", "refill_clearance")
            lo = 0.0 if f.name in at_least_zero else 1e-9
            hi = 1.0 if f.name == "dry_threshold" else 1e6
            if f.name in ("turn_room", "refill_clearance"):
                hi = REACH_M  # clearances are exact that far
            if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
                raise ParameterError(f"{f.name} must be in [{lo:g}, {hi:g}], got {value!r}")


@dataclass(frozen=True)
class IrrigationPlan:
    """One entry per cell the rover passes, in order (detours to water included).

    ``action`` holds `SPRAY`, `DETOUR`, `REFILL` or `RETURN`; ``metres`` is the distance
    driven when the rover reaches the entry; ``flow`` is the share of the pump's full flow
    on the way into the entry's cell and ``dwell`` the seconds the rover then stands on it
    (spraying at full flow, or refilling with the pump off); the two deliver ``litres``.
    """

    cells: NDArray[np.int64]
    metres: NDArray[np.float64]
    litres: NDArray[np.float64]
    flow: NDArray[np.float64]
    dwell: NDArray[np.float64]
    action: NDArray[np.int64]
    uniform_litres: float
    refills: int
    shortfall_litres: float
    speed: float
    #: the litres each cell gets (the field's shape; None for plans stored before it)
    cell_litres: NDArray[np.float64] | None = None

    @property
    def total_litres(self) -> float:
        return float(self.litres.sum())

    @property
    def driven_metres(self) -> float:
        return float(self.metres[-1]) if self.metres.size else 0.0

    @property
    def seconds(self) -> float:
        """Time to drive the cell path at cruise speed, with every stop (not turns)."""
        return self.driven_metres / self.speed + float(self.dwell.sum())

    @property
    def water_saved(self) -> float:
        """Share of water saved against uniform irrigation (D = 1) of the same cells."""
        return 1.0 - self.total_litres / self.uniform_litres if self.uniform_litres else 0.0


def with_drive_back(
    plan: IrrigationPlan, way: NDArray[np.int64], cell_size: float
) -> IrrigationPlan:
    """``plan`` followed by ``way`` (cells from its last cell on), pump off (`RETURN`).

    A cruise that ends where it began: the next one can set off from there.
    """
    back = np.asarray(way, dtype=np.int64).reshape(-1, 2)[1:]
    if not len(back):
        return plan
    cells = np.concatenate([plan.cells, back])
    steps = np.hypot(*np.diff(cells[len(plan.cells) - 1 :], axis=0).T) * cell_size
    zeros = np.zeros(len(back))
    return replace(
        plan,
        cells=cells,
        metres=np.concatenate([plan.metres, plan.driven_metres + np.cumsum(steps)]),
        litres=np.concatenate([plan.litres, zeros]),
        flow=np.concatenate([plan.flow, zeros]),
        dwell=np.concatenate([plan.dwell, zeros]),
        action=np.concatenate([plan.action, np.full(len(back), RETURN, dtype=np.int64)]),
    )


def irrigated_mask(
    shape: tuple[int, int], path: NDArray[np.int64], radius: int
) -> NDArray[np.bool_]:
    """Cells within Chebyshev ``radius`` of any cell of ``path``: what a spray reaches.

    Parameters
    ----------
    shape : tuple of int
        ``(rows, cols)`` of the field.
    path : ndarray of int, shape (k, 2)
        ``(row, col)`` cells, inside ``shape``.
    radius : int
        Spray radius in cells (0: the path's own cells).

    Returns
    -------
    ndarray of bool, shape ``shape``

    Examples
    --------
    >>> int(irrigated_mask((5, 5), np.array([[2, 2]]), 1).sum())
    9
    """
    rows, cols = shape
    mask = np.zeros((rows + 2 * radius, cols + 2 * radius), dtype=bool)
    for dr in range(2 * radius + 1):
        for dc in range(2 * radius + 1):
            mask[path[:, 0] + dr, path[:, 1] + dc] = True
    return mask[radius : radius + rows, radius : radius + cols]


def _first_reach(
    field: FieldGrid, path: NDArray[np.int64], radius: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Crop cells (flat) within ``radius`` of the path and the first step reaching each."""
    rows, cols = field.shape
    span = np.arange(-radius, radius + 1)
    dr, dc = np.meshgrid(span, span, indexing="ij")
    r = (path[:, 0, None] + dr.ravel()).ravel()
    c = (path[:, 1, None] + dc.ravel()).ravel()
    step = np.repeat(np.arange(len(path)), dr.size)
    inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
    r, c, step = r[inside], c[inside], step[inside]
    crop = field.terrain[r, c] == CROP
    flat = r[crop] * cols + c[crop]
    cells, first = np.unique(flat, return_index=True)  # steps are in order: first wins
    return cells, step[crop][first]


def _refill_routes(
    field: FieldGrid, params: IrrigationParams, avoid: frozenset[int] = frozenset()
) -> tuple[NDArray[np.float64], NDArray[np.int32]] | None:
    """Distance and predecessor towards the nearest refill point.

    A refill point is a traversable cell within ``refill_reach`` metres of water,
    ``refill_clearance`` metres clear of non-drivable ground, with room for a circle of
    ``turn_room`` metres through it (the rover turns round after refilling). Where no
    cell is that clear, cells beside the water serve.
    """
    rows, cols = field.shape
    water = field.terrain == WATER
    if not water.any():
        return None
    reach = ndimage.distance_transform_edt(~water) * field.cell_size <= params.refill_reach
    rr, cc = np.nonzero(reach & field.traversable)
    clear = clearance_at(field, rr.astype(np.float64), cc.astype(np.float64))
    ok = clear >= params.refill_clearance
    if not ok.any():  # a tight pond: the cells next to it
        padded = np.pad(water, 1)
        beside = np.zeros((rows, cols), dtype=bool)
        for dr, dc in DIRECTIONS:
            beside |= padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        ok = beside[rr, cc]
    sources = rr[ok] * cols + cc[ok]
    sources = sources[~np.isin(sources, list(avoid))]
    if sources.size and params.turn_room > 0:
        cells = np.stack(np.divmod(sources, cols), 1)
        sources = sources[room_to_turn(field, cells, params.turn_room)]
    if sources.size == 0:
        return None
    dist, pred, _ = dijkstra(
        grid_graph(field), indices=sources, min_only=True, return_predecessors=True
    )
    return dist, pred


def irrigation_plan(
    field: FieldGrid,
    path: NDArray[np.int64],
    drought: NDArray[np.float64],
    params: IrrigationParams | None = None,
    *,
    spray_radius: int = 1,
    avoid_refills: frozenset[tuple[int, int]] = frozenset(),
) -> IrrigationPlan:
    """Water per step of ``path`` with tank refills and stops; see the module docstring.

    Parameters
    ----------
    field : FieldGrid
    path : ndarray of int, shape (n, 2)
        The cruise's cells, ``(row, col)``, in driving order.
    drought : ndarray of float, shape ``field.shape``
        The dose's drought per cell (the best estimate, `drought_estimate`).
    params : IrrigationParams, optional
        Dose, tank, pump and speed (defaults: `IrrigationParams()`).
    spray_radius : int, optional
        Chebyshev radius in cells the rover waters around its path (default 1).
    avoid_refills : frozenset of (int, int), optional
        Cells not to refill at (where the rover found no room to turn).

    Returns
    -------
    IrrigationPlan
        One entry per cell the rover passes, refill detours included, with its litres,
        flow, dwell and the metres driven so far; litres a full tank cannot reach (no
        water reachable from the path) are counted in ``shortfall_litres``.
    """
    p = params or IrrigationParams()
    rows, cols = field.shape
    cell_area = field.cell_size**2
    cells, first = _first_reach(field, path, spray_radius)
    dryness = drought.ravel()[cells]
    volume = np.where(dryness >= p.dry_threshold, cell_area * p.litres_per_m2 * dryness, 0.0)
    need = np.bincount(first, weights=volume, minlength=len(path))
    avoid = frozenset(r * cols + c for r, c in avoid_refills)
    routes = _refill_routes(field, p, avoid) if need.sum() > p.tank_litres else None

    out_cells: list[int] = []
    out_litres: list[float] = []
    out_action: list[int] = []
    tank, refills, shortfall = p.tank_litres, 0, 0.0
    short = np.zeros(len(path))  # litres each step could not give (no water in reach)
    for k in range(len(path)):
        here = int(path[k, 0] * cols + path[k, 1])
        left = float(need[k])
        while left > tank + 1e-12 and routes is not None and math.isfinite(routes[0][here]):
            if routes[1][here] < 0:
                # A refill point itself: top the tank up on arriving, then spray the cell
                # from it (once: spraying, refilling and spraying again on one spot is
                # one stop of two kinds, which a mission cannot hold).
                if out_action and out_action[-1] == REFILL and out_cells[-1] == here:
                    break
                out_cells.append(here)
                out_litres.append(0.0)
                out_action.append(REFILL)
                tank = p.tank_litres
                refills += 1
                continue
            # Spray what the tank holds, then detour to water and back.
            out_cells.append(here)
            out_litres.append(tank)
            out_action.append(SPRAY)
            left -= tank
            way = [here]
            while routes[1][way[-1]] >= 0:
                way.append(int(routes[1][way[-1]]))
            out_cells += way[1:]
            out_litres += [0.0] * (len(way) - 1)
            out_action += [DETOUR] * (len(way) - 2) + [REFILL]
            back = way[-2:0:-1]  # the way back, without the cell the spraying resumes on
            out_cells += back
            out_litres += [0.0] * len(back)
            out_action += [RETURN] * len(back)
            tank = p.tank_litres
            refills += 1
        sprayed = min(left, tank)
        shortfall += left - sprayed
        short[k] = left - sprayed
        tank -= sprayed
        out_cells.append(here)
        out_litres.append(sprayed)
        out_action.append(SPRAY)

    flat = np.array(out_cells, dtype=np.int64)
    grid_cells = np.stack(np.divmod(flat, cols), axis=1)
    step_m = np.zeros(len(flat))
    step_m[1:] = np.hypot(*np.diff(grid_cells, axis=0).T) * field.cell_size
    litres = np.array(out_litres)
    action = np.array(out_action, dtype=np.int64)
    # What the pump delivers while crossing into the cell at cruise speed; a stop on the
    # cell at full flow delivers the rest (the start cell is never crossed: all of it).
    on_the_move = step_m / p.speed * p.pump_l_per_s
    with np.errstate(divide="ignore", invalid="ignore"):
        flow = np.where(litres > 0, np.minimum(litres / on_the_move, 1.0), 0.0)
    flow = np.nan_to_num(flow, nan=0.0, posinf=1.0)
    dwell = np.maximum(litres - on_the_move * flow, 0.0) / p.pump_l_per_s
    dwell = np.where(action == REFILL, p.refill_seconds, np.where(litres > 0, dwell, 0.0))
    # Each cell's litres: its dose, less its step's share of what the tank could not give.
    given = np.where(need > 0, 1.0 - short / np.maximum(need, 1e-12), 0.0)
    cell_litres = np.zeros(rows * cols)
    cell_litres[cells] = volume * given[first]
    return IrrigationPlan(
        cells=grid_cells,
        metres=np.cumsum(step_m),
        litres=litres,
        flow=flow,
        dwell=dwell,
        action=action,
        uniform_litres=float(cell_area * p.litres_per_m2 * cells.size),
        refills=refills,
        shortfall_litres=shortfall,
        speed=p.speed,
        cell_litres=cell_litres.reshape(rows, cols),
    )
