"""Plans: validate a request, store it with its job, read it back with its results."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.config import Settings
from app.db import get_or_404
from app.errors import InvalidInput, NotFound
from app.limits import random_seed
from app.models import Field, Job, Plan
from app.models.job import FINAL
from app.schemas.job import JobRead
from app.schemas.plan import (
    PlanCreate,
    PlanOptions,
    PlanRead,
    PlanSettings,
    PlanStatus,
    RoundResult,
)
from app.services import jobs
from app.services.fields import grid_of, route_ends
from app.services.paging import Window, page
from planner import (
    Cell,
    ColonyParams,
    EstimateParams,
    FieldGrid,
    IrrigationParams,
    PlanParams,
)


def planner_params(params: dict[str, Any]) -> PlanParams:
    """The planner's parameters from a plan's stored request."""
    colony = params.get("colony", {})
    return PlanParams(
        colony=ColonyParams(**colony),
        irrigation=IrrigationParams(
            tank_litres=params.get("tank_litres", 20.0),
            litres_per_m2=params.get("litres_per_m2", 1.0),
            pump_l_per_s=params.get("pump_l_per_s", 0.2),
            speed=params.get("speed", 1.0),
            refill_seconds=params.get("refill_seconds", 60.0),
        ),
        spray_radius=params.get("spray_radius", 1),
        estimate=EstimateParams(**params.get("estimate", {})),
        continuation=params.get("continuation", "none"),
    )


def check(*, field: Field, data: PlanCreate, settings: Settings) -> tuple[Cell, Cell]:
    """The request's start and target, once its cells, their connection and its size
    are checked (a 422 now, not a failed job later)."""
    grid = grid_of(field)
    start, target = route_ends(field, grid, data.start, data.target)
    check_work(grid=grid, data=data, settings=settings)
    return start, target


def check_work(*, grid: FieldGrid, data: PlanOptions, settings: Settings) -> None:
    """The plan's size against the server's limit (a 422 now, not a job stopped later)."""
    work = int(grid.traversable.sum()) * data.colony.ants * data.colony.iterations * data.rounds
    if work > settings.max_plan_work:
        raise InvalidInput(
            f"this plan is {work:.2g} units of work (drivable cells x ants x iterations x "
            f"rounds), over the server's limit of {settings.max_plan_work:.2g} (about "
            f"{settings.max_plan_work / 5e7 / 60:.0f} minutes): use fewer ants, iterations "
            "or rounds"
        )


def create(
    *, session: Session, field: Field, data: PlanCreate, settings: Settings
) -> tuple[Plan, Job]:
    """Check the request (`check`), then queue it.

    The rover's cruise speed, pump flow and refill time (server settings) are stored with
    the plan, so its water, time and routes are the rover's.
    """
    start, target = check(field=field, data=data, settings=settings)
    params = data.model_dump(exclude={"start", "target", "rounds", "algorithm", "seed"})
    # The field's drying rate as it was when planned: a plan says what it assumed.
    params["estimate"] |= {"dry_rate_per_day": field.dry_rate_per_day}
    params |= {
        "speed": settings.rover_speed_m_s,
        "pump_l_per_s": settings.pump_l_per_s,
        "refill_seconds": settings.refill_seconds,
        "edge_m": settings.rover_edge_m,
    }
    planner_params(params)  # the planner validates its own ranges too
    plan = Plan(
        field_id=field.id,
        algorithm=data.algorithm,
        start_row=start[0],
        start_col=start[1],
        target_row=target[0],
        target_col=target[1],
        rounds=data.rounds,
        seed=data.seed if data.seed is not None else random_seed(),
        params=params,
    )
    session.add(plan)
    session.flush()
    job = jobs.enqueue(session=session, plan=plan)
    return plan, job


def get(*, session: Session, plan_id: int) -> Plan:
    return get_or_404(session, Plan, plan_id, "plan")


def list_for_field(
    *, session: Session, field_id: int, window: Window
) -> tuple[Sequence[Plan], int]:
    return page(session, select(Plan).where(Plan.field_id == field_id).order_by(Plan.id), window)


def read(
    *, session: Session, plan: Plan, with_results: bool = True, job: Job | None = None
) -> PlanRead:
    job = job or jobs.latest_for_plan(session=session, plan_id=plan.id)
    return PlanRead(
        id=plan.id,
        field_id=plan.field_id,
        algorithm=plan.algorithm,  # type: ignore[arg-type]
        start=(plan.start_row, plan.start_col),
        target=(plan.target_row, plan.target_col),
        rounds=plan.rounds,
        seed=plan.seed,
        params=PlanSettings.model_validate(plan.params),
        status=PlanStatus(job.state) if job else PlanStatus.unknown,
        job=JobRead.model_validate(job) if job else None,
        created_at=plan.created_at,
        results=[RoundResult.model_validate(r) for r in plan.result]
        if with_results and plan.result
        else None,
    )


_ENDED = frozenset(FINAL)
_bodies: OrderedDict[tuple[int, str, int, str], bytes] = OrderedDict()
_bodies_lock = threading.Lock()
_BODIES_KEPT = 32


def read_json(*, session: Session, plan_id: int) -> bytes:
    """The plan as `read` gives it, as JSON. A plan whose job has ended never changes,
    so its body is kept (the last few): decoding and validating a farm's results took
    16 ms a request, the largest cost of the dashboard's reads under load."""
    plan = get(session=session, plan_id=plan_id)
    job = jobs.latest_for_plan(session=session, plan_id=plan.id)
    # The creation time too: SQLite may give a deleted plan's id to a new one.
    ended = job is not None and job.state in _ENDED
    key = (plan.id, plan.created_at.isoformat(), job.id, job.state) if job and ended else None
    if key is not None:
        with _bodies_lock:
            body = _bodies.get(key)
            if body is not None:
                _bodies.move_to_end(key)
                return body
    body = read(session=session, plan=plan, job=job).model_dump_json().encode()
    if key is not None:
        with _bodies_lock:
            _bodies[key] = body
            while len(_bodies) > _BODIES_KEPT:
                _bodies.popitem(last=False)
    return body


def round_result(*, plan: Plan, number: int) -> dict[str, Any]:
    """Round ``number`` (1-based) of a finished plan."""
    from app.errors import Conflict

    if not 1 <= number <= plan.rounds:
        raise NotFound(f"plan {plan.id} has rounds 1..{plan.rounds}, not {number}")
    if not plan.result:
        raise Conflict(f"plan {plan.id} has no results yet: its job has not finished")
    return plan.result[number - 1]
