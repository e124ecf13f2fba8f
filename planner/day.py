"""An irrigation day: from where the rover stands, water the crop that needs it before the
next irrigation day, as one or several cruises within the rover's working time.

The need comes from the field's water balance (`planner.balance`): a crop cell needs
water today when its depletion, forecast to the next irrigation day at ``need_z``
standard deviations above the mean (the uncertain are treated as the drier they may
be), would come within ``margin`` of stress (the soil's ``p``). Each such cell is given
what brings it down to ``refill_to``: FAO-56's "irrigate at the allowed depletion,
refill", which leaves room in the root zone for rain and waters each cell only every
few days.

The cruises: the first goes from the rover into the neediest region of needy cells (the
most need in one 8-connected region), ending at its cell farthest away by driving with
room to turn round (`planner.targets`: a rover ending in a corner cannot start the next
cruise); the Bayesian colony plans it with the needy cells as unexplored ground and
their need as the drought factor, so its ants go through them; the next sets off where
it ended, into the next region, until no needy cell is left, the day's working time is
spent, or ``max_cruises``. What it cannot water today, and why, it says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner.balance import Balance, SoilWater
from planner.clearance import SUPERSAMPLE, clearance_at
from planner.cruise import FieldState, PlanParams, RoundResult, plan
from planner.errors import NoPathError, ParameterError
from planner.grid import Cell, FieldGrid
from planner.optimal import distance_to
from planner.targets import reachable_from
from planner.vehicle import Vehicle

__all__ = [
    "DayCruise",
    "DayNeed",
    "DayParams",
    "IrrigationDay",
    "day_need",
    "need_params",
    "need_state",
    "next_end",
    "plan_day",
]

FloatGrid = NDArray[np.float64]
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class DayParams:
    """How an irrigation day is planned (see the module docstring); seconds and days.

    ``working_s``, the rover's working day: 4 h. With 1 h the 80 x 80 farm's needy crop
    ran out of time (a held-out season, seed 3: 24,135 stressed cell-days, as many as the
    farmer's schedule, against 20,035 with 4 h); the 40 x 40 farms never used an hour.
    ``max_cruises``: 100. At 40 the 80 x 80 farm ran out of cruises, not time, every day
    (22-80 min driven, 1,000-3,000 needy cells left): with 100 the held-out season had
    11,028 stressed cell-days against 20,035, with 2 % more water."""

    working_s: float = 4 * 3600.0
    margin: float = 0.05
    need_z: float = 1.0
    dose_z: float = 0.0
    refill_to: float = 0.35
    max_cruises: int = 100
    next_in_days: float = 1.0
    turn_radius: float = 1.5

    def __post_init__(self) -> None:
        ranges = {
            "working_s": (1.0, 86400.0),
            "margin": (0.0, 1.0),
            "need_z": (-3.0, 3.0),
            "dose_z": (-3.0, 3.0),
            "refill_to": (0.0, 1.0),
            "max_cruises": (1, 100),
            "next_in_days": (0.1, 30.0),
            "turn_radius": (0.0, 10.0),
        }
        for f in fields(self):
            value = getattr(self, f.name)
            lo, hi = ranges[f.name]
            if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
                raise ParameterError(f"{f.name} must be in [{lo:g}, {hi:g}], got {value!r}")
        if not isinstance(self.max_cruises, int) or isinstance(self.max_cruises, bool):
            raise ParameterError(f"max_cruises must be a whole number, got {self.max_cruises!r}")


@dataclass(frozen=True)
class DayCruise:
    """One cruise of the day, as the colony planned it."""

    start: Cell
    target: Cell
    round: RoundResult

    @property
    def litres(self) -> float:
        return self.round.irrigation.total_litres

    @property
    def seconds(self) -> float:
        """The route's forecast where it has one (turns and braking), else the plan's."""
        route = self.round.route
        return route.seconds if route is not None else self.round.irrigation.seconds

    @property
    def cell_litres(self) -> FloatGrid:
        got = self.round.irrigation.cell_litres
        assert got is not None
        return got


@dataclass(frozen=True)
class IrrigationDay:
    """The day's plan: which crop needs water (``needy``), the cruises that give it,
    the litres each cell gets, and the needy cells left for another day with why:
    ``out_of_reach`` (no drivable way from the rover) and ``out_of_time`` (the day's
    working time, or its cruises, ran out first)."""

    needy: NDArray[np.bool_]
    forecast: FloatGrid
    cruises: tuple[DayCruise, ...]
    litres: FloatGrid
    out_of_reach: NDArray[np.bool_]
    out_of_time: NDArray[np.bool_]
    end: Cell

    @property
    def watered(self) -> NDArray[np.bool_]:
        result: NDArray[np.bool_] = self.litres > 0
        return result

    @property
    def total_litres(self) -> float:
        return float(self.litres.sum())

    @property
    def seconds(self) -> float:
        return float(sum(c.seconds for c in self.cruises))


def plan_day(
    field: FieldGrid,
    balance: Balance,
    soil: SoilWater,
    *,
    start: Cell,
    et0_mm: float,
    params: PlanParams | None = None,
    day: DayParams | None = None,
    seed: int = 0,
    vehicle: Vehicle | None = None,
) -> IrrigationDay:
    """The irrigation day from ``start`` (where the rover stands), with ``et0_mm`` of
    reference ET a day until the next one (see the module docstring).

    Parameters
    ----------
    field : FieldGrid
    balance : Balance
        The field's water balance this morning.
    soil : SoilWater
        Its soil and crop: the litres a unit of drought takes, where stress begins.
    start : tuple of int
    et0_mm : float
        The reference ET expected a day until the next irrigation day.
    params : PlanParams, optional
        The colony and the rover's tank, pump and speed (its ``litres_per_m2`` is the
        soil's TAW).
    day : DayParams, optional
    seed : int, optional
    vehicle : Vehicle, optional
        Each cruise is also routed for this vehicle; its seconds are then the route's.

    Returns
    -------
    IrrigationDay
    """
    d = day or DayParams()
    start = field.check_cell(start, "start")
    need = day_need(field, balance, soil, et0_mm=et0_mm, day=d)
    needy, forecast = need.needy, need.forecast
    reachable = reachable_from(field, start)
    out_of_reach = needy & ~reachable
    remaining = needy & reachable
    remaining[start] = False
    pp = need_params(params or PlanParams(), soil)
    litres = np.zeros(field.shape)
    cruises: list[DayCruise] = []
    here, time_left = start, d.working_s
    for k in range(d.max_cruises):
        if not remaining.any():
            break
        target = next_end(field, need, remaining, here, d)
        if target is None:
            break
        state = need_state(field, need, remaining)
        r = plan(field, here, target, params=pp, seed=seed * 1000 + k, state=state, vehicle=vehicle)
        cruise = DayCruise(here, target, r.rounds[0])
        if cruise.seconds > time_left:
            break
        given = cruise.cell_litres
        litres += given
        remaining &= ~(given > 0)
        remaining[target] = False
        time_left -= cruise.seconds
        cruises.append(cruise)
        here = target
    return IrrigationDay(
        needy,
        forecast,
        tuple(cruises),
        litres,
        out_of_reach,
        remaining & ~(litres > 0),
        here,
    )


@dataclass(frozen=True)
class DayNeed:
    """Which crop needs water today (``needy``), the depletion forecast to the next
    irrigation day it was judged by (the uncertain as the drier they may be), the dose
    that refills each needy cell, and how far above the need threshold each cell is."""

    needy: NDArray[np.bool_]
    forecast: FloatGrid
    dose: FloatGrid
    urgency: FloatGrid


def day_need(
    field: FieldGrid,
    balance: Balance,
    soil: SoilWater,
    *,
    et0_mm: float,
    day: DayParams | None = None,
) -> DayNeed:
    """The crop that needs water today and its doses (see the module docstring)."""
    d = day or DayParams()
    forecast = np.clip(
        balance.forecast(soil, et0_mm, d.next_in_days) + d.need_z * balance.sd, 0.0, 1.0
    )
    threshold = soil.p - d.margin
    needy = field.crop & (forecast > threshold)
    dose = np.where(needy, np.clip(balance.quantile(d.dose_z) - d.refill_to, 0.0, 1.0), 0.0)
    return DayNeed(needy, forecast, dose, forecast - threshold)


def need_state(field: FieldGrid, need: DayNeed, remaining: NDArray[np.bool_]) -> FieldState:
    """The colony's view of a cruise into ``remaining`` needy cells: the need as the
    ants' drought factor, those cells as the unexplored ground, their doses as the
    water."""
    return FieldState(
        visits=np.where(remaining, 0, 2).astype(np.int64),
        measured=np.where(field.traversable, need.forecast, np.nan),
        dose=np.where(remaining, need.dose, 0.0),
    )


def need_params(params: PlanParams, soil: SoilWater) -> PlanParams:
    """``params`` with the soil's litres per unit of drought and every dose given."""
    return replace(
        params,
        irrigation=replace(
            params.irrigation,
            litres_per_m2=soil.taw_mm / soil.efficiency,
            dry_threshold=0.0,
        ),
    )


def next_end(
    field: FieldGrid,
    need: DayNeed,
    remaining: NDArray[np.bool_],
    here: Cell,
    day: DayParams | None = None,
) -> Cell | None:
    """Where the next cruise from ``here`` ends (None: no needy cell remains)."""
    return _neediest_end(field, remaining, need.urgency, here, day or DayParams())


def _neediest_end(
    field: FieldGrid,
    remaining: NDArray[np.bool_],
    urgency: FloatGrid,
    here: Cell,
    d: DayParams,
) -> Cell | None:
    """The cell a cruise from ``here`` ends at: in the region of needy cells with the
    most need, the one farthest from ``here`` by driving, of those with room to turn."""
    labels, count = ndimage.label(remaining, structure=_EIGHT)
    if count == 0:
        return None
    weight = ndimage.sum_labels(np.maximum(urgency, 0.0) + 1e-3, labels, np.arange(1, count + 1))
    region = labels == int(np.argmax(weight)) + 1
    cells = np.argwhere(region)
    room = clearance_at(field, cells[:, 0].astype(np.float64), cells[:, 1].astype(np.float64))
    slack = 1.5 * field.cell_size / SUPERSAMPLE
    roomy = cells[room >= min(2 * d.turn_radius, float(room.max())) - slack]
    far = distance_to(field, here)[roomy[:, 0], roomy[:, 1]]
    if not np.isfinite(far).any():
        raise NoPathError(f"no needy cell can be reached from {here}")
    row, col = roomy[int(np.argmax(np.where(np.isfinite(far), far, -1.0)))]
    return (int(row), int(col))
