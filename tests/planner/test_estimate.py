"""The dose's drought estimate: aged readings, a posterior shrunk to the field prior."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from planner import (
    EstimateParams,
    FieldState,
    ParameterError,
    PlanParams,
    after_cruise,
    drought_estimate,
    plan,
)
from planner.maps import bundled_map

from .helpers import grid, small_params

OPEN = grid("\n".join(["c" * 30] * 30))


def readings(*cells: tuple[int, int, float]) -> np.ndarray:
    measured = np.full(OPEN.shape, np.nan)
    for r, c, value in cells:
        measured[r, c] = value
    return measured


def test_a_measured_cell_keeps_its_reading_aged_by_the_drying_rate() -> None:
    measured = readings((3, 3, 0.4), (20, 20, 0.95))
    age = np.where(np.isfinite(measured), 2.0, np.nan)
    est = drought_estimate(OPEN, measured, age, EstimateParams(dry_rate_per_day=0.05))
    assert est.mean[3, 3] == pytest.approx(0.5) and est.sd[3, 3] == 0.0
    assert est.mean[20, 20] == 1.0  # drought saturates at 1
    assert est.measured.sum() == 2 and est.dose[3, 3] == pytest.approx(0.5)


def test_an_unmeasured_cell_is_the_weighted_mean_of_prior_and_readings() -> None:
    measured = readings((10, 10, 0.2), (10, 16, 0.8))
    est = drought_estimate(OPEN, measured, params=EstimateParams(range_m=5.0, prior_weight=1.0))
    prior = 0.5  # the mean of the field's readings
    assert est.field_prior == pytest.approx(prior)
    # Cell (13, 12): 3^2 + 2^2 = 13 from the first reading, 3^2 + 4^2 = 25 from the second.
    w1, w2 = math.exp(-13 / 50), math.exp(-25 / 50)
    expected = (1.0 * prior + w1 * 0.2 + w2 * 0.8) / (1.0 + w1 + w2)
    assert est.mean[13, 12] == pytest.approx(expected, rel=1e-9)
    assert est.sd[13, 12] == pytest.approx(0.25 / math.sqrt(1.0 + w1 + w2), rel=1e-9)
    # Far from every reading (21 cells: weight 1e-4) it is all but the field prior.
    assert est.mean[29, 0] == pytest.approx(prior, abs=1e-4)
    assert est.sd[29, 0] == pytest.approx(0.25, rel=1e-3)


def test_without_readings_every_cell_gets_the_configured_prior() -> None:
    est = drought_estimate(OPEN, readings(), params=EstimateParams(prior=0.35))
    assert np.allclose(est.mean, 0.35) and not est.measured.any()


def test_a_cautious_quantile_waters_toward_the_upper_estimate() -> None:
    measured = readings((10, 10, 0.3))
    mean = drought_estimate(OPEN, measured)
    upper = drought_estimate(OPEN, measured, params=EstimateParams(dose_quantile=0.9))
    z = norm.ppf(0.9)
    np.testing.assert_allclose(upper.dose[0, 29], mean.mean[0, 29] + z * mean.sd[0, 29])
    assert upper.dose[10, 10] == mean.dose[10, 10] == pytest.approx(0.3)


def test_obstacles_and_water_get_no_dose() -> None:
    f = grid("c#~\nccc")
    est = drought_estimate(f, np.full(f.shape, np.nan))
    assert est.dose.tolist() == [[0.5, 0.0, 0.0], [0.5, 0.5, 0.5]]


def test_bad_shapes_and_parameters_are_refused() -> None:
    with pytest.raises(ParameterError, match="field's shape"):
        drought_estimate(OPEN, np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="dose_quantile must be in"):
        EstimateParams(dose_quantile=1.0)


def test_the_first_cruise_doses_the_prior_not_the_maximum_risk() -> None:
    farm = bundled_map("farm")
    params = small_params(20, 10)
    r = plan(farm, farm.start, farm.target, params=params, seed=0).rounds[0]
    # No readings: every crop cell sprayed gets the prior's 0.5 of the uniform dose.
    assert r.irrigation.total_litres == pytest.approx(0.5 * r.irrigation.uniform_litres)
    assert r.estimated_share == 1.0
    # The route is still chosen with unexplored ground as driest: the same path as with
    # a prior of 1, which doses the maximum.
    full = PlanParams(colony=params.colony, estimate=EstimateParams(prior=1.0))
    r1 = plan(farm, farm.start, farm.target, params=full, seed=0).rounds[0]
    np.testing.assert_array_equal(r.path, r1.path)
    assert r1.irrigation.total_litres == pytest.approx(r1.irrigation.uniform_litres)


def test_readings_a_cruise_takes_are_fresh_for_the_next() -> None:
    state = FieldState(
        np.zeros(OPEN.shape, dtype=np.int64), readings((1, 1, 0.3)), 1.0, np.full(OPEN.shape, 4.0)
    )
    new = after_cruise(OPEN, state, np.zeros(OPEN.shape, dtype=bool), readings((2, 2, 0.6)))
    assert new.measured_age_days is not None
    assert new.measured_age_days[2, 2] == 0.0 and new.measured_age_days[1, 1] == 4.0
    est = new.estimate(OPEN, EstimateParams(dry_rate_per_day=0.1))
    assert est.mean[1, 1] == pytest.approx(0.7) and est.mean[2, 2] == pytest.approx(0.6)
