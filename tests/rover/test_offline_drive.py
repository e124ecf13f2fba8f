"""The simulated rover driving a built mission offline, as the season simulator uses it."""

from __future__ import annotations

import numpy as np
import pytest

from app.rover.builder import MissionSettings, mission_of_route
from app.rover.sim.offline import drive_mission
from app.season import SimulatedRover
from app.services.missions import driven_on_field, metres_driven
from planner import ColonyParams, GeoReference, PlanParams, plan
from planner.maps import bundled_map
from planner.vehicle import Vehicle

FARM = bundled_map("farm")
PARAMS = PlanParams(colony=ColonyParams(ants=20, iterations=20))


@pytest.fixture(scope="module")
def first_round():  # type: ignore[no-untyped-def]
    result = plan(FARM, FARM.start, FARM.target, params=PARAMS, seed=1, vehicle=Vehicle())
    assert result.rounds[0].route is not None
    return result.rounds[0]


def test_the_driven_mission_gives_the_forecast_water_and_ends_at_the_target(first_round) -> None:  # type: ignore[no-untyped-def]
    georef = GeoReference(20.0, 110.0, FARM.cell_size)
    settings = MissionSettings()
    mission = mission_of_route(first_round.route, georef, settings, speed=1.0, pump_l_per_s=0.2)
    assert mission.stops, "the test needs a route with stops"
    track = drive_mission(mission, settings, vehicle=Vehicle())
    driven = driven_on_field(track, FARM, georef, radius=1, pump=0.2)
    forecast = mission.forecast()
    assert track[-1, 0] == pytest.approx(forecast["seconds"], rel=0.1)  # stops stood
    assert driven.delivered.sum() == pytest.approx(forecast["litres"], rel=0.1)
    assert metres_driven(driven.positions) == pytest.approx(forecast["metres"], rel=0.15)
    end = np.array(georef.latlon_to_grid(track[-1:, 1], track[-1:, 2])).ravel() - 0.5
    assert np.hypot(*(end - np.array(FARM.target))) < 1.0
    assert driven.incursion_m < 0.5


def test_a_round_without_a_route_is_not_driven(first_round) -> None:  # type: ignore[no-untyped-def]
    from dataclasses import replace

    rover = SimulatedRover(FARM, PARAMS, Vehicle())
    stranded = rover(replace(first_round, route=None))
    assert stranded.litres_per_cell.sum() == 0 and stranded.metres == 0
    driven = rover(first_round)
    assert driven.litres_per_cell.sum() > 0 and len(driven.cells) > 10
    assert (driven.litres_per_cell[~FARM.crop] == 0).all()  # water goes to crop only
