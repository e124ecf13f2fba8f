"""FieldAnt's planner: a Bayesian ant colony for precision-irrigation cruises.

A pure numerical library (numpy, scipy, numba); it knows nothing of HTTP or SQL. See
``docs/specification.md`` for the algorithm and ``docs/planner.md`` for the design.

The names below are the API: fields and maps (`FieldGrid`, `parse_text`, `load_map`,
the terrain codes), where they lie (`GeoReference`), planning (`plan` with `PlanParams`,
`ColonyParams`, `IrrigationParams`; `PlanResult`, `RoundResult`, `IrrigationPlan`,
`Convergence`), a field's state between cruises (`FieldState`, `after_cruise`,
`drought_grid`, where its values come from `drought_basis`, `drought_truth`), water
(`irrigation_plan`, its `ACTIONS`, `irrigated_mask`), routes on the grid (`shortest_path`,
`require_reachable`), where a campaign's next cruise should end (`choose_target`, `reachable_from`),
`load_kernels` (the compiled loops loaded before the first plan needs them), and the
errors.
The rover side has its own public modules: `planner.vehicle` (PX4's Ackermann rover),
`planner.route` (a round as the rover drives it), `planner.clearance`, `planner.dubins`;
`planner.maps` holds the bundled maps and benchmark families, `planner.balance` the
water balance per cell (FAO-56, filtered with readings), `planner.day` the irrigation
day it leads to, and `planner.season` the season simulator. Everything else (factors,
the colony engine, compiled kernels, corridor search) is implementation: import it from
its module when you mean to (the benchmark and the tests do).

>>> from planner import parse_text, plan
>>> field = parse_text("S.c\\nc#c\\nc.T")
>>> result = plan(field, field.start, field.target, seed=0)
>>> [tuple(map(int, cell)) for cell in result.rounds[0].path][0]
(0, 0)
"""

from planner.colony import ColonyParams, Convergence, load_kernels
from planner.cruise import (
    BASIS_NAMES,
    Algorithm,
    FieldState,
    PlanParams,
    PlanResult,
    RoundResult,
    after_cruise,
    drought_basis,
    drought_grid,
    drought_truth,
    plan,
)
from planner.errors import (
    CellError,
    CrampedStartError,
    MapFormatError,
    NoPathError,
    ParameterError,
    PlanCancelled,
    PlannerError,
    SearchError,
    TurnError,
)
from planner.estimate import DroughtEstimate, EstimateParams, drought_estimate
from planner.georef import GeoReference, Locator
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
    load_map,
    parse_text,
)
from planner.irrigation import (
    ACTIONS,
    IrrigationParams,
    IrrigationPlan,
    irrigated_mask,
    irrigation_plan,
)
from planner.optimal import require_reachable, shortest_path
from planner.targets import choose_target, reachable_from

__all__ = [
    "ACTIONS",
    "BASIS_NAMES",
    "CROP",
    "GROUND",
    "OBSTACLE",
    "ROAD",
    "TERRAIN_CHARS",
    "TERRAIN_COLOURS",
    "TERRAIN_NAMES",
    "WATER",
    "Algorithm",
    "Cell",
    "CellError",
    "CrampedStartError",
    "ColonyParams",
    "Convergence",
    "DroughtEstimate",
    "EstimateParams",
    "FieldGrid",
    "FieldState",
    "GeoReference",
    "IrrigationParams",
    "IrrigationPlan",
    "Locator",
    "MapFormatError",
    "NoPathError",
    "ParameterError",
    "PlanCancelled",
    "PlanParams",
    "PlanResult",
    "PlannerError",
    "RoundResult",
    "SearchError",
    "TurnError",
    "after_cruise",
    "choose_target",
    "reachable_from",
    "drought_basis",
    "drought_estimate",
    "drought_grid",
    "drought_truth",
    "irrigated_mask",
    "irrigation_plan",
    "load_kernels",
    "load_map",
    "parse_text",
    "plan",
    "require_reachable",
    "shortest_path",
]
