"""Polling helpers shared by the API, end-to-end, rover and dashboard tests."""

from __future__ import annotations

import time
from typing import Any

import httpx

FINAL = ("done", "failed", "cancelled")


def wait_job(
    client: httpx.Client, job_id: int, timeout: float = 60.0, until: tuple[str, ...] = FINAL
) -> dict[str, Any]:
    """Poll a job until its state is one of ``until``; fail the test after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    job: dict[str, Any] = {}
    while time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{job_id}").json()
        if job["state"] in until:
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} is {job.get('state')}, not {until}, after {timeout} s")


def wait_for(predicate, timeout: float, what: str, every: float = 0.1):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
