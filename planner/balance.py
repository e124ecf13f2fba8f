"""The water balance of every cell: FAO-56's root-zone depletion, filtered with readings.

The agronomic frame is FAO-56's single-coefficient water balance (Allen et al. 1998,
ch. 8): a cell's root zone holds ``taw_mm`` of water the crop can use (total available
water, field capacity to wilting point over the root depth); its depletion ``Dr`` grows
by the crop's water use ``ETc = kc * ET0`` (less under stress: ``Ks``), and falls by
effective rain and by the irrigation that reaches the root zone; water beyond field
capacity drains. The paper's 0-1 drought index is ``D = Dr / TAW``, so agronomists can
read it: 0 at field capacity, 1 at the wilting point, stress from ``D > p``.

What FieldAnt does not know it estimates, per cell, as a two-state Kalman filter
(``x = [D, k]``): the depletion ``D`` and the cell's drying factor ``k`` (a multiplier
of ``ETc``: a sandy patch dries faster than loam, the edge of a pond slower). A day
predicts ``D += k * Ks * kc * ET0 / TAW - (rain + irrigation) / TAW`` with its
uncertainty; a reading is an observation of ``D`` with the sensor's noise; successive
readings teach ``k`` through the correlation the predictions build between the two.
Each day's innovations (what readings said beyond the prediction) spread to the cells
near them with a Gaussian kernel of ``range_m``: soils and their water are alike over
metres, so one probe informs its neighbours (kernel regression with a prior weight, as
simple kriging with a Gaussian covariance would, in a few whole-grid filters).

Everything is whole-grid numpy: a day is a handful of array operations and two Gaussian
filters, so a season of a 400 x 400 field replays in well under a second.

Examples
--------
>>> import numpy as np
>>> from planner import parse_text
>>> field = parse_text("cccc\\ncccc")
>>> soil = SoilWater(taw_mm=10.0)
>>> b = start_balance(field, soil)
>>> b = step_day(b, field, soil, et0_mm=1.0)  # a dry day: 1 mm of ETc on 10 mm
>>> round(float(b.drought[0, 0] - b.drought.mean()), 6)
0.0
>>> reading = np.full(field.shape, np.nan); reading[0, 0] = 0.2
>>> b = observe(b, field, reading)
>>> bool(b.sd[0, 0] < b.sd[1, 3])  # the read cell is known best
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.special import ndtr

from planner.errors import ParameterError
from planner.grid import FieldGrid

__all__ = [
    "Balance",
    "BalanceParams",
    "SoilWater",
    "irrigate",
    "observe",
    "start_balance",
    "step_day",
]

FloatGrid = NDArray[np.float64]


def _check(obj: object, ranges: dict[str, tuple[float, float]]) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        lo, hi = ranges[f.name]
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not (ok and math.isfinite(value) and lo <= value <= hi):
            raise ParameterError(f"{f.name} must be in [{lo:g}, {hi:g}], got {value!r}")


@dataclass(frozen=True)
class SoilWater:
    """A field's root zone and crop, FAO-56's terms.

    ``taw_mm``: total available water (mm, litres a square metre) between field capacity
    and wilting point over the root depth (`from_soil`); ``p``: the share of it the crop
    uses without stress (the drought index where stress begins); ``kc``: the crop
    coefficient (``ETc = kc * ET0``); ``efficiency``: the share of applied water that
    reaches the root zone.

    The defaults are the paper's scale, which the default rover (20 L tank, 0.2 L/s)
    can keep: a litre a square metre undoes a unit of drought. A real field gives its
    soil (`from_soil`) and gets FAO-56's numbers, and needs a rover sized for them (the
    irrigation day says what it cannot reach).
    """

    taw_mm: float = 1.0
    p: float = 0.5
    kc: float = 1.0
    efficiency: float = 1.0

    def __post_init__(self) -> None:
        _check(
            self,
            {"taw_mm": (1e-3, 1e4), "p": (0.05, 0.95), "kc": (0.0, 3.0), "efficiency": (0.05, 1.0)},
        )

    @classmethod
    def from_soil(
        cls,
        field_capacity: float,
        wilting_point: float,
        root_depth_m: float,
        *,
        p: float = 0.5,
        kc: float = 1.0,
        efficiency: float = 1.0,
    ) -> SoilWater:
        """TAW = 1000 (theta_FC - theta_WP) Zr mm (FAO-56 eq. 82).

        >>> SoilWater.from_soil(0.30, 0.15, 0.5).taw_mm
        75.0
        """
        if not 0 <= wilting_point < field_capacity <= 1:
            raise ParameterError(
                "the soil's water contents must be 0 <= wilting point < field capacity <= 1, "
                f"got {wilting_point!r} and {field_capacity!r}"
            )
        taw = round(1000.0 * (field_capacity - wilting_point) * root_depth_m, 6)
        return cls(taw_mm=taw, p=p, kc=kc, efficiency=efficiency)

    def litres_for(self, drought: FloatGrid | float, area_m2: float) -> FloatGrid | float:
        """Litres to apply to refill ``drought`` on ``area_m2`` (what reaches the roots
        is ``efficiency`` of it)."""
        return drought * self.taw_mm * area_m2 / self.efficiency


@dataclass(frozen=True)
class BalanceParams:
    """The filter's uncertainties (drought index units, a day) and the soils' range.

    ``prior``/``prior_sd``: a cell's depletion before anything is known; ``rate_sd``:
    how much a cell's drying factor may differ from 1 before readings say (0.8: from a
    fifth to nearly twice the field's rate, within a standard deviation); ``process_sd``: daily
    change of depletion the model does not explain; ``rate_drift_sd``: daily drift of
    the factor; ``sensor_sd``: a reading's noise; ``range_m``: how far a reading's news
    carries to unmeasured cells (the Gaussian's sigma); ``prior_weight``: the weight of a
    cell's own prediction against its neighbours' news, in readings; ``nugget_sd`` and
    ``rate_nugget_sd``: how much a cell may differ from its read neighbours however
    many readings they have (no two cells' soils are alike), the least uncertainty
    their news leaves it with; ``field_share``: how much of the field's news (the read
    cells' mean change, their mean drying factor) reaches cells no reading is near.
    """

    prior: float = 0.5
    prior_sd: float = 0.25
    rate_sd: float = 0.8
    process_sd: float = 0.02
    rate_drift_sd: float = 0.05
    sensor_sd: float = 0.05
    range_m: float = 4.0
    prior_weight: float = 1.0
    nugget_sd: float = 0.05
    rate_nugget_sd: float = 0.5
    field_share: float = 0.5

    def __post_init__(self) -> None:
        _check(
            self,
            {
                "prior": (0.0, 1.0),
                "prior_sd": (1e-4, 1.0),
                "rate_sd": (0.0, 5.0),
                "process_sd": (0.0, 1.0),
                "rate_drift_sd": (0.0, 1.0),
                "sensor_sd": (1e-4, 1.0),
                "range_m": (1e-3, 1e4),
                "prior_weight": (1e-6, 1e6),
                "nugget_sd": (0.0, 1.0),
                "rate_nugget_sd": (0.0, 5.0),
                "field_share": (0.0, 1.0),
            },
        )


@dataclass(frozen=True)
class Balance:
    """Every cell's estimated depletion and drying factor, with their uncertainty.

    ``drought`` is the mean of ``D = Dr / TAW`` and ``var`` its variance; ``rate`` the
    mean drying factor ``k`` and ``rate_var`` its variance; ``cov`` their covariance;
    ``days`` how many days have been stepped. Non-traversable cells hold 0.
    """

    drought: FloatGrid
    var: FloatGrid
    rate: FloatGrid
    rate_var: FloatGrid
    cov: FloatGrid
    days: int = 0
    #: cells whose readings sample the field (fixed probes), for the field's own factor
    sampled: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))

    @property
    def sd(self) -> FloatGrid:
        result: FloatGrid = np.sqrt(np.maximum(self.var, 0.0))
        return result

    def quantile(self, z: float) -> FloatGrid:
        """The drought at ``z`` standard deviations above the mean, in [0, 1]."""
        result: FloatGrid = np.clip(self.drought + z * self.sd, 0.0, 1.0)
        return result

    def forecast(self, soil: SoilWater, et0_mm: float, days: float = 1.0) -> FloatGrid:
        """The mean drought ``days`` dry days on (no rain, no water given), ET0 a day."""
        ks = _stress_factor(self.drought, soil.p)
        result: FloatGrid = np.clip(
            self.drought + days * self.rate * ks * soil.kc * et0_mm / soil.taw_mm, 0.0, 1.0
        )
        return result


def start_balance(
    field: FieldGrid, soil: SoilWater, params: BalanceParams | None = None
) -> Balance:
    """Every cell at the prior: depletion ``params.prior``, drying factor 1."""
    p = params or BalanceParams()
    on = field.traversable
    return Balance(
        np.where(on, p.prior, 0.0),
        np.where(on, p.prior_sd**2, 0.0),
        np.where(on, 1.0, 0.0),
        np.where(on, p.rate_sd**2, 0.0),
        np.zeros(field.shape),
        sampled=np.zeros(field.shape, dtype=bool),
    )


def _stress_factor(drought: FloatGrid, p: float) -> FloatGrid:
    """FAO-56's Ks: 1 while ``D <= p``, falling to 0 at the wilting point (eq. 84)."""
    ks: FloatGrid = np.clip((1.0 - drought) / (1.0 - p), 0.0, 1.0)
    return ks


def step_day(
    balance: Balance,
    field: FieldGrid,
    soil: SoilWater,
    *,
    et0_mm: float,
    rain_mm: float = 0.0,
    params: BalanceParams | None = None,
) -> Balance:
    """One day on: the crop uses ``k * Ks * kc * ET0`` and rain refills, water past field
    capacity drains (`irrigate` adds the water given)."""
    if not (math.isfinite(et0_mm) and et0_mm >= 0 and math.isfinite(rain_mm) and rain_mm >= 0):
        raise ParameterError(f"ET0 and rain must be 0 or more, got {et0_mm!r} and {rain_mm!r}")
    p = params or BalanceParams()
    b, on = balance, field.traversable
    # The day as a linear step in [D, k]: D' = D + u k - r, with u the depletion the
    # crop's use would add at k = 1 (under the stress the mean depletion gives).
    u = _stress_factor(b.drought, soil.p) * soil.kc * et0_mm / soil.taw_mm
    drought = b.drought + u * b.rate - rain_mm / soil.taw_mm
    # P' = F P F^T + Q with F = [[1, u], [0, 1]]
    var = b.var + 2 * u * b.cov + u**2 * b.rate_var + p.process_sd**2
    cov = b.cov + u * b.rate_var
    rate_var = b.rate_var + p.rate_drift_sd**2
    # Rain past field capacity drains (`_drained`), and a soil at the wilting point
    # dries no further.
    drought, var, cov = _drained(drought, var, cov)
    drought = np.minimum(drought, 1.0)
    return Balance(
        np.where(on, drought, 0.0),
        np.where(on, var, 0.0),
        b.rate,
        np.where(on, rate_var, 0.0),
        np.where(on, cov, 0.0),
        b.days + 1,
        b.sampled,
    )


def irrigate(
    balance: Balance, field: FieldGrid, soil: SoilWater, litres: FloatGrid, area_m2: float
) -> Balance:
    """The water given (``litres`` per cell, as the pump's flow and the track put it):
    depletion falls by what reaches the roots, and water past field capacity drains."""
    if np.shape(litres) != field.shape:
        raise ParameterError(f"litres must have the field's shape {field.shape}")
    depth = np.nan_to_num(np.asarray(litres, dtype=np.float64)) * soil.efficiency / area_m2
    drought, var, cov = _drained(balance.drought - depth / soil.taw_mm, balance.var, balance.cov)
    on = field.traversable
    return replace(
        balance,
        drought=np.where(on, np.minimum(drought, 1.0), 0.0),
        var=np.where(on, var, 0.0),
        cov=np.where(on, cov, 0.0),
    )


def _drained(
    mean: FloatGrid, var: FloatGrid, cov: FloatGrid
) -> tuple[FloatGrid, FloatGrid, FloatGrid]:
    """Depletion after water past field capacity drained: ``max(D, 0)`` of a normal
    ``D`` (the moments of the censored normal). Where the water surely exceeded the
    deficit the soil is known to be full; where it surely did not, nothing changes;
    between, both. The link to the drying factor survives in the share not drained."""
    sd = np.sqrt(np.maximum(var, 1e-12))
    a = mean / sd
    below = ndtr(a)  # the chance the soil was not filled
    density = np.exp(-0.5 * a**2) / math.sqrt(2 * math.pi)
    m1 = mean * below + sd * density
    m2 = (mean**2 + var) * below + mean * sd * density
    drained_var = np.maximum(m2 - m1**2, 1e-8)
    return np.maximum(m1, 0.0), drained_var, cov * below


def observe(
    balance: Balance,
    field: FieldGrid,
    readings: FloatGrid,
    params: BalanceParams | None = None,
    *,
    sample: NDArray[np.bool_] | None = None,
) -> Balance:
    """Readings (drought index, NaN where none): a Kalman update of each read cell's
    ``[D, k]``, and each update's news spread to the cells near it (`BalanceParams`).

    ``sample`` marks the readings that sample the field at random (fixed probes): the
    field's drying factor, which cells no reading has informed take, is learned from
    those (None: every reading counts as one)."""
    if np.shape(readings) != field.shape:
        raise ParameterError(f"readings must have the field's shape {field.shape}")
    p = params or BalanceParams()
    b = balance
    has = np.isfinite(readings) & field.traversable
    if not has.any():
        return b
    z = np.clip(np.nan_to_num(readings), 0.0, 1.0)
    # The update where read: K = P H^T / S with H = [1, 0], S = var + R.
    s = b.var + p.sensor_sd**2
    innovation = np.where(has, z - b.drought, 0.0)
    gain_d, gain_k = b.var / s, b.cov / s
    drought = b.drought + gain_d * innovation
    rate = b.rate + gain_k * innovation
    var = b.var - gain_d * b.var
    cov = b.cov - gain_d * b.cov
    rate_var = b.rate_var - gain_k * b.cov
    # The news of the read cells, for their neighbours: kernel regression of the day's
    # changes with the cell's own prediction weighing ``prior_weight`` readings.
    sigma = p.range_m / field.cell_size
    near = ndimage.gaussian_filter(has.astype(float), sigma, mode="constant")
    peak = ndimage.gaussian_filter(_impulse(sigma), sigma, mode="constant").max()
    weight = near / peak  # readings nearby, each counted by its kernel weight (1 at 0 m)
    share = weight / (weight + p.prior_weight)

    def spread(change: FloatGrid) -> FloatGrid:
        total = ndimage.gaussian_filter(np.where(has, change, 0.0), sigma, mode="constant")
        mean: FloatGrid = np.where(near > 1e-12, total / np.maximum(near, 1e-12), 0.0)
        return mean

    unread = ~has & field.traversable
    # An unmeasured cell takes the news as far as it is as uncertain as the read ones
    # were (the gain it would have had), times how much of it the neighbours carry.
    gain_u = b.var / s
    d_change = spread(drought - b.drought)
    k_change = spread(rate - b.rate)
    # The field's own drying factor for cells no reading has informed: the precision-
    # weighted mean of the probes' (fixed probes sample the crop at random; the rover's
    # readings do not: it drives where the plan sent it, to the needy, often the sandy).
    # An uninformed cell's factor moves to it as far as it is uninformed (partial pooling).
    sampled = b.sampled | (has if sample is None else (sample & has))
    informed = sampled & field.traversable & (rate_var < 0.5 * p.rate_sd**2)
    drought = np.where(unread, b.drought + share * np.minimum(gain_u * 2, 1.0) * d_change, drought)
    rate = np.where(unread, b.rate + share * k_change, rate)
    if informed.any():
        precision = 1.0 / np.maximum(rate_var[informed], 1e-8)
        field_rate = float((rate[informed] * precision).sum() / precision.sum())
        uninformed = np.clip(b.rate_var / max(p.rate_sd**2, 1e-12), 0.0, 1.0)
        rate = np.where(unread, rate + uninformed * p.field_share * (field_rate - rate), rate)
    var = np.where(
        unread, np.maximum(b.var * (1.0 - share * gain_u), np.minimum(p.nugget_sd**2, b.var)), var
    )
    rate_var = np.where(
        unread,
        np.maximum(b.rate_var * (1.0 - 0.5 * share), np.minimum(p.rate_nugget_sd**2, b.rate_var)),
        rate_var,
    )
    on = field.traversable
    return Balance(
        np.where(on, np.clip(drought, 0.0, 1.0), 0.0),
        np.where(on, np.maximum(var, 1e-8), 0.0),
        np.where(on, np.maximum(rate, 0.0), 0.0),
        np.where(on, np.maximum(rate_var, 1e-8), 0.0),
        np.where(on, cov, 0.0),
        b.days,
        sampled,
    )


def _impulse(sigma: float) -> FloatGrid:
    size = 2 * int(4 * sigma + 0.5) + 1
    grid = np.zeros((size, size))
    grid[size // 2, size // 2] = 1.0
    return grid
