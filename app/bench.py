"""``fieldant bench``: the planner's quality and speed on every benchmark map.

Four tables: round 1 against the Dijkstra optimum (Bayesian and classic colonies, several
seeds), multi-round farm cruises (coverage and water, Bayesian against classic), the
speed of the compiled colony against the plain per-ant Python oracle kept in
`planner.reference`, measured in the same run, and maps at farm scale (up to 400x400).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

from planner import ColonyParams, PlanParams, drought_truth, load_kernels, plan

# The engine's parts, timed on their own: implementation, imported from their modules.
from planner.colony import run_colony
from planner.factors import map_factors, move_weights
from planner.maps import BENCHMARK_MAPS, FARM_MAPS, generate
from planner.reference import run_colony_reference

FARM_ROUNDS = 5


def _say(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def warm_up() -> float:
    """Seconds to load (or compile) the numba kernels: reported apart from the timings."""
    began = time.perf_counter()
    f = generate("dense-obstacles", 20, seed=0)
    load_kernels()
    # Seeded: two ants of one iteration sometimes all got lost (SearchError).
    plan(f, *f.ends(), params=PlanParams(colony=ColonyParams(ants=10, iterations=2)), seed=0)
    return time.perf_counter() - began


def round_one_table(seeds: int) -> tuple[list[str], bool]:
    lines = [
        "| map | size | optimal | bayes best | bayes mean | classic best | classic mean "
        "| s/round (bayes) | iterations to converge |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ok = True
    for family in BENCHMARK_MAPS:
        f = generate(family, seed=0)
        ratios: dict[str, list[float]] = {"bayes": [], "classic": []}
        seconds: list[float] = []
        converge: list[int] = []
        optimal = 0.0
        for algorithm in ("bayes", "classic"):
            for seed in range(seeds):
                r = plan(f, *f.ends(), algorithm=algorithm, seed=seed).rounds[0]
                ratios[algorithm].append(r.ratio)
                optimal = r.optimal_length
                if algorithm == "bayes":
                    seconds.append(r.seconds)
                    converge.append(r.iterations_to_converge)
        b, c = ratios["bayes"], ratios["classic"]
        ok &= min(b) <= 1.05 and statistics.mean(b) <= 1.10
        lines.append(
            f"| {family} | {f.shape[0]}x{f.shape[1]} | {optimal:.1f} | {min(b):.3f} | "
            f"{statistics.mean(b):.3f} | {min(c):.3f} | {statistics.mean(c):.3f} | "
            f"{statistics.mean(seconds):.2f} | {statistics.mean(converge):.0f} |"
        )
        _say(lines[-1])
    return lines, ok


def farm_table(seeds: int) -> tuple[list[str], bool]:
    lines = [
        "| farm | algorithm | "
        + " | ".join(f"round {k}" for k in range(1, FARM_ROUNDS + 1))
        + " | water saved |",
        "|---|---|" + "---|" * FARM_ROUNDS + "---|",
    ]
    ok = True
    for family in FARM_MAPS:
        f = generate(family, seed=0)
        truth = drought_truth(f, seed=0)
        cover: dict[str, np.ndarray] = {}
        length: dict[str, np.ndarray] = {}
        saved: dict[str, float] = {}
        for algorithm in ("bayes", "classic"):
            runs = [
                plan(
                    f,
                    *f.ends(),
                    rounds=FARM_ROUNDS,
                    algorithm=algorithm,
                    seed=seed,
                    truth=truth,
                ).rounds
                for seed in range(seeds)
            ]
            cover[algorithm] = np.array([[r.total_coverage for r in rs] for rs in runs]).mean(
                axis=0
            )
            length[algorithm] = np.array([[r.length for r in rs] for rs in runs]).mean(axis=0)
            saved[algorithm] = float(np.mean([r.irrigation.water_saved for rs in runs for r in rs]))
            cells = " | ".join(
                f"{c:.1%} / {x:.0f}"
                for c, x in zip(cover[algorithm], length[algorithm], strict=True)
            )
            lines.append(
                f"| {family} {f.shape[0]}x{f.shape[1]} | {algorithm} | {cells} "
                f"| {saved[algorithm]:.1%} |"
            )
            _say(lines[-1])
        gain = cover["bayes"][3] / cover["classic"][3]
        longer = (length["bayes"][1:4] / length["classic"][1:4]).max()
        grows = bool((np.diff(cover["bayes"]) > 0).all())
        ok &= gain >= 1.5 and longer <= 1.3 and grows
        lines.append(
            f"| | bayes / classic | coverage after 4 rounds x{gain:.2f}; rounds 2-4 length at most "
            f"x{longer:.2f}; coverage grows every round: {'yes' if grows else 'no'} |"
            + " |"
            * (FARM_ROUNDS - 1)
        )
    return lines, ok


#: Farm-scale maps: (family, size, seconds-a-round target or None). Every map of 400x400
#: must plan a round in 2 s, mazes and spirals too (issue 13; their routes are 10-17x
#: longer than a random field's: 6,740 cells for the 401 maze, 9,962 for the 400 spiral).
SCALE_MAPS = (
    ("dense-obstacles", 400, 2.0),
    ("complex-mixed", 400, 2.0),
    ("farm-large", 400, 2.0),
    ("square-spiral", 120, None),
    ("square-spiral", 400, 2.0),
    ("double-maze", 201, None),
    ("double-maze", 401, 2.0),
)


def scale_table(seeds: int) -> tuple[list[str], bool]:
    """Round 1 (held to its targets) and, for what an operator waits for later, round 2
    of the same plan: with a history its ants gather information and roam more, and only
    stagnation ends it (docs/specification.md section 5); no target."""
    lines = [
        "| map | size | shortest route (cells) | ratio (worst) | set-up s | s/round (max) "
        "| iterations run | target | round 2: s (max), iterations |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ok = True
    for family, size, limit in SCALE_MAPS:
        f = generate(family, size, seed=0)
        ratios, setup, seconds, ran, later, later_ran = [], [], [], [], [], []
        for seed in range(seeds):
            g = generate(family, size, seed=0)  # a fresh field: nothing cached between seeds
            began = time.perf_counter()
            r, r2 = plan(g, *g.ends(), seed=seed, rounds=2).rounds
            ratios.append(r.ratio)
            seconds.append(r.seconds)
            setup.append(time.perf_counter() - began - r.seconds - r2.seconds)
            ran.append(len(r.convergence.best_cost))
            later.append(r2.seconds)
            later_ran.append(len(r2.convergence.best_cost))
        ok &= max(ratios) <= 1.01 and (limit is None or max(seconds) <= limit)
        target = "ratio <= 1.01" + ("" if limit is None else f", <= {limit:g} s")
        lines.append(
            f"| {family} | {f.shape[0]}x{f.shape[1]} | {r.optimal_length:.0f} | {max(ratios):.3f} "
            f"| {statistics.mean(setup):.2f} | {statistics.mean(seconds):.2f} ({max(seconds):.2f}) "
            f"| {statistics.mean(ran):.0f} | {target} "
            f"| {statistics.mean(later):.2f} ({max(later):.2f}), {statistics.mean(later_ran):.0f} |"
        )
        _say(lines[-1])
    return lines, ok


def speed_table() -> tuple[list[str], bool]:
    lines = ["| map | M x K | seconds/round | target |", "|---|---|---|---|"]
    ok = True
    for family, size, limit in (("dense-obstacles", 50, 1.0), ("complex-mixed", 100, 5.0)):
        f = generate(family, size, seed=0)
        times = [plan(f, *f.ends(), seed=s).rounds[0].seconds for s in range(3)]
        ok &= max(times) <= limit
        lines.append(
            f"| {family} {size}x{size} | 100 x 100 | {statistics.mean(times):.2f} "
            f"(max {max(times):.2f}) | <= {limit:g} |"
        )
        _say(lines[-1])
    f = generate("dense-obstacles", 30, seed=0)
    ones = np.ones(f.shape)
    eta = move_weights(
        f,
        map_factors(f),
        f.ends()[1],
        weights=(0.5, 0.5, 0, 0),
        beta=1.0,
        wmap=ones,
        drought=ones,
        loss_unexplored=1.0,
        use_risk=False,
    )
    info = np.zeros(f.shape)
    params = ColonyParams(ants=100, iterations=100, patience=0)  # the oracle runs them all
    began = time.perf_counter()
    run_colony_reference(
        f, *f.ends(), eta.tolist(), info, ants=100, iterations=100, rng=np.random.default_rng(0)
    )
    slow = time.perf_counter() - began
    fast_runs = []
    for _ in range(5):
        began = time.perf_counter()
        run_colony(f, *f.ends(), eta, info, params, np.random.default_rng(0))
        fast_runs.append(time.perf_counter() - began)
    fast = min(fast_runs)
    ok &= slow / fast >= 30
    lines.append(
        f"| oracle vs planner, dense-obstacles 30x30 | 100 x 100 | Python {slow:.3f}, compiled "
        f"{fast:.4f}: x{slow / fast:.0f} faster | >= x30 |"
    )
    return lines, ok


def run_bench(
    *, quick: bool = False, seeds: int | None = None, markdown: Path | None = None
) -> int:
    n = seeds or (2 if quick else 5)
    compile_s = warm_up()
    out = [
        f"Kernels loaded/compiled in {compile_s:.2f} s (not included below). Seeds per map: {n}.",
        "",
    ]
    out += ["Round 1 against the Dijkstra optimum (ratio = length / optimal; M = K = 100):", ""]
    table, ok_quality = round_one_table(n)
    out += table + [
        "",
        f"Farm cruises, {FARM_ROUNDS} rounds, same start and target "
        "(cumulative crop coverage / path length in cells, mean over seeds):",
        "",
    ]
    table, ok_farm = farm_table(n)
    out += table + ["", "Speed:", ""]
    table, ok_speed = speed_table()
    out += table + [
        "",
        "Farm scale, M = K = 100, round 1 and round 2 of one plan (set-up: the reachability "
        "check, the optimum and the map factors, once a plan, and each round's water):",
        "",
    ]
    table, ok_scale = scale_table(1 if quick else 3)
    out += table + [""]
    out.append(
        "Targets: round 1 {}; farm coverage {}; speed {}; farm scale {}.".format(
            *("met" if ok else "MISSED" for ok in (ok_quality, ok_farm, ok_speed, ok_scale))
        )
    )
    text = "\n".join(out)
    print(text)
    if markdown is not None:
        markdown.write_text(text + "\n")
    return 0
