"""The service as an operator runs it: `fieldant serve`, real HTTP, real worker processes."""

from __future__ import annotations

import json
import time
from pathlib import Path

import httpx
import pytest

from planner import GeoReference
from tests.server import running_server
from tests.waiting import wait_job

pytestmark = pytest.mark.slow

FIELD = "\n".join(
    [
        "~.cccccccccccccccc",
        "~.cccc###ccccccccc",
        "~.====c===========",
        "~.cccccccccccccccc",
        "~.ccccccc##ccccccc",
        "~.cccccccccccccccc",
    ]
)


def test_from_upload_to_finished_plans(tmp_path: Path) -> None:
    with running_server(tmp_path) as server, server.client() as api:
        fields = api.get("/api/fields").json()["items"]
        assert [f["name"] for f in fields] == ["Demo farm"]  # created on first start
        assert (
            httpx.post(server.url + "/api/fields", json={"name": "x", "grid": [".."]}).status_code
            == 401
        )
        up = api.post(
            "/api/fields/upload",
            files={"file": ("plot.txt", FIELD.encode())},
            data={"name": "Plot 7", "cell_size": "1.5", "lat": "45.1", "lon": "7.6"},
        )
        assert up.status_code == 201, up.text
        field = up.json()
        g = GeoReference(45.1, 7.6, 1.5)
        lat, lon = g.cell_to_latlon([3, 5], [5, 12])
        csv = "sensor_id,measured_at,lat,lon,value,kind\n" + "\n".join(
            f"probe,2026-06-01T0{k}:00:00Z,{lat[k]},{lon[k]},{20 + k},moisture" for k in range(2)
        )
        assert (
            api.post(
                f"/api/fields/{field['id']}/readings/csv", files={"file": ("r.csv", csv)}
            ).status_code
            == 201
        )
        body = {
            "start": [0, 2],
            "target": [5, 17],
            "rounds": 2,
            "colony": {"ants": 40, "iterations": 40},
        }
        plan = api.post(f"/api/fields/{field['id']}/plans", json=body)
        assert plan.status_code == 202
        plan_id, job_id = plan.json()["id"], plan.json()["job"]["id"]
        with api.stream("GET", f"/api/jobs/{job_id}/events") as events:
            last = [line for line in events.iter_lines() if line.startswith("data: ")][-1]
        assert json.loads(last[6:])["state"] == "done"
        result = api.get(f"/api/plans/{plan_id}").json()
        assert result["status"] == "done" and len(result["results"]) == 2
        assert result["results"][0]["path"][-1] == [5, 17]
        cruise = api.post(f"/api/plans/{plan_id}/rounds/1/simulate")
        assert cruise.status_code == 201
        again = api.post(f"/api/fields/{field['id']}/plans", json=body | {"rounds": 1}).json()
        wait_job(api, again["job"]["id"], until=("done",))
        first = api.get(f"/api/plans/{again['id']}").json()["results"][0]
        assert first["loss_unexplored"] == 0.5  # the recorded cruise counts


def test_a_job_survives_a_server_killed_mid_job(tmp_path: Path) -> None:
    body = {
        "start": [0, 0],
        "target": [39, 39],
        "rounds": 3,
        "colony": {"ants": 100, "iterations": 200},
    }
    with running_server(tmp_path, FIELDANT_DEMO_FIELD="false") as server, server.client() as api:
        # Uploaded: decoded in the CPU pool, whose workers must not outlive the server.
        text = "\n".join(["." * 40] * 40)
        field = api.post(
            "/api/fields/upload", data={"name": "open"}, files={"file": ("open.txt", text)}
        ).json()
        plan = api.post(f"/api/fields/{field['id']}/plans", json=body).json()
        job_id = plan["job"]["id"]
        deadline = time.monotonic() + 60
        while api.get(f"/api/jobs/{job_id}").json()["done"] == 0:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        assert server.proc is not None
        left = descendants(server.proc.pid)
        assert len(left) >= 2  # the fork server, a job worker (and the CPU pool's, if used)
        server.kill()  # SIGKILL: no shutdown hook runs
        server.start()
        # The run the restarted server starts is the only one: its progress only grows
        # (a leftover worker of the killed server stops at its next progress report).
        seen: list[int] = []
        deadline = time.monotonic() + 180
        while (job := api.get(f"/api/jobs/{job_id}").json())["state"] != "done":
            assert job["state"] in ("queued", "running") and time.monotonic() < deadline, job
            seen.append(job["done"])
            time.sleep(0.1)
        restarted = next((k for k in range(1, len(seen)) if seen[k] < seen[k - 1]), 0)
        assert seen[restarted:] == sorted(seen[restarted:]), seen
        got = api.get(f"/api/plans/{plan['id']}").json()
        assert len(got["results"]) == 3 and got["results"][2]["path"][-1] == [39, 39]
        assert [f["name"] for f in api.get("/api/fields").json()["items"]] == ["open"]
        # Nothing of the killed server lingers: its fork server and workers are gone.
        deadline = time.monotonic() + 30
        while (alive := [p for p in left if Path(f"/proc/{p}").exists()]) and (
            time.monotonic() < deadline
        ):
            time.sleep(0.2)
        assert not alive, [Path(f"/proc/{p}/cmdline").read_bytes()[:120] for p in alive]


def descendants(pid: int) -> list[int]:
    """Every process below ``pid``."""
    found, todo = [], [pid]
    while todo:
        try:
            children = Path(f"/proc/{todo.pop()}/task").glob("*/children")
            kids = [int(c) for f in children for c in f.read_text().split()]
        except OSError:
            continue
        found += kids
        todo += kids
    return found
