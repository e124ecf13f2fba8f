"""The colony: choice rule, dead ends, pheromone loop, and the per-ant Python oracle."""

import math

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import (
    ColonyParams,
    FieldState,
    NoPathError,
    ParameterError,
    PlanCancelled,
    PlanParams,
    SearchError,
    _kernels,
    plan,
    shortest_path,
)
from planner.colony import moves_allowed, run_colony
from planner.factors import map_factors, move_weights
from planner.maps import generate
from planner.reference import run_colony_reference
from planner.reference import uniform as reference_uniform

from .helpers import assert_valid_path, grid, random_field, small_params


def first_choices(field, eta, tau, start, q0, ants, seed):  # type: ignore[no-untyped-def]
    """Where ``ants`` single-step ants go first from ``start`` (max_moves=1)."""
    n = field.shape[0] * field.shape[1]
    nb = field.neighbours()
    seeds = np.random.default_rng(seed).integers(0, 2**63, size=ants)
    visited = np.zeros(n, dtype=np.int32)
    path = np.zeros(n + 1, dtype=np.int64)
    weights = np.zeros(8)
    out = []
    for k in range(ants):
        _kernels.walk_ant(nb, eta * tau, start, -1, q0, 1, seeds[k], visited, k + 1, path, weights)
        out.append(int(path[1]))
    return np.array(out)


def test_roulette_follows_tau_times_eta() -> None:
    # From the centre of an open 3x3 all 8 moves are legal; weights w = tau * eta.
    f = grid("...\n...\n...")
    eta = np.zeros((9, 8))
    tau = np.ones((9, 8))
    eta[4] = [1, 2, 3, 4, 0.5, 0.5, 0.5, 0.5]
    tau[4] = [4, 1, 1, 0.5, 2, 2, 2, 2]  # w = 4, 2, 3, 2, 1, 1, 1, 1 (sum 15)
    picks = first_choices(f, eta, tau, 4, 0.0, 30000, seed=3)
    nb = f.neighbours()[4]
    freq = np.array([(picks == nb[d]).mean() for d in range(8)])
    expected = np.array([4, 2, 3, 2, 1, 1, 1, 1]) / 15
    assert np.abs(freq - expected).max() < 0.01


def test_q0_takes_the_best_weight() -> None:
    f = grid("...\n...\n...")
    eta = np.ones((9, 8))
    tau = np.ones((9, 8))
    tau[4, 5] = 3.0  # south-west, to cell 6
    picks = first_choices(f, eta, tau, 4, 1.0, 50, seed=0)
    assert (picks == 6).all()


def test_dead_end_steps_back_and_is_not_reentered() -> None:
    # From S the pheromone lures the ant east into a dead-end pocket; it must back out.
    f = grid(
        """
        #####
        S..##
        .#.##
        ....T
        """
    )
    cols = 5
    nb = f.neighbours()
    eta = np.where(nb >= 0, 1.0, 0.0)
    tau = np.ones_like(eta)
    n = 20
    path = np.zeros(n + 1, dtype=np.int64)
    size = _kernels.walk_ant(
        nb,
        eta * tau,
        1 * cols,
        3 * cols + 4,
        1.0,
        n,
        12345,
        np.zeros(n, dtype=np.int32),
        1,
        path,
        np.zeros(8),
    )
    cells = np.stack(np.divmod(path[:size], cols), axis=1)
    assert_valid_path(f, cells, (1, 0), (3, 4))


def test_lost_ant_when_start_is_sealed() -> None:
    f = grid("S#.\n##.\n..T")
    nb = f.neighbours()
    eta = np.where(nb >= 0, 1.0, 0.0)
    size = _kernels.walk_ant(
        nb,
        eta,
        0,
        8,
        0.2,
        9,
        7,
        np.zeros(9, dtype=np.int32),
        1,
        np.zeros(10, dtype=np.int64),
        np.zeros(8),
    )
    assert size == -1


@pytest.mark.parametrize("cols", [1, 2, 3, 7])
def test_a_deposit_lands_on_the_edges_the_path_took(cols: int) -> None:
    # Every step of a walk over an open grid, in every direction the grid allows.
    f = grid("\n".join(["." * cols] * 5))
    nb = f.neighbours()
    rng = np.random.default_rng(cols)
    path = [2 * cols + cols // 2]
    for _ in range(200):
        options = nb[path[-1]][nb[path[-1]] >= 0]
        path.append(int(rng.choice(options)))
    tau = np.zeros((5 * cols, 8))
    _kernels.deposit(tau, cols, np.array(path), len(path), 1.0)
    expected = np.zeros_like(tau)
    for a, b in zip(path, path[1:], strict=False):
        expected[a, int(np.flatnonzero(nb[a] == b)[0])] += 1.0
    np.testing.assert_array_equal(tau, expected)


def test_each_ants_stream_is_the_same_compiled_and_in_python() -> None:
    # splitmix64's published first outputs for seed 1234567 (Vigna's splitmix64.c).
    state, draws = 1234567, []
    for _ in range(3):
        state, u = reference_uniform(state)
        draws.append(u)
    expected = [6457827717110365317, 3203168211198807973, 9817491932198370423]
    assert draws == [(x >> 11) * 2.0**-53 for x in expected]
    compiled_state = 1234567
    for u in draws:
        compiled_state, v = _kernels.uniform(np.uint64(compiled_state))  # as walk_ant keeps it
        assert v == u
    assert compiled_state == state


def test_the_plan_is_the_same_on_one_thread_or_many() -> None:
    # In this thread, and in parallel lanes on one thread or all of them.
    f = generate("dense-obstacles", 30, seed=2)
    nb_eta = move_weights(
        f,
        map_factors(f),
        f.target,
        weights=(0.25, 0.25, 0.1, 0.4),
        beta=1.0,
        wmap=np.ones(f.shape),
        drought=np.full(f.shape, 0.5),
        loss_unexplored=0.5,
        use_risk=True,
    )
    info = np.where(f.traversable, 0.3, 0.0)
    before = numba.get_num_threads()
    runs = []
    try:
        for parallel, threads in ((False, before), (True, 1), (True, before)):
            numba.set_num_threads(threads)
            r = run_colony(
                f,
                f.start,
                f.target,
                nb_eta,
                info,
                ColonyParams(ants=17, iterations=6),
                np.random.default_rng(5),
                kappa=0.5,
                parallel=parallel,
            )
            runs.append((r.path.tolist(), r.convergence.best_cost.tolist()))
    finally:
        numba.set_num_threads(before)
    assert runs[0] == runs[1] == runs[2]


@pytest.mark.parametrize("lanes", [2, 3, 5])
def test_the_ants_walk_the_same_in_any_number_of_lanes(lanes: int) -> None:
    # Lanes are the threads' share of the ants, each with its own stamps: however many
    # (more than the machine has threads, too), every ant walks the same path.
    f = generate("dense-obstacles", 30, seed=3)
    n = f.shape[0] * f.shape[1]
    nb = f.neighbours()
    eta = np.where(nb >= 0, 1.0, 0.0)
    info = np.where(f.traversable, 0.2, 0.0).ravel()
    seeds = np.random.default_rng(lanes).integers(0, 2**63, size=11)
    s, t = f.start[0] * f.shape[1] + f.start[1], f.target[0] * f.shape[1] + f.target[1]

    def walk(k: int):  # type: ignore[no-untyped-def]
        paths = np.zeros((11, n + 1), dtype=np.int64)
        sizes, lengths, gains = np.zeros(11, dtype=np.int64), np.zeros(11), np.zeros(11)
        visited, covered = np.zeros((k, n), dtype=np.int32), np.zeros((k, n), dtype=np.int32)
        with _kernels.LAUNCH:
            _kernels.walk_colony(
                nb,
                eta,
                s,
                t,
                0.2,
                n,
                seeds,
                visited,
                covered,
                1,
                paths,
                sizes,
                lengths,
                gains,
                *f.shape,
                1,
                info,
            )
        return [paths[a, : sizes[a]].tolist() for a in range(11)], gains.tolist()

    one = walk(1)
    assert any(len(p) > 1 for p in one[0]) and walk(lanes) == one


@pytest.mark.parametrize(
    ("family", "size", "seed"),
    [
        ("dense-obstacles", 20, 1),
        ("square-spiral", 20, 0),
        ("tunnel-dogleg", 20, 2),
        ("farm-small", 20, 3),
    ],
)
def test_compiled_colony_matches_the_plain_python_oracle(family: str, size: int, seed: int) -> None:
    f = generate(family, size, seed=seed)
    ones = np.ones(f.shape)
    rng_w = np.random.default_rng(seed)
    wmap = np.where(f.traversable, rng_w.choice([-1.0, 0.0, 1.0], size=f.shape), 0.0)
    drought = rng_w.random(f.shape)
    eta = move_weights(
        f,
        map_factors(f),
        f.target,
        weights=(0.25, 0.25, 0.1, 0.4),
        beta=1.0,
        wmap=wmap,
        drought=drought,
        loss_unexplored=0.5,
        use_risk=True,
    )
    info = np.where(f.crop, 0.1 * drought + 0.4 * np.maximum(wmap, 0), 0.0) + 0 * ones
    params = ColonyParams(ants=15, iterations=8, patience=0)  # the oracle runs all K
    fast = run_colony(
        f, f.start, f.target, eta, info, params, np.random.default_rng(seed), kappa=0.5
    )
    best, length, record = run_colony_reference(
        f,
        f.start,
        f.target,
        eta.tolist(),
        info,
        ants=15,
        iterations=8,
        rng=np.random.default_rng(seed),
        kappa=0.5,
    )
    cols = f.shape[1]
    assert (fast.path[:, 0] * cols + fast.path[:, 1]).tolist() == best
    assert fast.length == length
    assert fast.convergence.best_cost.tolist() == [r[0] for r in record]
    assert fast.convergence.arrived.tolist() == [r[2] for r in record]


def test_same_seed_same_plan_other_seed_other_walks() -> None:
    f = generate("dense-obstacles", 30, seed=4)
    p = small_params(20, 15)
    a = plan(f, f.start, f.target, rounds=2, params=p, seed=11)
    b = plan(f, f.start, f.target, rounds=2, params=p, seed=11)
    c = plan(f, f.start, f.target, rounds=2, params=p, seed=12)
    for ra, rb in zip(a.rounds, b.rounds, strict=True):
        assert ra.path.tolist() == rb.path.tolist()
        assert ra.convergence.mean_length.tolist() == rb.convergence.mean_length.tolist()
    assert (
        a.rounds[0].convergence.mean_length.tolist() != c.rounds[0].convergence.mean_length.tolist()
    )


def test_convergence_record_and_iterations_to_converge() -> None:
    f = generate("square-spiral", 30, seed=0)
    every = PlanParams(colony=ColonyParams(ants=30, iterations=25, patience=0))
    r = plan(f, f.start, f.target, params=every, seed=0).rounds[0]
    c = r.convergence
    assert len(c.best_cost) == 25 and (np.diff(c.best_cost) <= 0).all()
    assert ((c.arrived >= 0) & (c.arrived <= 30)).all()
    k = r.iterations_to_converge
    assert c.best_cost[k - 1] <= c.best_cost[-1] * 1.01
    assert k == 1 or c.best_cost[k - 2] > c.best_cost[-1] * 1.01
    assert r.length == pytest.approx(c.best_length[-1])


def test_local_search_reaches_the_optimum_on_a_corridor_map() -> None:
    f = generate("corridor-waves", 40, seed=0)
    r = plan(f, f.start, f.target, params=small_params(40, 30), seed=0).rounds[0]
    assert r.ratio < 1.02


def test_callback_sees_progress_and_can_cancel() -> None:
    f = generate("dense-obstacles", 20, seed=0)
    seen: list[tuple[int, int]] = []

    def progress(done: int, total: int, best: float) -> bool:
        seen.append((done, total))
        return done < 7

    with pytest.raises(PlanCancelled, match="after iteration 7 of 10"):
        plan(f, f.start, f.target, rounds=2, params=small_params(5, 5), seed=0, callback=progress)
    assert seen == [(k, 10) for k in range(1, 8)]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rows=st.integers(4, 14),
    cols=st.integers(4, 14),
    density=st.floats(0.0, 0.45),
    seed=st.integers(0, 10_000),
    algorithm=st.sampled_from(["bayes", "classic"]),
)
def test_paths_are_legal_on_random_grids(
    rows: int, cols: int, density: float, seed: int, algorithm: str
) -> None:
    f = random_field(rows, cols, density, seed)
    free = np.argwhere(f.traversable)
    if len(free) < 2:
        return
    rng = np.random.default_rng(seed)
    a, b = rng.choice(len(free), size=2, replace=False)
    start, target = tuple(map(int, free[a])), tuple(map(int, free[b]))
    try:
        optimal, _ = shortest_path(f, start, target)
    except NoPathError as exc:
        assert str(start) in str(exc) and str(target) in str(exc)
        with pytest.raises(NoPathError):
            plan(f, start, target, params=small_params(), seed=seed)
        return
    result = plan(
        f, start, target, rounds=2, algorithm=algorithm, params=small_params(8, 6), seed=seed
    )  # type: ignore[arg-type]
    for r in result.rounds:
        assert_valid_path(f, r.path, start, target)
        assert r.length >= optimal - 1e-9
        assert r.optimal_length == pytest.approx(optimal)


def test_unreachable_target_fails_before_any_iteration() -> None:
    f = grid("S.#..\n..#..\n..#.T")
    calls: list[int] = []
    with pytest.raises(NoPathError, match=r"target \(2, 4\) cannot be reached from start \(0, 0\)"):
        plan(
            f, f.start, f.target, params=small_params(10, 1000), callback=lambda *a: calls.append(1)
        )
    assert calls == []


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"ants": 0}, "ants must be in"),
        ({"rho": 0.0}, "rho must be in"),
        ({"rho": 2.0}, "rho must be in"),
        ({"q0": -0.1}, "q0 must be in"),
        ({"iterations": 2.5}, "iterations must be a whole number"),
        ({"tau_min": 5.0, "tau_max": 1.0}, "tau_min 5.0 must not exceed tau_max 1.0"),
    ],
)
def test_colony_parameters_are_validated(change: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        ColonyParams(**change)


def test_plan_argument_errors() -> None:
    f = grid("S..\n...\n..T")
    with pytest.raises(ParameterError, match="rounds must be a whole number from 1 to 100"):
        plan(f, f.start, f.target, rounds=0)
    with pytest.raises(ParameterError, match="algorithm must be 'bayes' or 'classic'"):
        plan(f, f.start, f.target, algorithm="greedy")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="field state must have the field's shape"):
        plan(f, f.start, f.target, state=FieldState.empty((2, 2)))


def test_an_ant_may_make_four_times_the_moves_of_the_longest_useful_path() -> None:
    f = generate("dense-obstacles", 50, seed=0)
    # kappa 0.5: no path beyond 2x the optimum can be best; four times that many moves.
    assert moves_allowed(f, 76.4, 0.5) == math.ceil(4 * 76.4 * 2) + 8
    assert moves_allowed(f, 76.4, 0.0) == math.ceil(4 * 76.4) + 8
    assert moves_allowed(f, 76.4, 1.0) == 50 * 50  # any length may pay: the grid's bound
    assert moves_allowed(f, 1000.0, 0.5) == 50 * 50


def test_the_move_bound_makes_a_straying_ant_lost() -> None:
    # A corridor of 9 cells: the ant needs 8 moves; with 7 allowed, every ant is lost.
    f = grid(".........")
    eta = np.ones((9, 8))
    eta[f.neighbours() < 0] = 0.0

    def colony(allowed: int):  # type: ignore[no-untyped-def]
        params = ColonyParams(ants=10, iterations=1)
        rng = np.random.default_rng(0)
        return run_colony(f, (0, 0), (0, 8), eta, np.zeros(f.shape), params, rng, max_moves=allowed)

    assert colony(8).convergence.arrived[0] == 10
    with pytest.raises(SearchError, match="no ant reached"):
        colony(7)


def test_a_round_ends_once_its_best_route_stagnates() -> None:
    # A field with a history: the ants gather information, so the best cost can go below
    # the shortest route's length and only stagnation ends the round early.
    f = generate("farm-small", 30, seed=1)
    history = FieldState(np.ones(f.shape, dtype=np.int64), np.full(f.shape, 0.5), 0.5)
    seen: list[tuple[int, int]] = []

    def progress(done: int, total: int, best: float) -> None:
        seen.append((done, total))

    def colony(patience: int) -> PlanParams:
        return PlanParams(colony=ColonyParams(ants=20, iterations=100, patience=patience))

    stopped = plan(f, *f.ends(), params=colony(5), seed=0, state=history, callback=progress).rounds[
        0
    ]
    full = plan(f, *f.ends(), params=colony(0), seed=0, state=history).rounds[0]
    ran = len(stopped.convergence.best_cost)
    best = stopped.convergence.best_cost
    assert ran < 100 and len(full.convergence.best_cost) == 100
    # It stopped exactly `patience` iterations after the last improvement ...
    last_better = int(np.flatnonzero(np.diff(best) < 0).max(initial=-1)) + 1
    assert ran == last_better + 1 + 5
    # ... walked the same ants as the full run until then, and says the round is done.
    np.testing.assert_array_equal(best, full.convergence.best_cost[:ran])
    assert seen[-1] == (100, 100) and seen[-2] == (ran - 1, 100)


def test_a_round_with_nothing_to_gather_ends_at_the_shortest_route() -> None:
    # Round 1 weighs distance and obstacles only: its cost is the length, and once the
    # best is the optimum no ant can beat it; the round ends there, with the same route
    # the full run ends with.
    f = generate("dense-obstacles", 30, seed=0)

    def colony(patience: int) -> PlanParams:
        return PlanParams(colony=ColonyParams(ants=20, iterations=100, patience=patience))

    stopped = plan(f, *f.ends(), params=colony(30), seed=0).rounds[0]
    full = plan(f, *f.ends(), params=colony(0), seed=0).rounds[0]
    lengths = full.convergence.best_length
    first_optimal = int(np.argmax(lengths <= full.optimal_length * (1 + 1e-9)))
    assert lengths[first_optimal] == pytest.approx(full.optimal_length)
    assert len(stopped.convergence.best_cost) == first_optimal + 1 < 100
    assert stopped.path.tolist() == full.path.tolist()
