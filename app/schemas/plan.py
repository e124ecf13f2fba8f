from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import Field

from app.schemas.common import Cell, Strict
from app.schemas.job import JobRead


class ColonySettings(Strict):
    """Colony parameters (docs/PLANNER.md defaults)."""

    ants: Annotated[int, Field(ge=1, le=1000)] = 100
    iterations: Annotated[int, Field(ge=1, le=1000)] = 100
    alpha: Annotated[float, Field(ge=0, le=10)] = 1.0
    beta: Annotated[float, Field(ge=0, le=10)] = 1.0
    rho: Annotated[float, Field(gt=0, le=1)] = 0.2
    q0: Annotated[float, Field(ge=0, le=1)] = 0.2
    elite: Annotated[float, Field(ge=0, le=1000)] = 10.0
    kappa: Annotated[float, Field(ge=0, le=1)] = 0.5


class PlanCreate(Strict):
    start: Cell
    target: Cell
    rounds: Annotated[int, Field(ge=1, le=20)] = 1
    algorithm: Literal["bayes", "classic"] = "bayes"
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] | None = None
    colony: ColonySettings = ColonySettings()
    spray_radius: Annotated[int, Field(ge=0, le=5)] = 1
    tank_litres: Annotated[float, Field(gt=0, le=10_000)] = 20.0
    litres_per_m2: Annotated[float, Field(gt=0, le=100)] = 1.0


class PlanRead(Strict):
    id: int
    field_id: int
    algorithm: str
    start: Cell
    target: Cell
    rounds: int
    seed: int
    params: dict[str, Any]
    status: str
    job: JobRead | None
    created_at: datetime
    results: list[dict[str, Any]] | None = None
