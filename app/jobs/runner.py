"""`LocalWorkerPool`: a dispatcher thread that runs queued jobs in worker processes.

Each job gets a process of its own, forked from a fork server that has imported the
planner once (fast start, full isolation: a crash takes down one job, never the server).
The dispatcher notices a worker that died without finishing its job and marks the job
failed with the exit code, and kills one that runs longer than its time limit or holds
more memory than its memory limit (resident set, read from ``/proc`` every poll: an
address-space rlimit would break numba, which reserves address space it never uses).
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.forkserver
import os
import threading
import time
from multiprocessing.context import ForkServerContext
from multiprocessing.process import BaseProcess

from sqlalchemy import update
from sqlalchemy.orm import Session, sessionmaker

from app.db import session_scope, utcnow
from app.models import Job
from app.models.job import FAILED, QUEUED, RUNNING
from app.services import jobs

log = logging.getLogger("fieldant.jobs")


def _context() -> ForkServerContext:
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["app.jobs.preload"])
    return ctx


class LocalWorkerPool:
    """Up to ``workers`` jobs at once, oldest first; see the module docstring."""

    def __init__(
        self,
        db_url: str,
        factory: sessionmaker[Session],
        workers: int,
        progress_interval: float = 0.25,
        poll_s: float = 0.5,
        timeout_s: float = 3600.0,
        memory_mb: float = 2048.0,
    ) -> None:
        self.db_url = db_url
        self.factory = factory
        self.workers = workers
        self.progress_interval = progress_interval
        self.poll_s = poll_s
        self.timeout_s = timeout_s
        self.memory_mb = memory_mb
        self._began: dict[int, float] = {}
        self._ctx = _context()
        self._running: dict[int, tuple[BaseProcess, int]] = {}  # job id: (worker, attempt)
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        with session_scope(self.factory) as s:
            requeued = jobs.requeue_orphans(session=s)
        if requeued:
            log.info("re-queued %d job(s) left running by a stopped server", requeued)
        self._thread = threading.Thread(target=self._loop, name="fieldant-jobs", daemon=True)
        self._thread.start()

    def notify(self) -> None:
        self._wake.set()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        for job_id, (proc, attempt) in list(self._running.items()):
            proc.terminate()
            proc.join(timeout=5)
            with session_scope(self.factory) as s:
                s.execute(
                    update(Job)
                    .where(Job.id == job_id, Job.state == RUNNING, Job.attempts == attempt)
                    .values(state=QUEUED, started_at=None, worker_pid=None)
                )
        self._running.clear()

    def _loop(self) -> None:
        # Start the fork server (and load the planner into it) before the first job asks,
        # not when it does: a job's first iteration then comes within half a second.
        try:
            multiprocessing.forkserver.ensure_running()
        except Exception:  # the first job starts it, slower
            log.exception("could not start the job fork server ahead of the first job")
        while not self._stop.is_set():
            try:
                self._reap()
                self._fill()
            except Exception:  # keep dispatching whatever one job did
                log.exception("job dispatcher error")
            self._wake.wait(self.poll_s)
            self._wake.clear()

    def _fail(self, job_id: int, attempt: int, error: str) -> None:
        """Mark the job failed, if it is still this run's (see `app.jobs.worker`)."""
        with session_scope(self.factory) as s:
            s.execute(
                update(Job)
                .where(Job.id == job_id, Job.state == RUNNING, Job.attempts == attempt)
                .values(state=FAILED, finished_at=utcnow(), error=error)
            )

    def _over_limit(self, job_id: int, proc: BaseProcess) -> str | None:
        """Why the worker must stop now (the machine is shared), or None."""
        if time.monotonic() - self._began.get(job_id, time.monotonic()) > self.timeout_s:
            return (
                f"the job ran longer than the {self.timeout_s:g} s limit "
                "(FIELDANT_JOB_TIMEOUT_S): use fewer ants, iterations or rounds"
            )
        mb = resident_mb(proc.pid)
        if mb is not None and mb > self.memory_mb:
            return (
                f"the job used {mb:.0f} MB of memory, more than the {self.memory_mb:g} MB "
                "limit (FIELDANT_JOB_MEMORY_MB): plan a smaller field or fewer ants"
            )
        return None

    def _reap(self) -> None:
        for job_id, (proc, attempt) in list(self._running.items()):
            why = self._over_limit(job_id, proc) if proc.is_alive() else None
            if why is not None:
                proc.kill()
                proc.join(timeout=10)
                self._fail(job_id, attempt, why)
            if proc.is_alive():
                continue
            proc.join()
            del self._running[job_id]
            self._began.pop(job_id, None)
            code = proc.exitcode
            how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
            self._fail(job_id, attempt, f"the worker process died ({how}) before finishing the job")

    def _fill(self) -> None:
        while len(self._running) < self.workers and not self._stop.is_set():
            with self.factory() as s:
                job = jobs.claim_next(session=s)
                if job is None:
                    return
                job_id, attempt = job.id, job.attempts
            from app.jobs.worker import run_job

            proc = self._ctx.Process(
                target=run_job,
                args=(self.db_url, job_id, self.progress_interval, attempt),
                name=f"fieldant-job-{job_id}",
                daemon=True,
            )
            proc.start()
            self._running[job_id] = (proc, attempt)
            self._began[job_id] = time.monotonic()
            with session_scope(self.factory) as s:
                s.execute(update(Job).where(Job.id == job_id).values(worker_pid=proc.pid))


def resident_mb(pid: int | None) -> float | None:
    """Resident memory of process ``pid`` in MB (None where ``/proc`` does not say)."""
    if pid is None:
        return None
    try:
        with open(f"/proc/{pid}/statm") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
