"""Jobs: the queue is the ``job`` table; the runner claims rows, workers update them."""

from __future__ import annotations

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from app.db import get_or_404, utcnow
from app.errors import Conflict
from app.models import Job, Plan, Season
from app.models.job import CANCELLED, FINAL, QUEUED, RUNNING


def enqueue(*, session: Session, plan: Plan) -> Job:
    iterations = int(plan.params.get("colony", {}).get("iterations", 100))
    job = Job(plan_id=plan.id, state=QUEUED, total=plan.rounds * iterations)
    session.add(job)
    session.flush()
    return job


def enqueue_season(*, session: Session, season: Season) -> Job:
    total = int(season.request["days"]) * len(season.request["algorithms"])
    job = Job(season_id=season.id, state=QUEUED, total=total)
    session.add(job)
    session.flush()
    return job


def latest_for_season(*, session: Session, season_id: int) -> Job | None:
    return session.scalars(
        select(Job).where(Job.season_id == season_id).order_by(Job.id.desc()).limit(1)
    ).first()


def get(*, session: Session, job_id: int) -> Job:
    return get_or_404(session, Job, job_id, "job")


def latest_for_plan(*, session: Session, plan_id: int) -> Job | None:
    return session.scalars(
        select(Job).where(Job.plan_id == plan_id).order_by(Job.id.desc()).limit(1)
    ).first()


def cancel(*, session: Session, job_id: int) -> Job:
    """A queued job is cancelled at once; a running one at its next iteration."""
    job = get(session=session, job_id=job_id)
    if job.state in FINAL:
        raise Conflict(f"job {job_id} has already ended ({job.state})")
    if job.state == QUEUED:
        job.state, job.finished_at = CANCELLED, utcnow()
    job.cancel_requested = True
    return job


def requeue_orphans(*, session: Session, max_attempts: int = 3) -> int:
    """At start-up: jobs left running by a stopped server go back to the queue."""
    from app.models.job import FAILED

    orphans = session.scalars(select(Job).where(Job.state == RUNNING)).all()
    for job in orphans:
        if job.attempts >= max_attempts:
            job.state, job.finished_at = FAILED, utcnow()
            job.error = f"gave up after {job.attempts} attempts interrupted by server restarts"
        else:
            job.state, job.started_at = QUEUED, None
    return len(orphans)


def claim_next(*, session: Session) -> Job | None:
    """Mark the oldest queued job running; None if there is none (atomic per row)."""
    for job_id in session.scalars(
        select(Job.id).where(Job.state == QUEUED).order_by(Job.id).limit(5)
    ):
        claimed = session.execute(
            update(Job)
            .where(Job.id == job_id, Job.state == QUEUED)
            .values(state=RUNNING, started_at=utcnow(), attempts=Job.attempts + 1)
        )
        if claimed.rowcount == 1:  # type: ignore[attr-defined]
            session.commit()
            return session.get(Job, job_id)
    return None
