"""``fieldant simulate``: a season on one field, FieldAnt's irrigation day against the
farmer's schedule and the other baselines.

Runs `planner.season.simulate_season` for each routine on the same soils and weather
(one seed), the colonies' cruises planned only or driven by the simulated rover
(`SimulatedRover`), prints a table of totals (or one JSON object) and, with ``--plots DIR``,
writes PNG plots of the daily series (matplotlib, no display needed).
"""

from __future__ import annotations

import json
import textwrap
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Literal

import numpy as np

from planner import ColonyParams, FieldGrid, GeoReference, PlanParams, RoundResult
from planner.season import (
    DrivenCruise,
    SeasonAlgorithm,
    SeasonDay,
    SeasonParams,
    simulate_season,
)
from planner.vehicle import Vehicle

#: what ``fieldant simulate`` runs unless told: FieldAnt's routine and every baseline
ALGORITHMS: tuple[SeasonAlgorithm, ...] = ("day", "uniform", "full", "none", "classic", "oracle")


def totals(days: list[SeasonDay]) -> dict[str, float]:
    return {
        "stressed_cell_days": sum(d.stressed for d in days),
        "litres": round(sum(d.litres for d in days), 3),
        "drained_litres": round(sum(d.drained for d in days), 3),
        "km": round(sum(d.metres for d in days) / 1000, 4),
        "refills": sum(d.refills for d in days),
        "mean_coverage": round(sum(d.coverage for d in days) / len(days), 4),
    }


class SimulatedRover:
    """A colony day's round driven by the simulated rover (`app.rover.sim.offline`): the
    route for the vehicle (`planner.route`) becomes the mission FieldAnt would upload,
    the rover drives it as ``fieldant sim-rover`` would, and its track gives the water
    per cell, the cells its sensor read and the metres, as a recorded cruise does
    (`app.services.missions.driven_on_field`). A round whose route could not be built is
    not driven: no water that day."""

    def __init__(self, field: FieldGrid, plan_params: PlanParams, vehicle: Vehicle) -> None:
        self.field, self.params, self.vehicle = field, plan_params, vehicle
        self.georef = GeoReference(20.0586, 110.3238, field.cell_size)  # any place will do

    def __call__(self, result: RoundResult) -> DrivenCruise:
        from app.rover.builder import MissionSettings, mission_of_route
        from app.rover.sim.offline import drive_mission
        from app.services.missions import driven_on_field, metres_driven

        if result.route is None:
            return DrivenCruise(np.zeros(self.field.shape), result.path[:1], 0.0, 0)
        pump = self.params.irrigation.pump_l_per_s
        settings = MissionSettings()
        mission = mission_of_route(
            result.route, self.georef, settings, speed=self.vehicle.speed, pump_l_per_s=pump
        )
        track = drive_mission(mission, settings, vehicle=self.vehicle)
        driven = driven_on_field(
            track, self.field, self.georef, radius=self.params.spray_radius, pump=pump
        )
        cells = np.array(driven.path, dtype=np.int64).reshape(-1, 2)
        refills = sum(stop.refill for stop in mission.stops)  # one stop per refill trip
        return DrivenCruise(driven.per_cell, cells, metres_driven(driven.positions), refills)


def run_season(
    field: FieldGrid,
    start: tuple[int, int],
    target: tuple[int, int],
    *,
    algorithms: tuple[SeasonAlgorithm, ...],
    days: int,
    seed: int,
    colony: ColonyParams,
    rover: Literal["none", "sim"] = "none",
    probes: int = 10,
    callback: Callable[[str, SeasonDay], bool | None] | None = None,
) -> dict[str, list[SeasonDay]]:
    """Each algorithm's season on the same truth and weather; with ``rover="sim"`` the
    colonies' cruises are driven by `SimulatedRover`; ``probes`` fixed probes on crop
    cells are read every morning. ``callback(algorithm, day)``
    after each day; False cancels (`planner.PlanCancelled`)."""
    params = SeasonParams(days=days, probes=probes)
    plan_params = PlanParams(colony=colony)
    vehicle = Vehicle(speed=plan_params.irrigation.speed) if rover == "sim" else None
    drive = SimulatedRover(field, plan_params, vehicle) if vehicle is not None else None
    runs: dict[str, list[SeasonDay]] = {}
    for a in algorithms:

        def day_done(day: SeasonDay, a: str = a) -> bool | None:
            return callback(a, day) if callback is not None else None

        runs[a] = simulate_season(
            field,
            start,
            target,
            algorithm=a,
            params=params,
            plan_params=plan_params,
            seed=seed,
            callback=day_done,
            vehicle=vehicle,
            drive=drive,
        )
    return runs


def write_plots(runs: dict[str, list[SeasonDay]], folder: Path, title: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for key, label in (
        ("stressed", "stressed crop cells"),
        ("litres", "litres"),
        ("metres", "metres driven"),
        ("coverage", "share of crop watered"),
    ):
        fig, ax = plt.subplots(figsize=(7, 3.5), dpi=100)
        for algorithm, days in runs.items():
            ax.plot([d.day for d in days], [getattr(d, key) for d in days], label=algorithm)
        ax.set_xlabel("day")
        ax.set_ylabel(label)
        ax.set_title(f"{title}: {label} a day")
        ax.legend()
        fig.tight_layout()
        path = folder / f"{key}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


def render(
    name: str,
    runs: dict[str, list[SeasonDay]],
    *,
    as_json: bool,
    seed: int,
    crop_cells: int = 0,
) -> str:
    """The season's totals as a table, or everything as one JSON object."""
    if as_json:
        return json.dumps(
            {
                "field": name,
                "seed": seed,
                "algorithms": {
                    a: {"totals": totals(days), "days": [asdict(d) for d in days]}
                    for a, days in runs.items()
                },
            }
        )
    days = len(next(iter(runs.values())))
    lines = [
        f"{name}: {days} days, seed {seed}",
        f"{'routine':10} {'stressed cell-days':>18} {'share':>7} {'litres':>10} {'drained':>9} "
        f"{'vs uniform':>10} {'km':>7} {'refills':>8}",
    ]
    farmer = totals(runs["uniform"])["litres"] if "uniform" in runs else None
    for a, series in runs.items():
        t = totals(series)
        share = t["stressed_cell_days"] / max(crop_cells * days, 1)
        versus = f"{t['litres'] / farmer - 1:+.0%}" if farmer else "-"
        lines.append(
            f"{a:10} {t['stressed_cell_days']:>18} {share:>7.1%} {t['litres']:>10.0f} "
            f"{t['drained_litres']:>9.0f} {versus:>10} {t['km']:>7.2f} {t['refills']:>8}"
        )
    lines += textwrap.wrap(
        "stressed cell-days: crop cells drier than the soil's stress threshold at a day's "
        "end, summed over the days (share: of all crop cell-days); drained: litres given "
        "past field capacity; vs uniform: litres against the farmer's schedule (every crop "
        "cell the field's crop ET less yesterday's rain, daily)",
        width=88,
    )
    return "\n".join(lines)
