"""Plain-data views of planner results: the CLI's JSON and text, reused by the service."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner import ACTIONS, FieldGrid, GeoReference, PlanResult, RoundResult
from planner.route import KINDS, Route


def drive_to_dict(
    route: Route,
    georef: GeoReference,
    pump_l_per_s: float,
    spray_radius: int,
    shape: tuple[int, int],
) -> dict[str, Any]:
    """The route as the rover drives it: waypoints with pump and stops, and the forecast."""
    pts = route.points
    lat, lon = georef.cell_to_latlon(pts[:, 0], pts[:, 1])
    track = route.track_cells[:: max(1, len(route.track_cells) // 2000)]
    tlat, tlon = georef.cell_to_latlon(track[:, 0], track[:, 1])
    sprayed = route.sprayed(shape, spray_radius)
    return {
        "metres": round(route.metres, 2),
        "seconds": round(route.seconds, 1),
        "litres": round(route.litres(pump_l_per_s), 3),
        "incursion_m": round(route.incursion, 3),
        "end_room_m": round(route.end_room, 2),
        "cramped_end": route.cramped_end,
        "sprayed_cells": int(sprayed.sum()),
        "waypoints": [
            {
                "row": round(float(pts[k, 0]), 4),
                "col": round(float(pts[k, 1]), 4),
                "lat": round(float(lat[k]), 8),
                "lon": round(float(lon[k]), 8),
                "flow": round(float(route.flow[k]), 3),
                "hold": round(float(route.hold[k]), 2),
                "hold_flow": round(float(route.hold_flow[k]), 3),
                "refill_s": round(float(route.refill[k]), 2),
                "kind": KINDS[int(route.kind[k])],
            }
            for k in range(len(pts))
        ],
        "track": [
            [round(float(a), 8), round(float(b), 8)] for a, b in zip(tlat, tlon, strict=True)
        ],
    }


def _watered(cell_litres: NDArray[np.float64] | None) -> list[dict[str, Any]]:
    if cell_litres is None:
        return []
    return [
        {"row": int(r), "col": int(c), "litres": round(float(cell_litres[r, c]), 4)}
        for r, c in np.argwhere(cell_litres > 0)
    ]


def round_to_dict(
    r: RoundResult,
    georef: GeoReference | None = None,
    *,
    pump_l_per_s: float = 0.2,
    spray_radius: int = 1,
    shape: tuple[int, int] | None = None,
) -> dict[str, Any]:
    """The round in the JSON shape of ``fieldant plan --json`` (lengths in cells).

    With a geo-reference (the service), it adds the path in latitude/longitude, lengths in
    metres, the irrigation plan step by step and, when the round has a route, how the
    rover drives it (``drive``; ``drive_error`` says why a round has none).
    """
    c = r.convergence
    water = r.irrigation
    extra: dict[str, Any] = {}
    if georef is not None:
        lat, lon = georef.cell_to_latlon(r.path[:, 0], r.path[:, 1])
        slat, slon = georef.cell_to_latlon(water.cells[:, 0], water.cells[:, 1])
        extra = {
            "latlon": [
                [round(float(a), 8), round(float(b), 8)] for a, b in zip(lat, lon, strict=True)
            ],
            "length_m": round(r.length * georef.cell_size, 3),
            "optimal_length_m": round(r.optimal_length * georef.cell_size, 3),
            "irrigation": [
                {
                    "row": int(cell[0]),
                    "col": int(cell[1]),
                    "lat": round(float(slat[k]), 8),
                    "lon": round(float(slon[k]), 8),
                    "metres": round(float(water.metres[k]), 3),
                    "litres": round(float(water.litres[k]), 4),
                    "flow": round(float(water.flow[k]), 4),
                    "dwell": round(float(water.dwell[k]), 3),
                    "action": ACTIONS[int(water.action[k])],
                }
                for k, cell in enumerate(water.cells)
            ],
            "watered": _watered(water.cell_litres),
            "shortfall_litres": round(water.shortfall_litres, 4),
            "speed": water.speed,
            "drive": None
            if r.route is None or shape is None
            else drive_to_dict(r.route, georef, pump_l_per_s, spray_radius, shape),
            "drive_error": r.route_error,
        }
    return extra | {
        "round": r.round,
        "path": r.path.tolist(),
        "length": round(r.length, 6),
        "optimal_length": round(r.optimal_length, 6),
        "ratio": round(r.ratio, 6),
        "coverage": round(r.coverage, 6),
        "total_coverage": round(r.total_coverage, 6),
        "drought_served": round(r.drought_served, 6),
        "estimated_share": round(r.estimated_share, 6),
        "litres": round(water.total_litres, 6),
        "uniform_litres": round(water.uniform_litres, 6),
        "water_saved": round(water.water_saved, 6),
        "refills": water.refills,
        "iterations_to_converge": r.iterations_to_converge,
        "weights": list(r.weights),
        "loss_unexplored": r.loss_unexplored,
        "seconds": round(r.seconds, 4),
        "convergence": [
            {
                "iteration": k + 1,
                "best": round(float(c.best_length[k]), 6),
                "mean": None if np.isnan(c.mean_length[k]) else round(float(c.mean_length[k]), 6),
                "arrived": int(c.arrived[k]),
            }
            for k in range(len(c.arrived))
        ],
    }


def plan_to_dict(field: FieldGrid, result: PlanResult) -> dict[str, Any]:
    rows, cols = field.shape
    return {
        "field": {"rows": rows, "cols": cols},
        "algorithm": result.algorithm,
        "seed": result.seed,
        # As in the API's plan: ``rounds`` counts them, ``results`` holds one per round.
        "rounds": len(result.rounds),
        "results": [round_to_dict(r) for r in result.rounds],
    }


def route_picture(field: FieldGrid, r: RoundResult) -> str:
    """The map as text with the route drawn in ``*`` and its ends as ``S`` and ``T``."""
    marks = {(int(a), int(b)): "*" for a, b in r.path}
    marks[(int(r.path[0, 0]), int(r.path[0, 1]))] = "S"
    marks[(int(r.path[-1, 0]), int(r.path[-1, 1]))] = "T"
    return field.to_text(marks)


def round_table(field: FieldGrid, result: PlanResult) -> str:
    """One line a round, leading with what the rover will do (metres driven with refill
    trips, minutes, litres), then the route against the shortest, the crop it passes and
    the colony's convergence; a legend under it."""
    metres = field.cell_size
    head = (
        f"{'round':>5} {'driven m':>9} {'minutes':>7} {'litres':>8} {'refills':>7} "
        f"{'route m':>8} {'shortest':>8} {'ratio':>6} {'crop':>6} {'so far':>6} "
        f"{'conv. at':>8} {'plan s':>6}"
    )
    lines = [head]
    for r in result.rounds:
        water = r.irrigation
        driven = r.route.metres if r.route is not None else water.driven_metres
        seconds = r.route.seconds if r.route is not None else water.seconds
        lines.append(
            f"{r.round:>5} {driven:>9.1f} {seconds / 60:>7.1f} {water.total_litres:>8.1f} "
            f"{water.refills:>7} {r.length * metres:>8.1f} {r.optimal_length * metres:>8.1f} "
            f"{r.ratio:>6.3f} {r.coverage:>6.1%} {r.total_coverage:>6.1%} "
            f"{r.iterations_to_converge:>8} {r.seconds:>6.2f}"
        )
    lines.append(
        "driven m: the rover's drive, refill trips included; route m: the planned route; "
        "shortest: the shortest\nroute between the ends; crop / so far: share of the crop "
        "this round / all rounds pass; conv. at: the\niteration the colony's best settled; "
        "plan s: planning time."
    )
    return "\n".join(lines)
