"""The best estimate of each cell's drought, for the dose (docs/specification.md section 7).

Route choice and dose ask different questions. The ants follow the paper's maximum-risk
rule: unexplored ground counts as driest (`planner.cruise.drought_grid`), so it is
visited first. The water a cell gets should follow what its soil most likely is: this
module's estimate.

A measured cell keeps its latest reading, aged by the drying rate since it was taken. An
unmeasured cell's estimate is a normal posterior: the field prior (the mean of the aged
readings, or ``EstimateParams.prior`` with none) counts as ``prior_weight`` observations,
and each reading as ``w = exp(-d**2 / (2 * range**2))`` observations (``d`` its distance).
The posterior mean is the weighted mean of those, its spread ``prior_sd / sqrt(total
weight)``. Both sums over readings are one Gaussian filter of the map each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.stats import norm

from planner.errors import ParameterError
from planner.grid import FieldGrid

__all__ = ["DroughtEstimate", "EstimateParams", "drought_estimate"]

FloatGrid = NDArray[np.float64]


@dataclass(frozen=True)
class EstimateParams:
    """How readings become each cell's dose drought.

    ``prior``: drought assumed where a field has no reading at all; ``prior_sd``: how
    much drought varies over a field before readings say more; ``prior_weight``: the
    field prior's weight in readings; ``range_m``: how far a reading informs its
    neighbours (the Gaussian's sigma, metres); ``dry_rate_per_day``: drought gained per
    day since a reading; ``dose_quantile``: the quantile of a cell's posterior it is
    watered for (0.5, the mean; higher waters toward the upper estimate).
    """

    prior: float = 0.5
    prior_sd: float = 0.25
    prior_weight: float = 1.0
    range_m: float = 5.0
    dry_rate_per_day: float = 0.05
    dose_quantile: float = 0.5

    def __post_init__(self) -> None:
        ranges = {
            "prior": (0.0, 1.0),
            "prior_sd": (0.0, 1.0),
            "prior_weight": (1e-6, 1e6),
            "range_m": (1e-3, 1e4),
            "dry_rate_per_day": (0.0, 1.0),
            "dose_quantile": (0.01, 0.99),
        }
        for f in fields(self):
            value = getattr(self, f.name)
            lo, hi = ranges[f.name]
            if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
                raise ParameterError(f"{f.name} must be in [{lo:g}, {hi:g}], got {value!r}")


@dataclass(frozen=True)
class DroughtEstimate:
    """Per cell: posterior ``mean`` and ``sd`` of drought, whether it was ``measured``,
    and ``dose``, the drought it is watered for (0 on non-traversable cells)."""

    mean: FloatGrid
    sd: FloatGrid
    measured: NDArray[np.bool_]
    dose: FloatGrid
    field_prior: float


def drought_estimate(
    field: FieldGrid,
    measured: FloatGrid,
    age_days: FloatGrid | None = None,
    params: EstimateParams | None = None,
) -> DroughtEstimate:
    """The best estimate of every cell's drought from its readings.

    Parameters
    ----------
    field : FieldGrid
    measured : ndarray of float, shape ``field.shape``
        Each cell's latest reading (NaN where none).
    age_days : ndarray of float, optional
        Days since each reading was taken (default: all just taken).
    params : EstimateParams, optional

    Returns
    -------
    DroughtEstimate

    Raises
    ------
    ParameterError
        If ``measured`` or ``age_days`` does not have the field's shape.
    """
    p = params or EstimateParams()
    if np.shape(measured) != field.shape or (
        age_days is not None and np.shape(age_days) != field.shape
    ):
        raise ParameterError(f"readings and their ages must have the field's shape {field.shape}")
    has = np.isfinite(measured) & field.traversable
    age = np.zeros(field.shape) if age_days is None else np.nan_to_num(age_days, nan=0.0)
    aged = np.where(has, np.clip(np.nan_to_num(measured) + p.dry_rate_per_day * age, 0, 1), 0.0)
    prior = float(aged[has].mean()) if has.any() else p.prior
    sigma = p.range_m / field.cell_size
    # gaussian_filter normalises its kernel (radius int(4 sigma + 0.5), as scipy's);
    # the sums need the unnormalised weights.
    reach = int(4.0 * sigma + 0.5)
    taps = np.arange(-reach, reach + 1)
    scale = float(np.exp(-(taps**2) / (2 * sigma**2)).sum()) ** 2

    def weighted(values: FloatGrid) -> FloatGrid:
        smooth = ndimage.gaussian_filter(values, sigma, mode="constant", truncate=4.0)
        result: FloatGrid = smooth * scale
        return result

    weight = p.prior_weight + weighted(has.astype(float))
    mean = (p.prior_weight * prior + weighted(aged)) / weight
    sd = p.prior_sd / np.sqrt(weight)
    mean = np.where(has, aged, np.clip(mean, 0.0, 1.0))
    sd = np.where(has, 0.0, sd)
    z = float(norm.ppf(p.dose_quantile))
    dose = np.where(field.traversable, np.clip(mean + z * sd, 0.0, 1.0), 0.0)
    return DroughtEstimate(
        np.where(field.traversable, mean, 0.0),
        np.where(field.traversable, sd, 0.0),
        has,
        dose,
        prior,
    )
