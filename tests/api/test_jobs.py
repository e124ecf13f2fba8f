import json
import os
import signal
import time

from fastapi.testclient import TestClient

from app.config import Settings
from tests.waiting import wait_job

from .helpers import client_for, make_field

LONG = {
    "start": [0, 0],
    "target": [59, 59],
    "colony": {"ants": 200, "iterations": 1000, "patience": 0},
    "rounds": 20,
}


def test_at_most_workers_jobs_run_and_the_rest_wait_in_order(client: TestClient) -> None:
    f = make_field(client, grid=["." * 60] * 60)
    ids = [
        client.post(f"/api/fields/{f['id']}/plans", json=LONG).json()["job"]["id"] for _ in range(4)
    ]
    wait_job(client, ids[1], until=("running",))
    seen_running: set[int] = set()
    for _ in range(20):
        states = {i: client.get(f"/api/jobs/{i}").json()["state"] for i in ids}
        running = {i for i, s in states.items() if s == "running"}
        assert len(running) <= 2
        seen_running |= running
        time.sleep(0.05)
    assert seen_running == {ids[0], ids[1]}  # the two oldest; 3 and 4 wait
    client.post(f"/api/jobs/{ids[0]}/cancel")
    wait_job(client, ids[0])
    assert wait_job(client, ids[2], until=("running",))["state"] == "running"
    assert client.get(f"/api/jobs/{ids[3]}").json()["state"] == "queued"
    for i in ids:
        client.post(f"/api/jobs/{i}/cancel")


def test_progress_is_written_while_running(client: TestClient) -> None:
    f = make_field(client, grid=["." * 60] * 60)
    job_id = client.post(f"/api/fields/{f['id']}/plans", json=LONG).json()["job"]["id"]
    wait_job(client, job_id, until=("running",))
    seen = []
    deadline = time.monotonic() + 10
    while len(set(seen)) < 3 and time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{job_id}").json()
        seen.append(job["done"])
        time.sleep(0.1)
    assert len(set(seen)) >= 3 and seen == sorted(seen)
    assert job["total"] == 20_000 and job["best_length"] is not None
    client.post(f"/api/jobs/{job_id}/cancel")


def test_a_crashed_worker_fails_its_job_with_a_message(client: TestClient, settings) -> None:  # type: ignore[no-untyped-def]
    from sqlalchemy import create_engine, text

    f = make_field(client, grid=["." * 60] * 60)
    job_id = client.post(f"/api/fields/{f['id']}/plans", json=LONG).json()["job"]["id"]
    wait_job(client, job_id, until=("running",))
    engine = create_engine(settings.sqlalchemy_url)
    pid = None
    for _ in range(100):
        with engine.connect() as conn:
            pid = conn.execute(
                text("select worker_pid from job where id = :i"), {"i": job_id}
            ).scalar()
        if pid:
            break
        time.sleep(0.05)
    engine.dispose()
    assert pid and pid != os.getpid()
    # Planning gives way to the server and the rover link: the worker runs niced.
    wanted = min(os.getpriority(os.PRIO_PROCESS, 0) + 10, 19)
    for _ in range(100):
        if os.getpriority(os.PRIO_PROCESS, pid) == wanted:
            break
        time.sleep(0.02)
    assert os.getpriority(os.PRIO_PROCESS, pid) == wanted
    os.kill(pid, signal.SIGKILL)
    job = wait_job(client, job_id, timeout=10)
    assert job["state"] == "failed"
    assert job["error"] == "the worker process died (signal 9) before finishing the job"
    # The pool goes on: the next job runs.
    small = {"start": [0, 0], "target": [5, 5], "colony": {"ants": 5, "iterations": 5}}
    nxt = client.post(f"/api/fields/{f['id']}/plans", json=small).json()["job"]["id"]
    assert wait_job(client, nxt)["state"] == "done"


def test_server_sent_events_until_the_job_ends(client: TestClient) -> None:
    f = make_field(client)
    body = {
        "start": [0, 2],
        "target": [6, 11],
        "colony": {"ants": 30, "iterations": 60},
        "rounds": 3,
    }
    job_id = client.post(f"/api/fields/{f['id']}/plans", json=body).json()["job"]["id"]
    events = []
    with client.stream("GET", f"/api/jobs/{job_id}/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        name = None
        for line in stream.iter_lines():
            if line.startswith("event: "):
                name = line[7:]
            elif line.startswith("data: "):
                events.append((name, json.loads(line[6:])))
    names = [n for n, _ in events]
    assert names[-1] == "end" and set(names[:-1]) == {"progress"}
    assert events[-1][1]["state"] == "done" and events[-1][1]["done"] == 180
    done = [e["done"] for n, e in events if n == "progress"]
    assert done == sorted(done)
    # An ended job: its state once, then the end.
    again = client.get(f"/api/jobs/{job_id}/events")
    assert again.status_code == 200
    frames = [f for f in again.text.split("\n\n") if f.strip()]
    assert [f.splitlines()[0] for f in frames] == ["event: progress", "event: end"]
    assert json.loads(frames[-1].splitlines()[1][6:])["state"] == "done"


def test_a_worker_whose_job_was_claimed_again_stops_and_writes_nothing(
    client: TestClient,
) -> None:
    # What a server killed mid-job leaves: its worker still running while the restarted
    # server has claimed the job again (attempts moved on).
    from sqlalchemy import update

    from app.models import Job

    f = make_field(client, grid=["." * 60] * 60)
    plan = client.post(f"/api/fields/{f['id']}/plans", json={**LONG, "rounds": 2}).json()
    job_id = plan["job"]["id"]
    deadline = time.monotonic() + 60
    while client.get(f"/api/jobs/{job_id}").json()["done"] == 0:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    pool = client.app.state.jobs  # type: ignore[attr-defined]
    worker, attempt = pool._running[job_id]
    with client.app.state.session_factory() as s:  # type: ignore[attr-defined]
        s.execute(update(Job).where(Job.id == job_id).values(attempts=attempt + 1))
        s.commit()
    worker.join(timeout=30)
    assert not worker.is_alive()  # it noticed at its next progress report
    stalled = client.get(f"/api/jobs/{job_id}").json()
    time.sleep(0.5)
    again = client.get(f"/api/jobs/{job_id}").json()
    assert again["done"] == stalled["done"] and again["state"] == "running"
    assert client.get(f"/api/plans/{plan['id']}").json()["results"] in (None, [])


def test_a_job_over_the_time_limit_is_stopped_and_says_why(settings: Settings) -> None:
    with client_for(settings, workers=1, job_timeout_s=2.0) as c:
        f = make_field(c, grid=["." * 60] * 60)
        job = c.post(f"/api/fields/{f['id']}/plans", json=LONG).json()["job"]
        began = time.monotonic()
        done = wait_job(c, job["id"], timeout=30)
        assert done["state"] == "failed" and "longer than the 2 s limit" in done["error"]
        assert time.monotonic() - began < 10


def test_a_job_over_the_memory_limit_is_stopped_and_says_why(settings: Settings) -> None:
    # A worker holds the planner's libraries (numpy, scipy, numba): far over 5 MB.
    with client_for(settings, workers=1, job_memory_mb=5.0) as c:
        f = make_field(c, grid=["." * 60] * 60)
        job = c.post(f"/api/fields/{f['id']}/plans", json=LONG).json()["job"]
        done = wait_job(c, job["id"], timeout=30)
        assert done["state"] == "failed", done
        assert "more than the 5 MB limit (FIELDANT_JOB_MEMORY_MB)" in done["error"]
        used = float(done["error"].split("used ")[1].split(" MB")[0])
        assert used > 5
        assert c.get(f"/api/plans/{job['plan_id']}").json()["results"] in (None, [])


def _planner_kernels_loaded() -> bool:
    from planner import _kernels

    kernels = (
        _kernels.walk_colony,
        _kernels.walk_lane,
        _kernels.clip_and_weigh,
        _kernels.deposit_all,
        _kernels.deposit,
        _kernels.path_gain,
        _kernels.unwind,
    )
    return all(k.signatures for k in kernels)


def test_worker_processes_start_with_the_planner_loaded(client: TestClient) -> None:
    # The CPU pool's workers fork from the fork server the jobs fork from: what they hold
    # on arrival, before they run anything, every job's process holds (app.jobs.preload).
    assert client.app.state.cpu.run(_planner_kernels_loaded)  # type: ignore[attr-defined]
