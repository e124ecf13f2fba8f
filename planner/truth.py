"""The simulated world of the season simulator: soils FieldAnt does not know, and weather.

Not part of the paper, and never seen by the planner: the independent truth a season
(`planner.season`) applies every routine's water to. Each cell's root zone follows
FAO-56's balance (`planner.balance`) with its own soil:

* sandy patches (a smooth random field, ``sandy_share`` of the crop) hold less water
  (``sandy_taw`` of the field's) and dry faster (``sandy_rate``);
* ground within ``pond_reach_m`` of water dries slower (``pond_rate`` at the edge,
  rising to 1 at the reach): water from the pond reaches the roots;
* every cell's rate varies a little more (``rate_noise``).

The weather is one station's: a reference ET a day around ``et0_mm`` (a season's
swing and day-to-day noise) and rain on some days. Depletion is ``D = Dr / TAW`` as
everywhere in FieldAnt; the cell is stressed above the soil's ``p``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner.balance import SoilWater
from planner.errors import ParameterError
from planner.grid import WATER, FieldGrid

__all__ = ["SoilTruth", "TruthParams", "Weather", "soil_truth", "step_truth", "weather"]

FloatGrid = NDArray[np.float64]


@dataclass(frozen=True)
class TruthParams:
    """The simulated field's soils and weather (see the module docstring)."""

    sandy_share: float = 0.2
    sandy_rate: float = 1.6
    sandy_taw: float = 0.8
    pond_rate: float = 0.5
    pond_reach_m: float = 4.0
    rate_noise: float = 0.1
    patch_m: float = 5.0
    et0_mm: float = 0.06
    et0_swing: float = 0.25
    et0_noise: float = 0.15
    rain_chance: float = 0.15
    rain_mm: tuple[float, float] = (0.1, 0.5)
    start_drought: tuple[float, float] = (0.1, 0.4)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(isinstance(v, int | float) and math.isfinite(v) and v >= 0 for v in values):
                raise ParameterError(f"{f.name} must be 0 or more, got {value!r}")
        for name in ("sandy_share", "rain_chance"):
            if getattr(self, name) > 1:
                raise ParameterError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        for name in ("rain_mm", "start_drought"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ParameterError(f"{name} must be (least, most), got {(lo, hi)!r}")
        if not 0 < self.sandy_taw <= 10:
            raise ParameterError(f"sandy_taw must be in (0, 10], got {self.sandy_taw!r}")


@dataclass(frozen=True)
class SoilTruth:
    """Each cell's total available water (mm), drying factor and depletion at the
    season's start; ``sandy`` marks the sandy patches."""

    taw_mm: FloatGrid
    rate: FloatGrid
    drought: FloatGrid
    sandy: NDArray[np.bool_]


@dataclass(frozen=True)
class Weather:
    """The station's reference ET and rain (mm) of each day."""

    et0_mm: FloatGrid
    rain_mm: FloatGrid

    @property
    def days(self) -> int:
        return int(len(self.et0_mm))


def soil_truth(
    field: FieldGrid, soil: SoilWater, seed: int = 0, params: TruthParams | None = None
) -> SoilTruth:
    """The field's soils, drawn from ``seed`` (`TruthParams`); ``soil`` is the field's
    nominal soil (its TAW is loam's)."""
    p = params or TruthParams()
    rng = np.random.default_rng([seed, 10])
    sigma = p.patch_m / field.cell_size
    smooth = ndimage.gaussian_filter(rng.normal(size=field.shape), sigma, mode="reflect")
    crop = field.crop
    cut = np.quantile(smooth[crop], 1.0 - p.sandy_share) if crop.any() else np.inf
    sandy = (smooth >= cut) & field.traversable if p.sandy_share > 0 else np.zeros_like(crop)
    rate = np.where(sandy, p.sandy_rate, 1.0)
    water = field.terrain == WATER
    if water.any():
        dist = ndimage.distance_transform_edt(~water) * field.cell_size
        near = np.clip(dist / max(p.pond_reach_m, 1e-9), 0.0, 1.0)
        rate = rate * (p.pond_rate + (1.0 - p.pond_rate) * near)
    rate = rate * np.exp(rng.normal(0.0, p.rate_noise, field.shape))
    taw = np.where(sandy, soil.taw_mm * p.sandy_taw, soil.taw_mm)
    lo, hi = p.start_drought
    trend = _distance_trend(field)
    drought = lo + (hi - lo) * trend + rng.normal(0.0, 0.03, field.shape)
    on = field.traversable
    return SoilTruth(
        np.where(on, taw, soil.taw_mm),
        np.where(on, rate, 0.0),
        np.where(on, np.clip(drought, 0.0, 1.0), 0.0),
        sandy & on,
    )


def _distance_trend(field: FieldGrid) -> FloatGrid:
    """0 beside water to 1 farthest from it (the west edge without water)."""
    water = field.terrain == WATER
    if water.any():
        dist = ndimage.distance_transform_edt(~water)
    else:
        dist = np.broadcast_to(np.arange(field.shape[1], dtype=float), field.shape)
    trend: FloatGrid = dist / max(float(dist.max()), 1.0)
    return trend


def weather(days: int, seed: int = 0, params: TruthParams | None = None) -> Weather:
    """``days`` days of the station's reference ET and rain, drawn from ``seed`` alone
    (every routine of a season gets the same weather)."""
    p = params or TruthParams()
    rng = np.random.default_rng([seed, 11])
    t = np.arange(days, dtype=float)
    season = 1.0 + p.et0_swing * np.sin(2 * np.pi * (t / max(days, 1)) - np.pi / 2)
    et0 = p.et0_mm * season * np.exp(rng.normal(0.0, p.et0_noise, days))
    rainy = rng.random(days) < p.rain_chance
    rain = np.where(rainy, rng.uniform(*p.rain_mm, days), 0.0)
    return Weather(np.maximum(et0, 0.0), rain)


def step_truth(
    drought: FloatGrid,
    truth: SoilTruth,
    soil: SoilWater,
    *,
    et0_mm: float,
    rain_mm: float,
    field: FieldGrid,
) -> FloatGrid:
    """A day of the truth: each cell's crop uses ``rate * Ks * kc * ET0``, rain refills,
    past field capacity it drains."""
    ks = np.clip((1.0 - drought) / (1.0 - soil.p), 0.0, 1.0)
    use = truth.rate * ks * soil.kc * et0_mm / truth.taw_mm
    after = np.clip(drought + use - rain_mm / truth.taw_mm, 0.0, 1.0)
    result: FloatGrid = np.where(field.traversable, after, 0.0)
    return result


def water_truth(
    drought: FloatGrid, truth: SoilTruth, soil: SoilWater, litres: FloatGrid, area_m2: float
) -> FloatGrid:
    """The truth after ``litres`` per cell (what reaches the roots; the rest drains)."""
    depth = np.nan_to_num(litres) * soil.efficiency / area_m2
    result: FloatGrid = np.clip(drought - depth / truth.taw_mm, 0.0, 1.0)
    return result
