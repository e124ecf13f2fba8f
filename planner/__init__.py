"""FieldAnt's planner: a Bayesian ant colony for precision-irrigation cruises.

A pure numerical library (numpy, scipy, numba); it knows nothing of HTTP or SQL. See
``docs/PLANNER.md`` for the algorithm and ``docs/planner.md`` for the design.

>>> from planner import parse_text, plan
>>> field = parse_text("S.c\\nc#c\\nc.T")
>>> result = plan(field, field.start, field.target, seed=0)
>>> [tuple(map(int, cell)) for cell in result.rounds[0].path][0]
(0, 0)
"""

from planner.colony import ColonyParams, ColonyResult, Convergence, Progress, run_colony
from planner.cruise import (
    Algorithm,
    FieldState,
    PlanParams,
    PlanResult,
    RoundResult,
    after_cruise,
    drought_grid,
    drought_truth,
    plan,
)
from planner.errors import (
    CellError,
    MapFormatError,
    NoPathError,
    ParameterError,
    PlanCancelled,
    PlannerError,
    SearchError,
)
from planner.factors import MapFactors, lookahead_side, map_factors, move_weights
from planner.georef import GeoReference
from planner.grid import (
    CROP,
    GROUND,
    OBSTACLE,
    ROAD,
    TERRAIN_CHARS,
    TERRAIN_COLOURS,
    TERRAIN_NAMES,
    WATER,
    Cell,
    FieldGrid,
    load_image,
    load_json,
    load_map,
    parse_text,
)
from planner.irrigation import IrrigationParams, IrrigationPlan, irrigated_mask, irrigation_plan
from planner.optimal import corridor_shortest_path, path_length, shortest_path

__all__ = [
    "CROP",
    "GROUND",
    "OBSTACLE",
    "ROAD",
    "TERRAIN_CHARS",
    "TERRAIN_COLOURS",
    "TERRAIN_NAMES",
    "WATER",
    "Algorithm",
    "after_cruise",
    "Cell",
    "CellError",
    "ColonyParams",
    "ColonyResult",
    "Convergence",
    "FieldGrid",
    "FieldState",
    "GeoReference",
    "IrrigationParams",
    "IrrigationPlan",
    "MapFactors",
    "MapFormatError",
    "NoPathError",
    "ParameterError",
    "PlanCancelled",
    "PlanParams",
    "PlanResult",
    "PlannerError",
    "Progress",
    "RoundResult",
    "SearchError",
    "corridor_shortest_path",
    "drought_grid",
    "drought_truth",
    "irrigated_mask",
    "irrigation_plan",
    "load_image",
    "load_json",
    "load_map",
    "lookahead_side",
    "map_factors",
    "move_weights",
    "parse_text",
    "path_length",
    "plan",
    "run_colony",
    "shortest_path",
]
