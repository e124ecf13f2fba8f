"""The water balance: FAO-56's depletion a day, the water given, readings as a Kalman update."""

import numpy as np
import pytest

from planner import ParameterError, parse_text
from planner.balance import (
    BalanceParams,
    SoilWater,
    irrigate,
    observe,
    start_balance,
    step_day,
)

FIELD = parse_text("\n".join(["c" * 12] * 6))
SOIL = SoilWater(taw_mm=10.0)


def test_a_day_adds_the_crops_water_use_and_rain_refills_to_field_capacity() -> None:
    sure = BalanceParams(prior=0.2, prior_sd=0.01, rate_sd=0.05)
    b = start_balance(FIELD, SOIL, sure)
    dry = step_day(b, FIELD, SOIL, et0_mm=1.0, params=sure)  # ETc 1 mm of 10 mm available
    assert np.allclose(dry.drought, 0.3)
    # An unsure soil's mean is that of max(D, 0): some of its spread was below zero.
    unsure = step_day(start_balance(FIELD, SOIL), FIELD, SOIL, et0_mm=1.0)
    assert np.allclose(unsure.drought, 0.6, atol=0.01)
    assert (dry.var > b.var).all()  # a prediction knows less than its start
    wet = step_day(dry, FIELD, SOIL, et0_mm=1.0, rain_mm=20.0)  # far past field capacity
    assert np.allclose(wet.drought, 0.0, atol=1e-6) and (wet.var < dry.var).all()
    # Under stress the crop uses less (FAO-56's Ks): from D = 0.9 a day adds less than 0.1.
    stressed = step_day(
        start_balance(FIELD, SOIL, BalanceParams(prior=0.9)), FIELD, SOIL, et0_mm=1.0
    )
    assert 0.9 < float(stressed.drought[0, 0]) < 0.95
    with pytest.raises(ParameterError, match="ET0 and rain"):
        step_day(b, FIELD, SOIL, et0_mm=-1.0)


def test_water_given_lowers_the_deficit_and_what_exceeds_it_drains() -> None:
    b = start_balance(FIELD, SOIL, BalanceParams(prior=0.5, prior_sd=0.01))
    litres = np.zeros(FIELD.shape)
    litres[0, 0], litres[0, 1] = 3.0, 50.0  # 3 mm and 50 mm on 1 m2 cells of 10 mm TAW
    after = irrigate(b, FIELD, SOIL, litres, area_m2=1.0)
    assert after.drought[0, 0] == pytest.approx(0.2, abs=1e-3)
    assert after.drought[0, 1] == pytest.approx(0.0, abs=1e-3)  # full, not below zero
    assert after.drought[3, 3] == pytest.approx(0.5)  # unwatered
    # Half of the water reaches the roots of a field irrigated at 50 % efficiency.
    leaky = SoilWater(taw_mm=10.0, efficiency=0.5)
    assert irrigate(b, FIELD, leaky, litres, 1.0).drought[0, 0] == pytest.approx(0.35, abs=1e-3)
    assert SOIL.litres_for(0.3, 2.0) == pytest.approx(6.0)  # 3 mm on 2 m2


def test_a_reading_updates_its_cell_most_and_its_neighbours_by_distance() -> None:
    b = start_balance(FIELD, SOIL)  # everything at 0.5 +- 0.25
    reading = np.full(FIELD.shape, np.nan)
    reading[2, 1] = 0.1
    after = observe(b, FIELD, reading, BalanceParams(sensor_sd=0.05))
    row = after.drought[2]
    assert row[1] == pytest.approx(0.1, abs=0.03)  # the sensor is far surer than the prior
    assert row[1] < row[3] < row[8] < 0.5  # news fades with distance (range 4 m)
    assert after.sd[2, 1] < after.sd[2, 4] < after.sd[2, 11] <= b.sd[2, 11]


def test_successive_readings_teach_each_cell_its_own_drying_rate() -> None:
    """A sandy probe's cell dries 1.6 times as fast as a loam one's; after twelve days
    of morning readings (noise 0.03) and a watering whenever it got dry, the filter's
    drying factors are each cell's own, not the field's."""
    rate = np.ones(FIELD.shape)
    rate[:, :3] = 1.6
    truth = np.full(FIELD.shape, 0.2)
    rng = np.random.default_rng(0)
    b = start_balance(FIELD, SOIL)
    for day in range(12):
        reading = np.full(FIELD.shape, np.nan)
        for cell in ((2, 1), (2, 10)):
            reading[cell] = truth[cell] + rng.normal(0.0, 0.03)
        b = observe(b, FIELD, reading, sample=np.isfinite(reading))
        if day % 4 == 3:
            litres = np.where(truth > 0.4, (truth - 0.1) * 10.0, 0.0)
            truth = truth - litres / 10.0
            b = irrigate(b, FIELD, SOIL, litres, 1.0)
        truth = np.clip(truth + rate * 0.1, 0.0, 1.0)
        b = step_day(b, FIELD, SOIL, et0_mm=1.0)
    assert b.rate[2, 1] == pytest.approx(1.6, abs=0.15)
    assert b.rate[2, 10] == pytest.approx(1.0, abs=0.15)
    assert b.drought[2, 1] == pytest.approx(truth[2, 1], abs=0.08)


def test_soils_and_settings_are_checked() -> None:
    assert SoilWater.from_soil(0.30, 0.15, 0.5).taw_mm == pytest.approx(75.0)  # FAO-56 eq. 82
    with pytest.raises(ParameterError, match="wilting point"):
        SoilWater.from_soil(0.1, 0.2, 0.5)
    with pytest.raises(ParameterError, match="taw_mm"):
        SoilWater(taw_mm=0.0)
    with pytest.raises(ParameterError, match="sensor_sd"):
        BalanceParams(sensor_sd=float("nan"))
    with pytest.raises(ParameterError, match="readings must have"):
        observe(start_balance(FIELD, SOIL), FIELD, np.zeros((2, 2)))
