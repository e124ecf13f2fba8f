from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse

from app.api.contract import errors, event_stream
from app.api.events import snapshot_events
from app.deps import SessionDep, SettingsDep, WriteAccess
from app.models import Job
from app.models.job import FINAL
from app.schemas.job import JobRead
from app.services import jobs

router = APIRouter(prefix="/jobs", tags=["jobs"])


@router.get("/{job_id}", response_model=JobRead)
def read_job(session: SessionDep, job_id: int) -> Job:
    return jobs.get(session=session, job_id=job_id)


@router.post(
    "/{job_id}/cancel", response_model=JobRead, dependencies=[WriteAccess], responses=errors(409)
)
def cancel_job(session: SessionDep, job_id: int) -> Job:
    """Cancel: a queued job at once, a running one within one iteration."""
    return jobs.cancel(session=session, job_id=job_id)


@router.get(
    "/{job_id}/events",
    response_class=StreamingResponse,
    responses=event_stream(
        "`progress` whenever the job changes, then one `end` with the job in its final "
        "state; a comment line every 15 s keeps an idle connection open.",
        progress=JobRead,
        end=JobRead,
    ),
)
def job_events(
    request: Request, settings: SettingsDep, session: SessionDep, job_id: int
) -> StreamingResponse:
    """Server-sent events: ``progress`` whenever the job changes, then ``end``."""
    jobs.get(session=session, job_id=job_id)
    factory = request.app.state.session_factory
    interval = settings.progress_interval_s

    def snapshot() -> dict[str, object]:
        with factory() as s:
            return JobRead.model_validate(jobs.get(session=s, job_id=job_id)).model_dump(
                mode="json"
            )

    return snapshot_events(request, snapshot, lambda now: now["state"] in FINAL, interval)
