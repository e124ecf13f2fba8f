"""State tables between cruises, drought interpolation and the maximum-risk rule."""

import math

import numpy as np
import pytest

from planner import (
    BASIS_NAMES,
    ColonyParams,
    FieldState,
    cruise,
    drought_basis,
    drought_grid,
    drought_truth,
    irrigated_mask,
    plan,
    shortest_path,
)
from planner.cruise import PlanParams, after_cruise
from planner.irrigation import REFILL, RETURN, IrrigationParams
from planner.maps import bundled_map, generate
from planner.vehicle import Vehicle
from tests.data import FARM, FARM_START, FARM_TARGET

from .helpers import grid, small_params


def state_with(shape, readings=None, visits=None):  # type: ignore[no-untyped-def]
    s = FieldState.empty(shape)
    measured = s.measured.copy()
    for cell, value in (readings or {}).items():
        measured[cell] = value
    v = s.visits.copy()
    for cell, count in (visits or {}).items():
        v[cell] = count
    return FieldState(v, measured)


def test_w_table_from_visits() -> None:
    f = grid("..#\n...")
    s = state_with(f.shape, visits={(0, 0): 1, (0, 1): 3, (1, 2): 2})
    assert s.explored_w(f).tolist() == [[0.0, -1.0, 0.0], [1.0, 1.0, -1.0]]


def test_drought_own_reading_idw_and_maximum_risk() -> None:
    f = grid("." * 9 + "\n" + "." * 9)
    s = state_with(
        f.shape,
        readings={(0, 0): 0.2, (0, 2): 0.6},
        visits={(0, 1): 1, (1, 1): 1, (1, 8): 1},
    )
    d = drought_grid(f, s, idw_radius=2.0)
    assert d[0, 0] == 0.2 and d[0, 2] == 0.6  # own readings
    # (0,1) is explored, without a reading: both readings at distance 1, equal weights.
    assert d[0, 1] == pytest.approx(0.4)
    # (1,1): readings at distance sqrt(2), both weights 1/2 -> 0.4 again.
    assert d[1, 1] == pytest.approx(0.4)
    # Unexplored cells without a reading are assumed driest (maximum risk).
    assert d[1, 0] == 1.0 and d[0, 5] == 1.0
    # Explored, but no reading within idw_radius: 1.
    assert d[1, 8] == 1.0


def test_drought_basis_tells_readings_from_assumed_values() -> None:
    f = grid("." * 8 + "#\n" + "." * 9)
    s = state_with(
        f.shape, readings={(0, 0): 0.2, (0, 2): 0.6}, visits={(0, 1): 1, (1, 1): 1, (1, 8): 1}
    )
    basis = drought_basis(f, s, idw_radius=2.0)
    names = {cell: BASIS_NAMES[basis[cell]] for cell in [(0, 0), (0, 1), (1, 0), (1, 8), (0, 8)]}
    assert names == {
        (0, 0): "its own reading",
        (0, 1): "readings nearby",
        (1, 0): "assumed driest: never explored",
        (1, 8): "assumed driest: no reading nearby",
        (0, 8): "not drivable",
    }
    # Where the basis says "assumed", the index is the maximum-risk 1.
    d = drought_grid(f, s, idw_radius=2.0)
    assumed = np.isin(basis, [3, 4])
    assert assumed.sum() == 13 and (d[assumed] == 1.0).all()


def test_idw_weights_are_inverse_square() -> None:
    f = grid("....")
    s = state_with(f.shape, readings={(0, 0): 0.0, (0, 3): 1.0}, visits={(0, 1): 1})
    d = drought_grid(f, s, idw_radius=3.0)
    # (0,1): distance 1 to 0.0 (weight 1) and 2 to 1.0 (weight 1/4): 0.25 / 1.25.
    assert d[0, 1] == pytest.approx(0.2)


def test_after_cruise_updates_visits_readings_and_loss() -> None:
    f = grid("cccc\ncccc\n....\ncccc")
    p = PlanParams(risk_decay=0.5, risk_floor=0.3)
    path = np.array([[2, 0], [2, 1], [2, 2], [2, 3]])
    sprayed = irrigated_mask(f.shape, path, 1)
    assert sprayed.sum(axis=1).tolist() == [0, 4, 4, 4]
    readings = np.full(f.shape, np.nan)
    readings[2, :] = 0.7
    s1 = after_cruise(f, FieldState.empty(f.shape), sprayed, readings, p)
    assert s1.visits.sum(axis=1).tolist() == [0, 4, 4, 4]
    assert np.isfinite(s1.measured).sum() == 4 and s1.measured[2, 1] == 0.7
    assert s1.loss_unexplored == 0.5  # row 0 of crop is still unexplored
    s2 = after_cruise(f, s1, sprayed, None, p)
    assert s2.loss_unexplored == 0.3  # floored
    assert s2.visits[1, 0] == 2 and s2.explored_w(f)[1, 0] == -1
    everything = np.ones(f.shape, dtype=bool)
    s3 = after_cruise(f, FieldState.empty(f.shape), everything, None, p)
    assert s3.loss_unexplored == 1.0  # nothing unexplored: the table is left alone


def test_truth_is_drier_far_from_water() -> None:
    f = generate("farm-small", 40, seed=0)
    truth = drought_truth(f, seed=0)
    assert truth.min() >= 0 and truth.max() <= 1
    near = truth[:, 2:6].mean()
    far = truth[:, -8:].mean()
    assert far > near + 0.3
    assert np.array_equal(truth, drought_truth(f, seed=0))


def test_rounds_use_history_and_readings() -> None:
    f = generate("farm-small", 30, seed=1)
    truth = drought_truth(f, seed=1)
    result = plan(f, f.start, f.target, rounds=3, params=small_params(20, 15), seed=2, truth=truth)
    r1, r2, r3 = result.rounds
    assert r1.weights == (0.5, 0.5, 0.0, 0.0) and r2.weights == (0.25, 0.25, 0.1, 0.4)
    assert r1.loss_unexplored == 1.0 and r2.loss_unexplored == 0.5 and r3.loss_unexplored == 0.25
    # Readings were taken at every cell of every path.
    measured = np.isfinite(result.state.measured)
    for r in result.rounds:
        assert measured[r.path[:, 0], r.path[:, 1]].all()
        assert np.allclose(
            result.state.measured[r.path[:, 0], r.path[:, 1]], truth[r.path[:, 0], r.path[:, 1]]
        )
    assert r1.total_coverage <= r2.total_coverage <= r3.total_coverage
    assert r1.coverage == pytest.approx(r1.total_coverage)
    expected_visits = sum(irrigated_mask(f.shape, r.path, 1).astype(int) for r in result.rounds)
    assert np.array_equal(result.state.visits, expected_visits)


def test_classic_ignores_history() -> None:
    f = generate("farm-small", 30, seed=1)
    result = plan(
        f, f.start, f.target, rounds=2, algorithm="classic", params=small_params(10, 5), seed=0
    )
    assert all(r.weights == (1.0, 0.0, 0.0, 0.0) for r in result.rounds)


def test_a_given_history_makes_round_one_explore() -> None:
    f = generate("farm-small", 30, seed=1)
    history = FieldState(np.ones(f.shape, dtype=np.int64), np.full(f.shape, 0.5), 0.5)
    r = plan(f, f.start, f.target, params=small_params(10, 5), seed=0, state=history).rounds[0]
    assert r.weights == (0.25, 0.25, 0.1, 0.4) and r.loss_unexplored == 0.5
    assert math.isclose(r.total_coverage, 1.0)


def test_alternate_rounds_come_back_from_the_target() -> None:
    farm = bundled_map("farm")
    params = PlanParams(colony=ColonyParams(ants=20, iterations=10), continuation="alternate")
    rounds = plan(farm, farm.start, farm.target, rounds=3, params=params, seed=0).rounds
    ends = [(tuple(r.path[0]), tuple(r.path[-1])) for r in rounds]
    there, back = (farm.start, farm.target), (farm.target, farm.start)
    assert ends == [there, back, there]


def test_a_returning_round_drives_back_to_its_start_with_the_pump_off() -> None:
    farm = bundled_map("farm")
    params = PlanParams(colony=ColonyParams(ants=20, iterations=10), continuation="return")
    plain = PlanParams(colony=params.colony)
    back = plan(farm, farm.start, farm.target, params=params, seed=0).rounds[0]
    one_way = plan(farm, farm.start, farm.target, params=plain, seed=0).rounds[0]
    water, way = back.irrigation, one_way.irrigation
    n = len(way.cells)
    np.testing.assert_array_equal(water.cells[:n], way.cells)
    assert tuple(water.cells[-1]) == farm.start
    assert (water.action[n:] == RETURN).all() and water.litres[n:].sum() == 0
    assert water.total_litres == pytest.approx(way.total_litres)
    home, _ = shortest_path(farm, farm.target, farm.start)
    assert water.driven_metres == pytest.approx(way.driven_metres + home * farm.cell_size)


def test_a_returning_round_is_driven_back_by_the_rover_model() -> None:
    farm = bundled_map("farm")
    params = PlanParams(colony=ColonyParams(ants=20, iterations=10), continuation="return")
    r = plan(farm, farm.start, farm.target, params=params, seed=0, vehicle=Vehicle()).rounds[0]
    assert r.route is not None, r.route_error
    end = r.route.track_cells[-1]
    assert np.hypot(*(end - np.array(farm.start))) < 1.0


def test_a_refill_whose_way_back_has_no_room_to_turn_moves_to_another_point(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Round 2 comes back along the pond and its tank runs dry before the end; on some
    # routes the nearest refill point leaves no room to turn back onto the route
    # (TurnError). The planner must then refill elsewhere and still give a route. Which
    # seeds meet a refused point depends on the colony, so the refusals are watched.
    refused: list[tuple[int, int]] = []

    def watched(water, cell):  # type: ignore[no-untyped-def]
        refill = refill_of_turn(water, cell)
        if refill is not None:
            refused.append(refill)
        return refill

    refill_of_turn = cruise._refill_of_turn
    monkeypatch.setattr(cruise, "_refill_of_turn", watched)
    f = grid("\n".join(FARM))
    params = PlanParams(
        colony=ColonyParams(ants=20, iterations=10),
        continuation="alternate",
        irrigation=IrrigationParams(pump_l_per_s=1.5, refill_seconds=1),
    )
    seen = 0
    for seed in range(6):
        refused.clear()
        r = plan(f, FARM_START, FARM_TARGET, rounds=2, params=params, seed=seed, vehicle=Vehicle())
        second = r.rounds[1]
        assert second.route is not None, second.route_error
        refills = {tuple(c) for c in second.irrigation.cells[second.irrigation.action == REFILL]}
        assert refills and not refills & set(refused)
        seen += bool(refused)
    assert seen >= 2  # the case arose: a first refill point was refused and moved
