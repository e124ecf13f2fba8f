"""Seasons: a simulated season on a field, FieldAnt's irrigation day against baselines."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import Field, field_validator

from app.limits import LIMITS
from app.schemas.common import Cell, Number, Read, Strict
from app.schemas.job import JobRead
from app.schemas.plan import ColonySettings

#: `planner.season.ALGORITHMS`: day = FieldAnt's irrigation day, uniform = the farmer's
#: ET replacement, full = a full root zone daily, none, oracle = knows the truth,
#: bayes / classic = one colony cruise a day from start to target
SeasonAlgorithmName = Literal["day", "bayes", "classic", "uniform", "full", "none", "oracle"]


class SeasonCreate(Strict):
    """A season of ``days`` days on the field's map for each routine, on the same simulated
    soils and weather (`planner.season`): not the field's readings, a truth drawn from
    ``seed``. The irrigation day (``day``) sets off from ``start``; the one-cruise colonies
    (``bayes``, ``classic``) drive ``start`` to ``target`` every day."""

    start: Cell | None = Field(default=None, description="absent: the field's S")
    target: Cell | None = Field(default=None, description="absent: the field's T")
    days: Annotated[int, Number, Field(ge=1, le=365)] = 30
    algorithms: list[SeasonAlgorithmName] = Field(
        default=["day", "uniform", "full", "none", "classic", "oracle"],
        min_length=1,
        max_length=7,
    )
    seed: Annotated[
        int | None,
        Number,
        Field(ge=0, le=LIMITS.seed, description="null or absent: a random one, reported"),
    ] = None
    colony: ColonySettings = Field(
        default=ColonySettings(ants=30, iterations=30),
        description="the colony of every cruise (an irrigation day drives several a day)",
    )
    probes: Annotated[
        int, Number, Field(ge=0, le=10_000, description="fixed probes on crop cells, read daily")
    ] = 10
    rover: Literal["none", "sim"] = Field(
        default="none",
        description="'none': the colonies' cruises water as planned; 'sim': each is driven by "
        "the simulated rover (PX4's auto mode as measured), and its track waters the field",
    )

    @field_validator("algorithms")
    @classmethod
    def _once_each(cls, value: list[str]) -> list[str]:
        if len(set(value)) != len(value):
            raise ValueError("name each algorithm once")
        return value


class SeasonDayRead(Read):
    """One simulated day: crop cells above the stress threshold at its end, the day's
    litres (and of them, those that drained past field capacity), metres and refills,
    the share of crop it watered, and whether it rained."""

    day: int
    stressed: int
    litres: float
    metres: float
    refills: int
    coverage: float
    rain: bool
    drained: float = 0.0


class SeasonTotals(Read):
    stressed_cell_days: int
    litres: float
    drained_litres: float = 0.0
    km: float
    refills: int
    mean_coverage: float


class SeasonRun(Read):
    """One algorithm's season: its days and their totals."""

    algorithm: SeasonAlgorithmName
    totals: SeasonTotals
    days: list[SeasonDayRead]


class SeasonRead(Read):
    """A season and its job; ``runs`` once the job is done (in the order asked for)."""

    id: int
    field_id: int
    start: Cell
    target: Cell
    days: int
    algorithms: list[SeasonAlgorithmName]
    seed: int
    probes: int
    rover: Literal["none", "sim"]
    job: JobRead | None
    runs: list[SeasonRun] | None
    created_at: datetime
