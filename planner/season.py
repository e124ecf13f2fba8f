"""A season on one field: soils FieldAnt does not know, weather, and a routine a day.

Not part of the paper: the bench of whether FieldAnt keeps a crop out of water stress
with less water than a farmer would use without it. The world (`planner.truth`) has
sandy patches that dry faster and hold less, ground by the pond that dries slower,
rain on some days; every routine's water is applied to it, day by day, on the same
weather:

* ``day``: FieldAnt's irrigation day (`planner.day`), from where the rover ended the
  day before, on the field's water balance (`planner.balance`) as FieldAnt knows it:
  the station's ET0 and rain, the fixed probes' readings every morning, the rover's
  sensor along its track (read before it waters), and the water it gave;
* ``bayes`` and ``classic``: one cruise a day from ``start`` to ``target``, the Bayesian
  or the classic colony, dosed from the same balance;
* ``uniform``: the farmer's schedule without FieldAnt, every crop cell given the field's
  crop ET less the rain of the day before (FAO-56's ETc = kc ET0), the same to all;
* ``full``: every crop cell given a full root zone of water every day (a reference: no
  stress, most water);
* ``none``: no water;
* ``oracle``: a schedule that knows the truth (each cell's soil and today's weather) and
  gives each cell what keeps it just out of stress tomorrow, no more: what is possible.

A day: the morning's readings, the water, then the day's crop water use and rain; a crop
cell whose depletion is above the soil's ``p`` at the day's end is a stressed cell-day.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.balance import (
    Balance,
    BalanceParams,
    SoilWater,
    irrigate,
    observe,
    start_balance,
    step_day,
)
from planner.cruise import FieldState, PlanParams, RoundResult, plan
from planner.day import DayParams, plan_day
from planner.errors import ParameterError, PlanCancelled
from planner.grid import Cell, FieldGrid
from planner.truth import SoilTruth, TruthParams, soil_truth, step_truth, water_truth, weather
from planner.vehicle import Vehicle

__all__ = [
    "ALGORITHMS",
    "DrivenCruise",
    "SeasonAlgorithm",
    "SeasonDay",
    "SeasonParams",
    "simulate_season",
]

SeasonAlgorithm = Literal["day", "bayes", "classic", "uniform", "full", "none", "oracle"]
ALGORITHMS: tuple[SeasonAlgorithm, ...] = (
    "day",
    "bayes",
    "classic",
    "uniform",
    "full",
    "none",
    "oracle",
)
FloatGrid = NDArray[np.float64]


@dataclass(frozen=True)
class SeasonParams:
    """The season: its length, the field's nominal soil (what FieldAnt assumes), the
    simulated world, the sensors and the planners' settings."""

    days: int = 30
    soil: SoilWater = field(default_factory=SoilWater)
    truth: TruthParams = field(default_factory=TruthParams)
    balance: BalanceParams = field(default_factory=BalanceParams)
    day: DayParams = field(default_factory=DayParams)
    sensor_noise: float = 0.03
    #: fixed probes on crop cells (drawn from the seed), each read every morning
    probes: int = 0

    def __post_init__(self) -> None:
        if (
            isinstance(self.days, bool)
            or not isinstance(self.days, int)
            or not 1 <= self.days <= 365
        ):
            raise ParameterError(f"days must be a whole number from 1 to 365, got {self.days!r}")
        if isinstance(self.probes, bool) or not isinstance(self.probes, int) or self.probes < 0:
            raise ParameterError(f"probes must be a whole number, 0 or more, got {self.probes!r}")
        if not (math.isfinite(self.sensor_noise) and 0 <= self.sensor_noise <= 1):
            raise ParameterError(f"sensor_noise must be in [0, 1], got {self.sensor_noise!r}")


@dataclass(frozen=True)
class SeasonDay:
    """One day's outcome: crop cells stressed at its end, litres given (and of them,
    drained past field capacity), metres driven, refills, share of the crop watered,
    whether it rained."""

    day: int
    stressed: int
    litres: float
    metres: float
    refills: int
    coverage: float
    rain: bool
    drained: float = 0.0


@dataclass(frozen=True)
class DrivenCruise:
    """What a rover did with one round (``drive`` of `simulate_season`): litres it gave
    each cell, the cells it drove over (in order; its sensor reads them), metres and
    refills."""

    litres_per_cell: FloatGrid
    cells: NDArray[np.int64]
    metres: float
    refills: int


@dataclass
class _Knowledge:
    """What FieldAnt knows of the field: its balance, and the weather so far."""

    balance: Balance
    et0_seen: list[float]


def simulate_season(
    field: FieldGrid,
    start: Cell,
    target: Cell,
    *,
    algorithm: SeasonAlgorithm = "day",
    params: SeasonParams | None = None,
    plan_params: PlanParams | None = None,
    seed: int = 0,
    callback: Callable[[SeasonDay], bool | None] | None = None,
    vehicle: Vehicle | None = None,
    drive: Callable[[RoundResult], DrivenCruise] | None = None,
) -> list[SeasonDay]:
    """Run a season of ``params.days`` days with one routine (see the module docstring).

    Parameters
    ----------
    field : FieldGrid
    start, target : tuple of int
        Where the rover starts the season (every routine) and, for ``bayes`` and
        ``classic``, the cells every day's cruise runs between.
    algorithm : str, optional
        One of `ALGORITHMS`.
    params : SeasonParams, optional
    plan_params : PlanParams, optional
        The planner's parameters (colony, tank, pump, speed).
    seed : int, optional
        Seeds the soils, the weather, the sensors' noise, the probes and the plans; the
        same seed gives every routine the same world and weather.
    callback : callable, optional
        Called with each day once it is over; returning ``False`` cancels the season.
    vehicle : Vehicle, optional
        Each colony round is also routed for this vehicle (`planner.route`), for ``drive``.
    drive : callable, optional
        Drives a colony round and says what the rover did (a simulated rover,
        ``app.season``): the water, the sensor's cells, metres and refills are then the
        driven ones. Without it, the plan's own.

    Returns
    -------
    list of SeasonDay

    Raises
    ------
    ParameterError
        For an unknown algorithm.
    PlanCancelled
        When ``callback`` returned ``False``.
    """
    if algorithm not in ALGORITHMS:
        raise ParameterError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    p = params or SeasonParams()
    pp = plan_params or PlanParams()
    soil = p.soil
    area = field.cell_size**2
    world = soil_truth(field, soil, seed, p.truth)
    sky = weather(p.days, seed, p.truth)
    noise = np.random.default_rng([seed, 2])
    truth = world.drought.copy()
    crop = field.crop
    crop_cells = max(int(crop.sum()), 1)
    crop_at = np.argwhere(crop)
    picked = np.random.default_rng([seed, 3]).permutation(len(crop_at))[: p.probes]
    probes = crop_at[np.sort(picked)]
    known = _Knowledge(start_balance(field, soil, p.balance), [])
    here = start
    days: list[SeasonDay] = []
    for k in range(p.days):
        et0, rain = float(sky.et0_mm[k]), float(sky.rain_mm[k])
        litres = np.zeros(field.shape)
        metres, refills, read_cells = 0.0, 0, np.zeros((0, 2), dtype=np.int64)
        if algorithm in ("day", "bayes", "classic"):
            morning = _read(truth, probes, noise, p.sensor_noise, field)
            known.balance = observe(
                known.balance, field, morning, p.balance, sample=np.isfinite(morning)
            )
            expected = float(np.mean(known.et0_seen[-7:])) if known.et0_seen else p.truth.et0_mm
            if algorithm == "day":
                plan_of = plan_day(
                    field,
                    known.balance,
                    soil,
                    start=here,
                    et0_mm=expected,
                    params=pp,
                    day=p.day,
                    seed=seed * 1000 + k,
                    vehicle=vehicle,
                )
                rounds = [c.round for c in plan_of.cruises]
                here = plan_of.end
            else:
                rounds = [
                    _cruise(
                        field, known.balance, soil, start, target, algorithm, pp, seed, k, vehicle
                    )
                ]
            for r in rounds:
                if drive is not None:
                    driven = drive(r)
                    given, path = driven.litres_per_cell, driven.cells.reshape(-1, 2)
                    metres, refills = metres + driven.metres, refills + driven.refills
                else:
                    assert r.irrigation.cell_litres is not None
                    given, path = r.irrigation.cell_litres, r.path
                    metres += r.irrigation.driven_metres
                    refills += r.irrigation.refills
                litres += given
                read_cells = np.vstack([read_cells, path])
            # The rover's sensor read each cell it drove over before watering it.
            readings = _read(truth, read_cells, noise, p.sensor_noise, field)
            not_random = np.zeros(field.shape, dtype=bool)  # it went where the plan sent it
            known.balance = observe(known.balance, field, readings, p.balance, sample=not_random)
            known.balance = irrigate(known.balance, field, soil, litres, area)
        elif algorithm == "uniform":
            yesterday_et0 = known.et0_seen[-1] if known.et0_seen else p.truth.et0_mm
            yesterday_rain = float(sky.rain_mm[k - 1]) if k else 0.0
            depth = max(soil.kc * yesterday_et0 - yesterday_rain, 0.0) / soil.efficiency
            litres = np.where(crop, depth * area, 0.0)
            metres = _swath_metres(field, pp)
        elif algorithm == "full":
            litres = np.where(crop, soil.taw_mm * area / soil.efficiency, 0.0)
            metres = _swath_metres(field, pp)
        elif algorithm == "oracle":
            litres = _just_enough(truth, world, soil, field, et0, rain, area)
        drained = _drained_litres(truth, world, soil, litres, area)
        truth = water_truth(truth, world, soil, litres, area)
        truth = step_truth(truth, world, soil, et0_mm=et0, rain_mm=rain, field=field)
        if algorithm in ("day", "bayes", "classic"):
            known.balance = step_day(
                known.balance, field, soil, et0_mm=et0, rain_mm=rain, params=p.balance
            )
        known.et0_seen.append(et0)
        days.append(
            SeasonDay(
                k + 1,
                int((crop & (truth > soil.p)).sum()),
                float(litres.sum()),
                metres,
                refills,
                float((crop & (litres > 0)).sum()) / crop_cells,
                rain > 0,
                drained,
            )
        )
        if callback is not None and callback(days[-1]) is False:
            raise PlanCancelled(f"season cancelled after day {k + 1} of {p.days}")
    return days


def _read(
    truth: FloatGrid,
    cells: NDArray[np.int64],
    noise: np.random.Generator,
    sd: float,
    field: FieldGrid,
) -> FloatGrid:
    """Readings of ``cells`` (the truth and the sensor's noise), NaN elsewhere."""
    out = np.full(field.shape, np.nan)
    if len(cells):
        cells = np.unique(cells.reshape(-1, 2), axis=0)
        sensed = truth[cells[:, 0], cells[:, 1]] + noise.normal(0.0, sd, len(cells))
        out[cells[:, 0], cells[:, 1]] = np.clip(sensed, 0.0, 1.0)
    return out


def _cruise(
    field: FieldGrid,
    balance: Balance,
    soil: SoilWater,
    start: Cell,
    target: Cell,
    algorithm: Literal["bayes", "classic"],
    pp: PlanParams,
    seed: int,
    k: int,
    vehicle: Vehicle | None,
) -> RoundResult:
    """A start-to-target cruise dosed from the balance (each watered cell back to 0)."""
    dosed = replace(
        pp, irrigation=replace(pp.irrigation, litres_per_m2=soil.taw_mm / soil.efficiency)
    )
    state = FieldState.empty(field.shape)
    state = replace(state, dose=np.where(field.crop, balance.drought, 0.0))
    result = plan(
        field,
        start,
        target,
        algorithm=algorithm,
        params=dosed,
        seed=seed * 1000 + k,
        state=state,
        vehicle=vehicle,
    )
    return result.rounds[0]


def _swath_metres(field: FieldGrid, pp: PlanParams) -> float:
    """A pass over every crop cell in swaths ``2 * spray_radius + 1`` cells wide."""
    return float(field.crop.sum()) * field.cell_size / (2 * pp.spray_radius + 1)


def _just_enough(
    truth: FloatGrid,
    world: SoilTruth,
    soil: SoilWater,
    field: FieldGrid,
    et0: float,
    rain: float,
    area: float,
) -> FloatGrid:
    """The oracle's water: what keeps each crop cell at ``p`` less a hair tomorrow."""
    unwatered = step_truth(truth, world, soil, et0_mm=et0, rain_mm=rain, field=field)
    over = np.where(field.crop, np.maximum(unwatered - (soil.p - 0.01), 0.0), 0.0)
    # Water given now also lowers today's use a little (Ks): the over-shoot is small.
    litres: FloatGrid = over * world.taw_mm * area / soil.efficiency
    return litres


def _drained_litres(
    truth: FloatGrid, world: SoilTruth, soil: SoilWater, litres: FloatGrid, area: float
) -> float:
    """Litres given past field capacity (they drain, unused)."""
    room = truth * world.taw_mm * area / soil.efficiency
    return float(np.maximum(litres - room, 0.0).sum())
