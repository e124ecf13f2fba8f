from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Annotated, Literal

from pydantic import Field

from app.limits import LIMITS
from app.schemas.common import Cell, CellRow, LatLon, Number, Read, Strict
from app.schemas.job import JobRead


class ColonySettings(Strict):
    """Colony parameters (docs/specification.md defaults)."""

    ants: Annotated[int, Number, Field(ge=1, le=LIMITS.ants)] = 100
    iterations: Annotated[int, Number, Field(ge=1, le=LIMITS.iterations)] = 100
    alpha: Annotated[float, Number, Field(ge=0, le=10)] = 1.0
    beta: Annotated[float, Number, Field(ge=0, le=10)] = 1.0
    rho: Annotated[float, Number, Field(gt=0, le=1)] = 0.2
    q0: Annotated[float, Number, Field(ge=0, le=1)] = 0.2
    elite: Annotated[float, Number, Field(ge=0, le=1000)] = 10.0
    kappa: Annotated[float, Number, Field(ge=0, le=1)] = 0.5
    patience: Annotated[
        int,
        Number,
        Field(
            ge=0,
            le=LIMITS.iterations,
            description="a round ends once its best route has not improved for this many "
            "iterations; 0 runs every iteration",
        ),
    ] = 30


class EstimateSettings(Strict):
    """How each cell's dose follows its best drought estimate (docs/specification.md section 7);
    readings age by the field's ``dry_rate_per_day``."""

    prior: Annotated[
        float, Number, Field(ge=0, le=1, description="drought assumed with no reading at all")
    ] = 0.5
    prior_sd: Annotated[
        float, Number, Field(ge=0, le=1, description="spread of drought before readings")
    ] = 0.25
    range_m: Annotated[
        float, Number, Field(ge=0.001, le=10_000, description="how far a reading informs, m")
    ] = 5.0
    dose_quantile: Annotated[
        float,
        Number,
        Field(ge=0.01, le=0.99, description="0.5 waters for the estimate; more, toward its top"),
    ] = 0.5


class PlanOptions(Strict):
    """How to plan, whatever the route's ends (`PlanCreate` adds them)."""

    rounds: Annotated[int, Number, Field(ge=1, le=LIMITS.rounds)] = 1
    algorithm: Literal["bayes", "classic"] = "bayes"
    seed: Annotated[
        int | None,
        Number,
        Field(ge=0, le=LIMITS.seed, description="null or absent: a random one, reported"),
    ] = None
    colony: ColonySettings = ColonySettings()
    spray_radius: Annotated[int, Number, Field(ge=0, le=LIMITS.spray_radius)] = 1
    tank_litres: Annotated[float, Number, Field(gt=0, le=10_000)] = 20.0
    litres_per_m2: Annotated[float, Number, Field(gt=0, le=100)] = 1.0
    estimate: EstimateSettings = EstimateSettings()
    dose_from: Literal["readings", "balance"] = Field(
        default="readings",
        description="'readings': each cell's dose follows its drought estimate from readings "
        "(`estimate`, `litres_per_m2`); 'balance': the field's water balance (GET "
        "/fields/{id}/balance): only the crop that needs water before tomorrow, each cell "
        "refilled to 0.35 of its available water, litres from the field's soil",
    )
    continuation: Literal["none", "return", "alternate"] = Field(
        default="none",
        description="how the rounds follow one another: 'none', each from start to target; "
        "'return', each then drives back to its start, pump off; 'alternate', start to "
        "target, then target to start, ...",
    )


class PlanCreate(PlanOptions):
    start: Cell | None = Field(default=None, description="absent: the field's S")
    target: Cell | None = Field(default=None, description="absent: the field's T")


class PlanStatus(StrEnum):
    """The state of the plan's job (``unknown`` only for a plan whose job was lost)."""

    queued = "queued"
    running = "running"
    done = "done"
    failed = "failed"
    cancelled = "cancelled"
    unknown = "unknown"


class ConvergencePoint(Read):
    """The colony after one iteration: best route so far and this iteration's mean (cells);
    ``mean`` is null when no ant arrived."""

    iteration: int
    best: float
    mean: float | None
    arrived: int


class IrrigationStep(Read):
    """Water for one route cell: ``action`` is ``spray`` (while driving), ``dwell`` (stand and
    spray), ``refill`` (drive to water and back) or ``skip``."""

    row: int
    col: int
    lat: float
    lon: float
    metres: float
    litres: float
    flow: float
    dwell: float
    action: str


class DriveWaypoint(Read):
    """A waypoint of the route the rover drives (fractional cell and lat/lon)."""

    row: float
    col: float
    lat: float
    lon: float
    flow: float = Field(description="pump flow from here on, 0..1")
    hold: float = Field(description="seconds the rover stands here")
    hold_flow: float = Field(description="pump flow while it stands")
    refill_s: float = Field(
        default=0.0, description="seconds of the hold spent refilling first, pump off"
    )
    kind: str


class Drive(Read):
    """How the rover drives the round: what it will do (driven metres, seconds with stops
    and refills, litres) and its waypoints and track."""

    metres: float
    seconds: float
    litres: float
    incursion_m: float
    end_room_m: float | None = Field(
        default=None, description="metres of drivable ground around the route's end"
    )
    cramped_end: bool | None = Field(
        default=None,
        description="less room at the end than a turning circle: a rover that stops there "
        "facing an edge or a corner may have to be turned by hand for the next cruise",
    )
    sprayed_cells: int
    waypoints: list[DriveWaypoint]
    track: list[LatLon] = Field(description="[lat, lon] of the track, thinned")


class RoundWatered(Read):
    """A cell the round waters and the litres it gets (the spray's first reach)."""

    row: int
    col: int
    litres: float


class RoundResult(Read):
    """One cruise of a plan. Lengths without a unit are in cells; ``*_m`` in metres."""

    round: int
    path: list[CellRow] = Field(description="[row, col] of every route cell")
    latlon: list[LatLon] = Field(description="[lat, lon] of every route cell")
    length: float
    length_m: float
    optimal_length: float
    optimal_length_m: float
    ratio: float = Field(description="route length over the shortest possible")
    coverage: float = Field(description="share of crop cells this round passes")
    total_coverage: float = Field(description="share of crop cells passed by rounds so far")
    drought_served: float = Field(description="estimated drought of the crop sprayed, share")
    estimated_share: float | None = Field(
        default=None,
        description="share of the litres dosed on cells with no reading of their own "
        "(null: planned before it was reported)",
    )
    litres: float
    uniform_litres: float = Field(description="litres a uniform dose would need")
    water_saved: float = Field(description="1 - litres / uniform_litres")
    refills: int
    shortfall_litres: float = 0.0
    speed: float = Field(description="m/s the dose was planned for")
    iterations_to_converge: int
    weights: tuple[float, float, float, float]
    loss_unexplored: float = Field(description="decision-table loss of unexplored ground")
    seconds: float = Field(description="planning time of the round")
    irrigation: list[IrrigationStep]
    watered: list[RoundWatered] = Field(
        default=[], description="each watered cell's litres (empty: planned before reported)"
    )
    drive: Drive | None = None
    drive_error: str | None = Field(default=None, description="why the round has no drive")
    convergence: list[ConvergencePoint]


class EstimateUsed(Read):
    """The dose estimate's settings a plan ran with, the field's drying rate included."""

    prior: float
    prior_sd: float
    range_m: float
    dose_quantile: float
    dry_rate_per_day: float


class PlanHistory(Read):
    """What a plan was made from besides its request (recorded when its job ran)."""

    field_revision: int
    cruises: int
    last_cruise_id: int
    readings: int
    last_reading_id: int


class PlanSettings(Read):
    """What the plan ran with (the request's settings and the rover's)."""

    colony: ColonySettings
    spray_radius: int
    tank_litres: float
    litres_per_m2: float
    pump_l_per_s: float | None = None
    speed: float | None = None
    refill_seconds: float | None = None
    estimate: EstimateUsed | None = None
    continuation: Literal["none", "return", "alternate"] = "none"
    dose_from: Literal["readings", "balance"] = "readings"
    history: PlanHistory | None = Field(
        default=None, description="the field's revision, cruises and readings it was made from"
    )


class PlanRead(Read):
    id: int
    field_id: int
    algorithm: Literal["bayes", "classic"]
    start: Cell
    target: Cell
    rounds: int = Field(description="cruises planned: `results` holds one per round")
    seed: int
    params: PlanSettings
    status: PlanStatus
    job: JobRead | None
    created_at: datetime
    results: list[RoundResult] | None = Field(
        default=None, description="every round once the job is done; omitted in lists"
    )
