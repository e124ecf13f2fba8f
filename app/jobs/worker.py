"""The body of one planning job, run in its own process.

It reads the plan, the field and its history from the database, runs the planner with a
progress callback that writes progress at most every ``progress_interval`` seconds and
checks for cancellation after every iteration, and stores all rounds' results with the
job's final state in one transaction.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from typing import Any

from sqlalchemy import select, update

from app.db import make_engine, session_factory, session_scope, utcnow
from app.models import Field, Job, Plan
from app.models.job import CANCELLED, DONE, FAILED, RUNNING
from app.report import round_to_dict
from app.services.fields import georef_of, grid_of
from app.services.history import field_state
from app.services.plans import planner_params
from planner import PlanCancelled, PlannerError, plan
from planner.route import RouteParams
from planner.vehicle import Vehicle

JOB_NICENESS = 10

log = logging.getLogger("fieldant.worker")


class Orphaned(Exception):
    """The server that started this worker is gone, or the job was claimed again after a
    restart (its ``attempts`` moved on): this worker stops and writes nothing more."""


def _ours(job_id: int, attempt: int) -> Any:
    """The job row while it is still this worker's run (``attempt``), for guarded writes."""
    return update(Job).where(Job.id == job_id, Job.state == RUNNING, Job.attempts == attempt)


def _finish(factory: Any, job_id: int, attempt: int, state: str, error: str | None = None) -> None:
    with session_scope(factory) as s:
        s.execute(_ours(job_id, attempt).values(state=state, error=error, finished_at=utcnow()))


def run_job(db_url: str, job_id: int, progress_interval: float = 0.25, attempt: int = 1) -> None:
    """Run job ``job_id`` as its ``attempt``-th run.

    Every write is guarded by the attempt, so a worker left over from a server killed
    mid-job (claimed again since) can neither move the progress back nor write results:
    each job's results are written once, by the run that finishes it.

    The worker runs at a lower priority (nice ``JOB_NICENESS``): planning may take every
    core, but the server's requests and the rover link come first."""
    with contextlib.suppress(OSError):
        os.nice(JOB_NICENESS)
    engine = make_engine(db_url)
    factory = session_factory(engine)
    parent = os.getppid()
    try:
        with session_scope(factory) as s:
            job = s.get(Job, job_id)
            if job is None or job.state != RUNNING or job.attempts != attempt:
                return
            record = s.get(Plan, job.plan_id)
            assert record is not None
            field = s.get(Field, record.field_id)
            assert field is not None
            grid, georef = grid_of(field), georef_of(field)
            params = planner_params(record.params)
            edge_m = float(record.params.get("edge_m", 0.0))
            state = field_state(session=s, field=field, grid=grid, params=params)
            request = (record.start_row, record.start_col), (record.target_row, record.target_col)
            rounds, algorithm, seed = record.rounds, record.algorithm, record.seed
        last = 0.0

        def progress(done: int, total: int, best: float) -> bool:
            nonlocal last
            if os.getppid() != parent:
                raise Orphaned
            now = time.monotonic()
            with factory() as s:
                if now - last >= progress_interval or done == total:
                    moved = s.execute(
                        _ours(job_id, attempt).values(done=done, total=total, best_length=best)
                    )
                    s.commit()
                    if moved.rowcount == 0:  # type: ignore[attr-defined]
                        raise Orphaned
                    last = now
                cancel = s.scalar(select(Job.cancel_requested).where(Job.id == job_id))
            return not cancel

        result = plan(
            grid,
            *request,
            rounds=rounds,
            algorithm=algorithm,  # type: ignore[arg-type]
            params=params,
            seed=seed,
            state=state,
            callback=progress,
            vehicle=Vehicle(speed=params.irrigation.speed),
            route_params=RouteParams(edge_m=edge_m),
        )
        rounds_json = [
            round_to_dict(
                r,
                georef,
                pump_l_per_s=params.irrigation.pump_l_per_s,
                spray_radius=params.spray_radius,
                shape=grid.shape,
            )
            for r in result.rounds
        ]
        with session_scope(factory) as s:
            done_now = s.execute(
                _ours(job_id, attempt).values(state=DONE, done=Job.total, finished_at=utcnow())
            )
            if done_now.rowcount == 0:  # type: ignore[attr-defined]
                raise Orphaned
            s.execute(update(Plan).where(Plan.id == record.id).values(result=rounds_json))
    except Orphaned:
        log.warning("job %s: no longer this worker's (server gone or job re-claimed)", job_id)
    except PlanCancelled as exc:
        _finish(factory, job_id, attempt, CANCELLED, str(exc))
    except PlannerError as exc:
        _finish(factory, job_id, attempt, FAILED, str(exc))
    except Exception as exc:
        log.exception("job %s failed", job_id)
        _finish(factory, job_id, attempt, FAILED, f"internal error: {type(exc).__name__}: {exc}")
    finally:
        engine.dispose()
