"""The season simulator: same weather for every algorithm, water that wets, drying that stresses."""

import numpy as np
import pytest

from planner import ColonyParams, ParameterError, PlanParams
from planner.maps import bundled_map
from planner.season import SeasonParams, simulate_season

FARM = bundled_map("farm")
QUICK = PlanParams(colony=ColonyParams(ants=10, iterations=5))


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


def test_every_algorithm_gets_the_same_weather_and_a_seed_repeats_a_season() -> None:
    runs = {a: season(a, rain_chance=0.4) for a in ("bayes", "classic", "uniform", "none")}
    rain = {a: [d.rain for d in days] for a, days in runs.items()}
    assert len({tuple(r) for r in rain.values()}) == 1 and any(rain["none"])
    assert season("bayes", rain_chance=0.4) == runs["bayes"]


def test_without_water_or_rain_the_crop_dries_into_stress() -> None:
    days = season("none", days=12, rain_chance=0.0)
    stressed = [d.stressed for d in days]
    assert all(d.litres == 0 and d.metres == 0 for d in days)
    assert stressed == sorted(stressed) and stressed[-1] > stressed[0]
    # Near water the crop dries at half the rate: it is the last to be stressed.
    assert stressed[0] < stressed[-1] < int(FARM.crop.sum())


def test_uniform_irrigation_keeps_every_crop_cell_out_of_stress_at_a_full_dose() -> None:
    days = season("uniform", rain_chance=0.0)
    crop = int(FARM.crop.sum())
    assert all(d.stressed == 0 and d.coverage == 1.0 for d in days)
    assert all(d.litres == pytest.approx(crop * FARM.cell_size**2) for d in days)


def test_a_colony_waters_along_its_route_and_stresses_fewer_cells_than_none() -> None:
    for algorithm in ("bayes", "classic"):
        days = season(algorithm, days=10, rain_chance=0.0)
        dry = season("none", days=10, rain_chance=0.0)
        assert all(0 < d.coverage < 0.5 and d.litres > 0 and d.metres > 0 for d in days)
        assert sum(d.stressed for d in days) < sum(d.stressed for d in dry)


def test_the_bayesian_colony_explores_where_the_classic_one_repeats() -> None:
    bayes = season("bayes", days=6, rain_chance=0.0)
    classic = season("classic", days=6, rain_chance=0.0)
    # The classic colony drives the same shortest route every day: its stressed cells
    # are those off it; the Bayesian one spreads its water over more of the crop.
    assert sum(d.stressed for d in bayes[-3:]) < sum(d.stressed for d in classic[-3:])


def test_bad_seasons_are_refused() -> None:
    with pytest.raises(ParameterError, match="days must be"):
        SeasonParams(days=0)
    with pytest.raises(ParameterError, match="rain must be"):
        SeasonParams(rain=(0.5, 0.1))
    with pytest.raises(ParameterError, match="algorithm must be"):
        simulate_season(FARM, FARM.start, FARM.target, algorithm="dance")  # type: ignore[arg-type]
    assert np.isfinite(SeasonParams().et_per_day)


def test_a_drive_decides_the_water_and_the_readings() -> None:
    """With ``drive``, a colony day waters what the rover did: a rover that gives no
    water leaves the crop as dry as no irrigation, on the same weather; its sensor's
    cells are what the next day's plan knows."""
    from planner.season import DrivenCruise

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
    """Probes on crop cells give the colony readings the rover's route never makes; with
    none, a season is as before (same noise, same days)."""
    with pytest.raises(ParameterError, match="probes"):
        SeasonParams(probes=-1)
    plain, probed = season("bayes", days=4), season("bayes", days=4, probes=40)
    assert plain == season("bayes", days=4, probes=0)
    assert [d.litres for d in probed] != [d.litres for d in plain]
    assert [d.rain for d in probed] == [d.rain for d in plain]  # the same weather
