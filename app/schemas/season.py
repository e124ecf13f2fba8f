"""Seasons: a simulated season on a field, the Bayesian colony against its baselines."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import Field, field_validator

from app.limits import LIMITS
from app.schemas.common import Cell, Number, Read, Strict
from app.schemas.job import JobRead
from app.schemas.plan import ColonySettings

SeasonAlgorithmName = Literal["bayes", "classic", "uniform", "none"]


class SeasonCreate(Strict):
    """A season of ``days`` days on the field's map, one cruise a day from ``start`` to
    ``target`` for each algorithm, on the same simulated drought and weather
    (`planner.season`): not the field's readings, a truth drawn from ``seed``."""

    start: Cell
    target: Cell
    days: Annotated[int, Number, Field(ge=1, le=365)] = 30
    algorithms: list[SeasonAlgorithmName] = Field(
        default=["bayes", "classic", "uniform", "none"], min_length=1, max_length=4
    )
    seed: Annotated[
        int | None,
        Number,
        Field(ge=0, le=LIMITS.seed, description="null or absent: a random one, reported"),
    ] = None
    colony: ColonySettings = ColonySettings()
    probes: Annotated[
        int, Number, Field(ge=0, le=10_000, description="fixed probes on crop cells, read daily")
    ] = 0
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
    """One simulated day: crop cells above the stress threshold at its end, the cruise's
    litres, metres and refills, the share of crop it watered, and whether it rained."""

    day: int
    stressed: int
    litres: float
    metres: float
    refills: int
    coverage: float
    rain: bool


class SeasonTotals(Read):
    stressed_cell_days: int
    litres: float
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
