"""The README's season table: every routine on the bundled farms and two generated ones.

Not a test (it takes minutes): ``.venv/bin/python -m tests.planner.season_table [SEEDS]``
prints one markdown row per map, seed and routine (30 days, 10 probes, a 30 x 30 colony
a cruise), then the sums over the seeds with litres against the farmer's uniform ET
replacement. The generated farms are ``farm-small`` with map seeds 1 and 2; every
season seed draws its own soils and weather, the same for each routine.
"""

from __future__ import annotations

import sys
import time

from planner import ColonyParams, FieldGrid, PlanParams
from planner.maps import bundled_map, generate
from planner.season import SeasonParams, simulate_season

ROUTINES = ("day", "uniform", "none", "classic", "oracle", "full")


def maps() -> dict[str, FieldGrid]:
    return {
        "farm": bundled_map("farm"),
        "farm-large": bundled_map("farm-large"),
        "farm-small#1": generate("farm-small", seed=1),
        "farm-small#2": generate("farm-small", seed=2),
    }


def main(seeds: tuple[int, ...] = (0, 1, 2)) -> None:
    pp = PlanParams(colony=ColonyParams(ants=30, iterations=30))
    params = SeasonParams(days=30, probes=10)
    print("| map | routine | stressed cell-days | share | litres | vs uniform | km | refills |")
    print("|---|---|---|---|---|---|---|---|")
    for name, field in maps().items():
        assert field.start is not None and field.target is not None
        crop_days = int(field.crop.sum()) * params.days * len(seeds)
        sums: dict[str, list[float]] = {}
        for seed in seeds:
            for routine in ROUTINES:
                t0 = time.perf_counter()
                days = simulate_season(
                    field,
                    field.start,
                    field.target,
                    algorithm=routine,  # type: ignore[arg-type]
                    params=params,
                    plan_params=pp,
                    seed=seed,
                )
                row = [
                    sum(d.stressed for d in days),
                    sum(d.litres for d in days),
                    sum(d.metres for d in days) / 1000,
                    sum(d.refills for d in days),
                ]
                print(
                    f"<!-- {name} seed {seed} {routine}: {row} in "
                    f"{time.perf_counter() - t0:.0f} s -->",
                    file=sys.stderr,
                    flush=True,
                )
                total = sums.setdefault(routine, [0.0, 0.0, 0.0, 0.0])
                for k, v in enumerate(row):
                    total[k] += v
        farmer = sums["uniform"][1]
        for routine, (stressed, litres, km, refills) in sums.items():
            print(
                f"| {name} | {routine} | {stressed:,.0f} | {stressed / crop_days:.1%} | "
                f"{litres:,.0f} | {litres / farmer - 1:+.0%} | {km:.1f} | {refills:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main(tuple(int(s) for s in sys.argv[1:]) or (0, 1, 2))
