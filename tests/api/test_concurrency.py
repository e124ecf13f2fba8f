"""Several clients writing at once: every write stored or refused with a 4xx, none lost,
never "database is locked"."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

from tests.server import Server, free_port

from .helpers import FARM


def test_forty_uploads_at_once_are_all_stored(tmp_path: Path, database_url: str) -> None:
    server = Server(
        tmp_path,
        free_port(),
        FIELDANT_DATABASE_URL=database_url,
        FIELDANT_WORKERS="2",
        FIELDANT_PROGRESS_INTERVAL_S="0.05",
        FIELDANT_DEMO_FIELD="false",
    )
    server.start()
    try:
        with server.client() as api:
            field = api.post("/api/fields", json={"name": "plot", "grid": FARM}).json()
            lat, lon = field["lat"], field["lon"]

            def csv_upload(k: int) -> httpx.Response:
                rows = "".join(
                    f"c{k}-{j},2026-06-01T08:{j % 60:02d}:00Z,{lat},{lon},0.4,drought\n"
                    for j in range(500)
                )
                body = "sensor_id,measured_at,lat,lon,value,kind\n" + rows
                return api.post(
                    f"/api/fields/{field['id']}/readings/csv",
                    files={"file": (f"r{k}.csv", body, "text/csv")},
                )

            def json_upload(k: int) -> httpx.Response:
                one = {"measured_at": "2026-06-01T09:00:00Z", "lat": lat, "lon": lon}
                batch = [{"sensor_id": f"j{k}-{j}", "value": 0.3, **one} for j in range(500)]
                return api.post(f"/api/fields/{field['id']}/readings", json={"readings": batch})

            def new_field(k: int) -> httpx.Response:
                return api.post("/api/fields", json={"name": f"plot {k}", "grid": FARM})

            # Two plans write their progress meanwhile.
            plan = {"start": [0, 2], "target": [6, 11], "colony": {"ants": 200, "iterations": 200}}
            for _ in range(2):
                assert api.post(f"/api/fields/{field['id']}/plans", json=plan).status_code == 202
            jobs = [csv_upload, json_upload, new_field, json_upload] * 10
            with ThreadPoolExecutor(max_workers=40) as pool:
                answers = list(pool.map(lambda kf: kf[1](kf[0]), enumerate(jobs)))
            statuses = sorted({r.status_code for r in answers})
            assert statuses == [201], [r.text for r in answers if r.status_code != 201][:3]
            readings = api.get(f"/api/fields/{field['id']}/readings", params={"limit": 1}).json()
            assert readings["total"] == 30 * 500
            assert len(api.get("/api/fields").json()["items"]) == 11
            assert "database is locked" not in server.log.read_text()
    finally:
        server.stop()


def test_thirty_dashboards_following_a_job_leave_the_pool_for_everyone_else(
    tmp_path: Path, database_url: str
) -> None:
    # A stream holds no database connection while it waits (the request's session closes
    # when the route returns), so followers cannot exhaust the pool (5 + 10 overflow).
    server = Server(
        tmp_path,
        free_port(),
        FIELDANT_WORKERS="1",
        FIELDANT_DEMO_FIELD="false",
        FIELDANT_DATABASE_URL=database_url,
    )
    server.start()
    try:
        with server.client() as api:
            field = api.post("/api/fields", json={"name": "plot", "grid": FARM}).json()
            plan = {"start": [0, 2], "target": [6, 11], "colony": {"ants": 200, "iterations": 300}}
            job = api.post(f"/api/fields/{field['id']}/plans", json=plan).json()["job"]

            def follow(_: int) -> list[str]:
                events = []
                with api.stream("GET", f"/api/jobs/{job['id']}/events", timeout=120) as r:
                    assert r.status_code == 200
                    for line in r.iter_lines():
                        if line.startswith("event: "):
                            events.append(line[7:])
                            if line == "event: end":
                                break
                return events

            def read(k: int) -> int:
                url = ["/api/fields", f"/api/fields/{field['id']}", f"/api/jobs/{job['id']}"]
                return api.get(url[k % 3]).status_code

            with ThreadPoolExecutor(max_workers=60) as pool:
                followers = [pool.submit(follow, k) for k in range(30)]
                reads = list(pool.map(read, range(150)))
                streams = [f.result(timeout=180) for f in followers]
            assert set(reads) == {200}
            assert all(s[-1] == "end" and "progress" in s for s in streams)
            assert "QueuePool" not in server.log.read_text()
    finally:
        server.stop()
