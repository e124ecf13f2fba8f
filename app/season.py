"""``fieldant simulate``: a season on one field, the Bayesian colony against its baselines.

Runs `planner.season.simulate_season` for each algorithm on the same truth and weather
(one seed), prints a table of totals (or one JSON object) and, with ``--plots DIR``,
writes PNG plots of the daily series (matplotlib, no display needed).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from planner import ColonyParams, FieldGrid, PlanParams
from planner.season import SeasonAlgorithm, SeasonDay, SeasonParams, simulate_season

ALGORITHMS: tuple[SeasonAlgorithm, ...] = ("bayes", "classic", "uniform", "none")


def totals(days: list[SeasonDay]) -> dict[str, float]:
    return {
        "stressed_cell_days": sum(d.stressed for d in days),
        "litres": round(sum(d.litres for d in days), 3),
        "km": round(sum(d.metres for d in days) / 1000, 4),
        "refills": sum(d.refills for d in days),
        "mean_coverage": round(sum(d.coverage for d in days) / len(days), 4),
    }


def run_season(
    field: FieldGrid,
    start: tuple[int, int],
    target: tuple[int, int],
    *,
    algorithms: tuple[SeasonAlgorithm, ...],
    days: int,
    seed: int,
    colony: ColonyParams,
) -> dict[str, list[SeasonDay]]:
    params = SeasonParams(days=days)
    plan_params = PlanParams(colony=colony)
    return {
        a: simulate_season(
            field, start, target, algorithm=a, params=params, plan_params=plan_params, seed=seed
        )
        for a in algorithms
    }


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


def render(name: str, runs: dict[str, list[SeasonDay]], *, as_json: bool, seed: int) -> str:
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
        f"{'algorithm':10} {'stressed cell-days':>18} {'litres':>10} {'km':>7} {'refills':>8}",
    ]
    for a, series in runs.items():
        t = totals(series)
        lines.append(
            f"{a:10} {t['stressed_cell_days']:>18} {t['litres']:>10.0f} {t['km']:>7.2f} "
            f"{t['refills']:>8}"
        )
    return "\n".join(lines)
