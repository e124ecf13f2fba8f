"""A season on one field: a drought truth that evolves day by day, one cruise a day.

Not part of the paper: the test bench of issue 10 for whether the Bayesian colony saves
water and keeps crops out of stress. Every day:

1. the cruise (one plan round from the day's state) waters the cells within its spray
   radius; a cell's drought falls by its litres over ``litres_per_m2`` of its area (the
   dose for drought ``E`` brings drought ``E`` to 0), a share ``spread`` of that reaching
   its eight neighbours; the rover's sensor reads the truth of every cell it drives
   over, with noise, before it waters, and so does each fixed probe (``probes``) that
   morning;
2. on a rain day (chance ``rain_chance``) every cell's drought falls by a uniform draw
   from ``rain``;
3. evapotranspiration dries every crop cell by ``et_per_day``, less near water (at the
   water's edge ``et_near_water`` of it);
4. a crop cell whose truth is above ``stress`` is a stressed cell-day.

The baselines run on the same days and weather (the weather has its own generator):
``uniform`` waters every crop cell its full dose (drought 1) every day, driven as one pass
of swaths ``2 * spray_radius + 1`` cells wide (its metres leave out the trips to refill
its tank, which it needs ``litres / tank_litres`` times); ``none`` never waters; ``classic`` is the
classic colony with the same dose rule as ``bayes``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner.cruise import FieldState, PlanParams, RoundResult, after_cruise, drought_truth, plan
from planner.errors import ParameterError, PlanCancelled
from planner.grid import WATER, Cell, FieldGrid
from planner.irrigation import irrigated_mask
from planner.vehicle import Vehicle

__all__ = ["DrivenCruise", "SeasonAlgorithm", "SeasonDay", "SeasonParams", "simulate_season"]

SeasonAlgorithm = Literal["bayes", "classic", "uniform", "none"]
FloatGrid = NDArray[np.float64]


@dataclass(frozen=True)
class SeasonParams:
    """The season's weather, soil and sensors (drought index units a day)."""

    days: int = 30
    et_per_day: float = 0.05
    et_near_water: float = 0.5
    rain_chance: float = 0.15
    rain: tuple[float, float] = (0.1, 0.4)
    spread: float = 0.1
    stress: float = 0.7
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
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if f.name not in ("days", "probes") and not all(
                math.isfinite(v) and 0 <= v <= 1 for v in values
            ):
                raise ParameterError(f"{f.name} must be in [0, 1], got {value!r}")
        if self.rain[0] > self.rain[1]:
            raise ParameterError(f"rain must be (least, most), got {self.rain!r}")


@dataclass(frozen=True)
class SeasonDay:
    """One day's outcome: crop cells stressed at its end, litres, metres driven, refills,
    share of crop cells watered, whether it rained."""

    day: int
    stressed: int
    litres: float
    metres: float
    refills: int
    coverage: float
    rain: bool


@dataclass(frozen=True)
class DrivenCruise:
    """What a rover did with one day's round (``drive`` of `simulate_season`): litres it
    gave each cell, the cells it drove over (in order; its sensor reads them), metres
    and refills."""

    litres_per_cell: FloatGrid
    cells: NDArray[np.int64]
    metres: float
    refills: int


def _evapotranspiration(field: FieldGrid, p: SeasonParams) -> FloatGrid:
    water = field.terrain == WATER
    if water.any():
        dist = ndimage.distance_transform_edt(~water)
        near = p.et_near_water + (1.0 - p.et_near_water) * dist / max(float(dist.max()), 1.0)
    else:
        near = np.ones(field.shape)
    et: FloatGrid = np.where(field.crop, p.et_per_day * near, 0.0)
    return et


def _wet(truth: FloatGrid, volume: FloatGrid, per_cell: float, spread: float) -> FloatGrid:
    """The truth after ``volume`` litres per cell; ``per_cell`` litres remove drought 1."""
    wetting = volume / per_cell
    around = ndimage.convolve(wetting, np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]]) / 8.0)
    wet: FloatGrid = np.clip(truth - (1 - spread) * wetting - spread * around, 0.0, 1.0)
    return wet


def simulate_season(
    field: FieldGrid,
    start: Cell,
    target: Cell,
    *,
    algorithm: SeasonAlgorithm = "bayes",
    params: SeasonParams | None = None,
    plan_params: PlanParams | None = None,
    seed: int = 0,
    callback: Callable[[SeasonDay], bool | None] | None = None,
    vehicle: Vehicle | None = None,
    drive: Callable[[RoundResult], DrivenCruise] | None = None,
) -> list[SeasonDay]:
    """Run a season of ``params.days`` days, one cruise a day from ``start`` to ``target``.

    Parameters
    ----------
    field : FieldGrid
    start, target : tuple of int
        The cells every day's cruise runs between.
    algorithm : {"bayes", "classic", "uniform", "none"}, optional
    params : SeasonParams, optional
    plan_params : PlanParams, optional
        The planner's parameters (colony, irrigation, dose estimate).
    seed : int, optional
        Seeds the initial truth, the weather, the sensor noise and the plans; the same
        seed gives every algorithm the same truth and weather.
    callback : callable, optional
        Called with each day once it is over; returning ``False`` cancels the season.
    vehicle : Vehicle, optional
        Each colony round is also routed for this vehicle (`planner.route`), for ``drive``.
    drive : callable, optional
        Drives a colony day's round and says what the rover did (a simulated rover,
        ``app.season``): the water, the sensor's cells, metres and refills are then the
        driven ones. Without it, the plan's own: its path and its doses.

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
    if algorithm not in ("bayes", "classic", "uniform", "none"):
        raise ParameterError(
            f"algorithm must be 'bayes', 'classic', 'uniform' or 'none', got {algorithm!r}"
        )
    p = params or SeasonParams()
    pp = plan_params or PlanParams()
    weather = np.random.default_rng([seed, 1])
    noise = np.random.default_rng([seed, 2])
    truth = drought_truth(field, seed)
    et = _evapotranspiration(field, p)
    crop = field.crop
    crop_cells = max(int(crop.sum()), 1)
    per_cell = field.cell_size**2 * pp.irrigation.litres_per_m2
    swath = 2 * pp.spray_radius + 1
    state = FieldState.empty(field.shape)
    age = np.full(field.shape, np.nan)
    crop_at = np.argwhere(crop)
    picked = np.random.default_rng([seed, 3]).permutation(len(crop_at))[: p.probes]
    probes = crop_at[np.sort(picked)]
    days: list[SeasonDay] = []
    for day in range(1, p.days + 1):
        rain = bool(weather.random() < p.rain_chance)
        rained = weather.uniform(*p.rain)  # drawn every day: the weather never depends on us
        litres, metres, refills, watered = 0.0, 0.0, 0, np.zeros(field.shape, dtype=bool)
        if algorithm == "uniform":
            watered = crop.copy()
            volume = np.where(crop, per_cell, 0.0)
            litres = float(volume.sum())
            metres = crop_cells * field.cell_size / swath
            refills = max(math.ceil(litres / pp.irrigation.tank_litres) - 1, 0)
            truth = _wet(truth, volume, per_cell, p.spread)
        elif algorithm in ("bayes", "classic"):
            state = replace(state, measured_age_days=age)
            r = plan(
                field,
                start,
                target,
                algorithm=algorithm,
                params=pp,
                seed=seed * 1000 + day,
                state=state,
                vehicle=vehicle,
            ).rounds[0]
            if drive is None:
                path = r.path
                watered = irrigated_mask(field.shape, path, pp.spray_radius) & crop
                dose = state.estimate(field, pp.estimate).dose
                dry = watered & (dose >= pp.irrigation.dry_threshold)
                volume = np.where(dry, per_cell * dose, 0.0)
                litres, metres, refills = (
                    r.irrigation.total_litres,
                    r.irrigation.driven_metres,
                    r.irrigation.refills,
                )
            else:
                driven = drive(r)
                path, volume = driven.cells.reshape(-1, 2), driven.litres_per_cell
                watered = (volume > 0) & crop
                litres, metres, refills = float(volume.sum()), driven.metres, driven.refills
            readings = np.full(field.shape, np.nan)
            read = np.vstack([probes, path])  # this morning's probes, then the rover's sensor
            sensed = truth[read[:, 0], read[:, 1]] + noise.normal(0, p.sensor_noise, len(read))
            readings[read[:, 0], read[:, 1]] = np.clip(sensed, 0.0, 1.0)
            truth = _wet(truth, volume, per_cell, p.spread)
            state = after_cruise(field, state, watered, readings, pp)
            age = np.where(np.isfinite(readings), 0.0, age)
        if rain:
            truth = np.clip(truth - rained, 0.0, 1.0)
        truth = np.clip(truth + et, 0.0, 1.0)
        age = age + 1.0
        days.append(
            SeasonDay(
                day,
                int((crop & (truth > p.stress)).sum()),
                litres,
                metres,
                refills,
                float(watered.sum()) / crop_cells,
                rain,
            )
        )
        if callback is not None and callback(days[-1]) is False:
            raise PlanCancelled(f"season cancelled after day {day} of {p.days}")
    return days
