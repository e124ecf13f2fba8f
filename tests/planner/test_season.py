"""The season simulator: one world and weather for every routine, baselines a farmer knows."""

import numpy as np
import pytest

from planner import ColonyParams, ParameterError, PlanParams
from planner.balance import SoilWater
from planner.maps import bundled_map
from planner.season import DrivenCruise, SeasonParams, simulate_season
from planner.truth import TruthParams, soil_truth, weather

FARM = bundled_map("farm")
QUICK = PlanParams(colony=ColonyParams(ants=10, iterations=5))
CROP = int(FARM.crop.sum())


def season(algorithm: str, days: int = 8, seed: int = 3, **params: object) -> list:  # type: ignore[type-arg]
    return simulate_season(
        FARM,
        FARM.start,
        FARM.target,
        algorithm=algorithm,  # type: ignore[arg-type]
        params=SeasonParams(days=days, **params),  # type: ignore[arg-type]
        plan_params=QUICK,
        seed=seed,
    )


def test_every_routine_gets_the_same_weather_and_a_seed_repeats_a_season() -> None:
    rainy = {"truth": TruthParams(rain_chance=0.4)}
    runs = {a: season(a, **rainy) for a in ("day", "bayes", "uniform", "none", "oracle")}
    rain = {a: [d.rain for d in days] for a, days in runs.items()}
    assert len({tuple(r) for r in rain.values()}) == 1 and any(rain["none"])
    assert season("day", **rainy) == runs["day"]


def test_without_water_the_crop_dries_into_stress_sand_first_the_pond_edge_last() -> None:
    dry = {"truth": TruthParams(rain_chance=0.0)}
    days = season("none", days=6, **dry)
    stressed = [d.stressed for d in days]
    assert all(d.litres == 0 and d.metres == 0 for d in days)
    assert stressed == sorted(stressed) and 0 < stressed[-1] < CROP
    world = soil_truth(FARM, SoilWater(), 3)
    assert world.rate[world.sandy].mean() > 1.3 * world.rate[FARM.crop & ~world.sandy].mean()


def test_the_farmers_schedule_replaces_yesterdays_crop_et_less_rain_on_every_crop_cell() -> None:
    days = season("uniform", days=6, truth=TruthParams(rain_chance=0.5))
    sky = weather(6, 3, TruthParams(rain_chance=0.5))
    soil = SoilWater()
    for k, d in enumerate(days[1:], start=1):
        depth = max(soil.kc * sky.et0_mm[k - 1] - sky.rain_mm[k - 1], 0.0)
        assert d.litres == pytest.approx(depth * CROP * FARM.cell_size**2)
        assert d.coverage == (1.0 if depth > 0 else 0.0)
    full = season("full", days=6)
    assert all(d.stressed == 0 for d in full)
    assert sum(d.litres for d in full) > 10 * sum(d.litres for d in days)


def test_the_oracle_keeps_every_crop_cell_out_of_stress_with_less_water_than_the_farmer() -> None:
    oracle, uniform = season("oracle", days=15), season("uniform", days=15)
    assert sum(d.stressed for d in oracle) == 0
    assert sum(d.litres for d in oracle) < sum(d.litres for d in uniform)


def test_the_irrigation_day_stresses_far_less_than_none_with_less_water_than_the_farmer() -> None:
    """Twelve days on the farm with ten probes: the day's routine, on a balance that
    counts its own water, against no water and the farmer's ET replacement."""
    day = season("day", days=12, probes=10)
    none, uniform = season("none", days=12), season("uniform", days=12)
    stressed = {name: sum(d.stressed for d in run) for name, run in
                (("day", day), ("none", none), ("uniform", uniform))}
    assert stressed["day"] < 0.5 * stressed["none"]
    assert sum(d.litres for d in day) < sum(d.litres for d in uniform)
    # Most of its water stays in the root zone.
    assert sum(d.drained for d in day) < 0.2 * sum(d.litres for d in day)


def test_the_irrigation_day_learns_that_sand_dries_faster_and_gives_it_more() -> None:
    """One drying rate for the whole field watered sand no more than loam; the balance
    learns each cell's rate from the probes and the rover's readings."""
    given = np.zeros(FARM.shape)

    def as_planned(r):  # type: ignore[no-untyped-def]
        given[...] += r.irrigation.cell_litres
        ir = r.irrigation
        return DrivenCruise(ir.cell_litres, r.path, ir.driven_metres, ir.refills)

    simulate_season(
        FARM, FARM.start, FARM.target, algorithm="day", plan_params=QUICK, seed=3,
        params=SeasonParams(days=12, probes=10), drive=as_planned,
    )
    world = soil_truth(FARM, SoilWater(), 3)
    sand, loam = FARM.crop & world.sandy, FARM.crop & ~world.sandy
    assert given[sand].mean() > 1.4 * given[loam].mean()


def test_a_drive_decides_the_water_and_the_readings() -> None:
    """With ``drive``, a colony day waters what the rover did: a rover that gives no
    water leaves the crop as dry as no irrigation, on the same weather."""
    driven: list[int] = []

    def dry_rover(result):  # type: ignore[no-untyped-def]
        driven.append(result.round)
        return DrivenCruise(np.zeros(FARM.shape), result.path, 12.5, 0)

    none = season("none", days=4)
    stalled = simulate_season(
        FARM,
        FARM.start,
        FARM.target,
        algorithm="bayes",
        params=SeasonParams(days=4),
        plan_params=QUICK,
        seed=3,
        drive=dry_rover,
    )
    assert len(driven) == 4
    assert [d.stressed for d in stalled] == [d.stressed for d in none]
    assert all(d.litres == 0 and d.metres == 12.5 and d.coverage == 0 for d in stalled)
    assert sum(d.litres for d in season("bayes", days=4)) > 0  # planned, it waters


def test_fixed_probes_are_read_every_morning_and_change_the_doses() -> None:
    with pytest.raises(ParameterError, match="probes"):
        SeasonParams(probes=-1)
    plain, probed = season("day", days=4), season("day", days=4, probes=40)
    assert plain == season("day", days=4, probes=0)
    assert [d.litres for d in probed] != [d.litres for d in plain]
    assert [d.rain for d in probed] == [d.rain for d in plain]  # the same weather


def test_bad_seasons_are_refused() -> None:
    with pytest.raises(ParameterError, match="days must be"):
        SeasonParams(days=0)
    with pytest.raises(ParameterError, match="rain_mm must be"):
        TruthParams(rain_mm=(0.5, 0.1))
    with pytest.raises(ParameterError, match="algorithm must be"):
        simulate_season(FARM, FARM.start, FARM.target, algorithm="dance")  # type: ignore[arg-type]
