"""The body of one background job, run in its own process.

A plan's job reads the plan, the field and its history from the database, runs the
planner with a progress callback that writes progress at most every
``progress_interval`` seconds and checks for cancellation after every iteration, and
stores all rounds' results with the job's final state in one transaction. A season's job
does the same with `planner.season.simulate_season`, one algorithm after another,
progress and cancellation once a simulated day.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from dataclasses import asdict
from typing import Any

from sqlalchemy import select, update

from app.db import make_engine, session_factory, session_scope, utcnow
from app.models import Field, Job, Plan, Season
from app.models.job import CANCELLED, DONE, FAILED, RUNNING
from app.report import round_to_dict
from app.season import run_season
from app.services import balance
from app.services.fields import georef_of, grid_of
from app.services.history import field_state, snapshot
from app.services.plans import planner_params
from planner import ColonyParams, PlanCancelled, PlannerError, plan
from planner.route import RouteParams
from planner.season import SeasonDay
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


class _Progress:
    """Writes a job's progress at most every ``interval`` seconds (and its last step), and
    says whether to go on (False once cancelled); raises `Orphaned` once the server that
    started the worker is gone or the job is no longer this run's."""

    def __init__(self, factory: Any, job_id: int, attempt: int, interval: float) -> None:
        self.factory, self.job_id, self.attempt, self.interval = factory, job_id, attempt, interval
        self.parent = os.getppid()
        self.last = 0.0

    def __call__(self, done: int, total: int, best: float | None = None) -> bool:
        if os.getppid() != self.parent:
            raise Orphaned
        now = time.monotonic()
        with self.factory() as s:
            if now - self.last >= self.interval or done == total:
                values: dict[str, Any] = {"done": done, "total": total}
                if best is not None:
                    values["best_length"] = best
                moved = s.execute(_ours(self.job_id, self.attempt).values(**values))
                s.commit()
                if moved.rowcount == 0:
                    raise Orphaned
                self.last = now
            cancel = s.scalar(select(Job.cancel_requested).where(Job.id == self.job_id))
        return not cancel


def _store(factory: Any, job_id: int, attempt: int, table: Any, row_id: int, **values: Any) -> None:
    """The job done and its results written, in one transaction (or neither)."""
    with session_scope(factory) as s:
        done_now = s.execute(
            _ours(job_id, attempt).values(state=DONE, done=Job.total, finished_at=utcnow())
        )
        if done_now.rowcount == 0:  # type: ignore[attr-defined]
            raise Orphaned
        s.execute(update(table).where(table.id == row_id).values(**values))


def run_job(db_url: str, job_id: int, progress_interval: float = 0.25, attempt: int = 1) -> None:
    """Run job ``job_id`` (a plan's or a season's) as its ``attempt``-th run.

    Every write is guarded by the attempt, so a worker left over from a server killed
    mid-job (claimed again since) can neither move the progress back nor write results:
    each job's results are written once, by the run that finishes it.

    The worker runs at a lower priority (nice ``JOB_NICENESS``): planning may take every
    core, but the server's requests and the rover link come first."""
    with contextlib.suppress(OSError):
        os.nice(JOB_NICENESS)
    engine = make_engine(db_url)
    factory = session_factory(engine)
    progress = _Progress(factory, job_id, attempt, progress_interval)
    try:
        with session_scope(factory) as s:
            job = s.get(Job, job_id)
            if job is None or job.state != RUNNING or job.attempts != attempt:
                return
            season_id, plan_id = job.season_id, job.plan_id
        if season_id is not None:
            _run_season(factory, job_id, attempt, season_id, progress)
        else:
            assert plan_id is not None
            _run_plan(factory, job_id, attempt, plan_id, progress)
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


def _run_plan(factory: Any, job_id: int, attempt: int, plan_id: int, progress: _Progress) -> None:
    with session_scope(factory) as s:
        record = s.get(Plan, plan_id)
        assert record is not None
        field = s.get(Field, record.field_id)
        assert field is not None
        grid, georef = grid_of(field), georef_of(field)
        params = planner_params(record.params)
        edge_m = float(record.params.get("edge_m", 0.0))
        if record.params.get("dose_from") == "balance":
            state, params = balance.plan_state(session=s, field=field, grid=grid, params=params)
        else:
            state = field_state(session=s, field=field, grid=grid, params=params)
        # What the plan is made from, as it is now: another plan is comparable only when
        # made from the same (the dashboard's comparison; uploads check the revision).
        record.params = {**record.params, "history": snapshot(session=s, field=field)}
        request = (record.start_row, record.start_col), (record.target_row, record.target_col)
        rounds, algorithm, seed = record.rounds, record.algorithm, record.seed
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
    _store(factory, job_id, attempt, Plan, plan_id, result=rounds_json)


def _run_season(
    factory: Any, job_id: int, attempt: int, season_id: int, progress: _Progress
) -> None:
    with session_scope(factory) as s:
        season = s.get(Season, season_id)
        assert season is not None
        field = s.get(Field, season.field_id)
        assert field is not None
        grid, request = grid_of(field), dict(season.request)
    days, algorithms = int(request["days"]), tuple(request["algorithms"])
    total, done = days * len(algorithms), 0

    def day_done(_algorithm: str, _day: SeasonDay) -> bool:
        nonlocal done
        done += 1
        return progress(done, total)

    start, target = request["start"], request["target"]
    series = run_season(
        grid,
        (int(start[0]), int(start[1])),
        (int(target[0]), int(target[1])),
        algorithms=algorithms,
        days=days,
        seed=int(request["seed"]),
        colony=ColonyParams(**request["colony"]),
        rover=request.get("rover", "none"),
        probes=int(request.get("probes", 0)),
        callback=day_done,
    )
    runs = {algorithm: [asdict(d) for d in days_of] for algorithm, days_of in series.items()}
    _store(factory, job_id, attempt, Season, season_id, result=runs)
