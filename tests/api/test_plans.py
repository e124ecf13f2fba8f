import json
import os
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from planner import GeoReference
from tests.test_cli import fieldant
from tests.waiting import wait_job

from .helpers import FARM, make_field, small_plan


def submit(client: TestClient, field_id: int, **extra: object) -> dict:
    r = client.post(f"/api/fields/{field_id}/plans", json=small_plan(**extra))
    assert r.status_code == 202, r.text
    return r.json()


def test_plan_runs_in_the_background_and_reports_every_round(client: TestClient) -> None:
    f = make_field(client)
    plan = submit(client, f["id"], rounds=2, seed=7)
    assert plan["status"] in ("queued", "running") and plan["job"]["total"] == 30
    job = wait_job(client, plan["job"]["id"])
    assert job["state"] == "done" and job["done"] == job["total"] == 30
    assert job["best_length"] > 0 and job["error"] is None
    got = client.get(f"/api/plans/{plan['id']}").json()
    assert got["status"] == "done" and got["seed"] == 7 and len(got["results"]) == 2
    r1, r2 = got["results"]
    assert r1["path"][0] == [0, 2] and r1["path"][-1] == [6, 11]
    assert r1["ratio"] >= 1.0 and abs(r1["length_m"] - r1["length"]) < 1e-3  # 1 m cells
    # Round 1 has nothing to gather: it ends once its best is the shortest route.
    ran = len(r1["convergence"])
    assert ran == 15 or (ran < 15 and r1["ratio"] == pytest.approx(1.0))
    assert [p["iteration"] for p in r1["convergence"]] == list(range(1, ran + 1))
    assert len(r2["convergence"]) == 15 and 1 <= r1["iterations_to_converge"] <= ran
    assert r1["weights"] == [0.5, 0.5, 0.0, 0.0] and r2["weights"] == [0.25, 0.25, 0.1, 0.4]
    assert r1["total_coverage"] <= r2["total_coverage"]
    # lat/lon of the path are the cell centres of the field's geo-reference.
    g = GeoReference(f["lat"], f["lon"], f["cell_size"], f["rotation"])
    path = np.array(r1["path"])
    lat, lon = g.cell_to_latlon(path[:, 0], path[:, 1])
    np.testing.assert_allclose(np.array(r1["latlon"]), np.stack([lat, lon], 1), atol=1e-7)
    # The irrigation plan covers the path in order and accounts for every litre.
    steps = r1["irrigation"]
    sprayed = [[s["row"], s["col"]] for s in steps if s["action"] == "spray"]
    assert sprayed[0] == [0, 2] and sprayed[-1] == [6, 11]
    assert abs(sum(s["litres"] for s in steps) - r1["litres"]) < 1e-3
    # The rover's flow and stops deliver each step's litres at its cruise speed and pump.
    pump, speed = got["params"]["pump_l_per_s"], got["params"]["speed"]
    for prev, s in zip(steps, steps[1:], strict=False):
        crossing = (s["metres"] - prev["metres"]) / speed
        if s["action"] == "spray" and s["litres"] > 0:
            delivered = pump * (s["flow"] * crossing + s["dwell"])
            assert abs(delivered - s["litres"]) < 1e-3 and 0 <= s["flow"] <= 1
    assert r1["drive"]["metres"] >= r1["length_m"] * 0.9 and r1["drive"]["seconds"] > 0
    # The target (6, 11) is the field's corner: half a metre to two edges, no turning circle.
    assert r1["drive"]["cramped_end"] is True and 0.3 < r1["drive"]["end_room_m"] < 0.6
    listed = client.get(f"/api/fields/{f['id']}/plans").json()["items"]
    assert [p["id"] for p in listed] == [plan["id"]] and listed[0]["results"] is None


def test_bad_plans_are_refused_before_any_job(client: TestClient) -> None:
    f = make_field(client)
    cases = [
        ({"start": [2, 4]}, 422, "start (2, 4) is on obstacle"),
        ({"start": [0, 0]}, 422, "start (0, 0) is on water"),
        ({"target": [7, 0]}, 422, "target (7, 0) is outside the 7x12 grid"),
        ({"colony": {"ants": 0}}, 422, "colony.ants: Input should be greater than or equal to 1"),
        ({"colony": {"rho": 2}}, 422, "colony.rho"),
        ({"rounds": 50}, 422, "rounds"),
        ({"algorithm": "greedy"}, 422, "algorithm"),
        ({"speed": 3}, 422, "speed"),
        ({"target": [0, 2]}, 422, "start and target are the same cell (0, 2)"),
    ]
    for change, code, message in cases:
        r = client.post(f"/api/fields/{f['id']}/plans", json=small_plan(**change))
        assert r.status_code == code and message in r.json()["detail"], (change, r.json())
    walled = make_field(client, grid=["..#..", "..#..", "..#.."])
    r = client.post(f"/api/fields/{walled['id']}/plans", json={"start": [0, 0], "target": [2, 4]})
    assert r.status_code == 422 and r.json()["type"] == "no_path"
    assert "target (2, 4) cannot be reached from start (0, 0)" in r.json()["detail"]
    assert client.get(f"/api/fields/{f['id']}/plans").json()["items"] == []


def test_cancel_running_and_queued_jobs(client: TestClient) -> None:
    f = make_field(client, grid=["." * 60] * 60)
    long = {
        "start": [0, 0],
        "target": [59, 59],
        "colony": {"ants": 200, "iterations": 1000},
        "rounds": 20,
    }
    jobs = [
        client.post(f"/api/fields/{f['id']}/plans", json=long).json()["job"]["id"] for _ in range(3)
    ]
    running = wait_job(client, jobs[0], until=("running",))
    assert running["state"] == "running"
    # Two workers: the third job waits in the queue and is cancelled on the spot.
    queued = client.post(f"/api/jobs/{jobs[2]}/cancel")
    assert queued.status_code == 200 and queued.json()["state"] == "cancelled"
    wait_job(client, jobs[0], until=("running",))
    deadline_job = wait_job
    r = client.post(f"/api/jobs/{jobs[0]}/cancel")
    assert r.status_code == 200
    done = deadline_job(client, jobs[0], timeout=20)
    assert done["state"] == "cancelled" and "cancelled after iteration" in done["error"]
    assert done["done"] < done["total"]
    client.post(f"/api/jobs/{jobs[1]}/cancel")
    assert wait_job(client, jobs[1], timeout=20)["state"] == "cancelled"
    again = client.post(f"/api/jobs/{jobs[0]}/cancel")
    assert again.status_code == 409 and "already ended (cancelled)" in again.json()["detail"]


def test_simulated_cruise_feeds_the_next_plan(client: TestClient) -> None:
    f = make_field(client)
    first = submit(client, f["id"], seed=1)
    wait_job(client, first["job"]["id"])
    r = client.post(f"/api/plans/{first['id']}/rounds/1/simulate")
    assert r.status_code == 201, r.text
    cruise = r.json()
    assert cruise["mode"] == "simulated" and cruise["round"] == 1 and cruise["status"] == "complete"
    result = client.get(f"/api/plans/{first['id']}").json()["results"][0]
    assert cruise["path"] == result["path"] and cruise["readings_taken"] == len(result["path"])
    assert [0, 2] in cruise["irrigated"] and [1, 3] in cruise["irrigated"]
    readings = client.get(
        f"/api/fields/{f['id']}/readings", params={"sensor_id": "rover-sim"}
    ).json()["items"]
    assert len(readings) == len(result["path"])
    assert {(x["row"], x["col"]) for x in readings} == {tuple(c) for c in result["path"]}
    assert [c["id"] for c in client.get(f"/api/fields/{f['id']}/cruises").json()["items"]] == [
        cruise["id"]
    ]
    # The next plan starts from that history: round 1 explores, with the decayed loss.
    second = submit(client, f["id"], seed=2)
    wait_job(client, second["job"]["id"])
    nxt = client.get(f"/api/plans/{second['id']}").json()["results"][0]
    assert nxt["weights"] == [0.25, 0.25, 0.1, 0.4] and nxt["loss_unexplored"] == 0.5
    assert nxt["total_coverage"] > nxt["coverage"]  # the history counts towards the total


def test_simulate_errors(client: TestClient) -> None:
    f = make_field(client)
    plan = submit(client, f["id"], colony={"ants": 200, "iterations": 1000}, rounds=20)
    early = client.post(f"/api/plans/{plan['id']}/rounds/1/simulate")
    assert early.status_code == 409 and "has no results yet" in early.json()["detail"]
    client.post(f"/api/jobs/{plan['job']['id']}/cancel")
    wait_job(client, plan["job"]["id"])
    r = client.post(f"/api/plans/{plan['id']}/rounds/21/simulate")
    assert r.status_code == 404 and "rounds 1..20, not 21" in r.json()["detail"]
    assert client.get(f"/api/fields/{f['id']}/cruises").json()["items"] == []


@pytest.mark.skipif(
    os.environ.get("FIELDANT_TEST_DATABASE") == "postgres",
    reason="compares the CLI (no database) with the service: once, on SQLite, is enough",
)
def test_the_cli_and_the_service_plan_the_same_field_alike(
    client: TestClient, tmp_path: Path
) -> None:
    """Same map, request and seed: the same routes and water in both, round 2 included
    (the CLI gives later rounds simulated readings only with --simulate-readings)."""
    f = make_field(client)
    request = {"start": [0, 2], "target": [6, 11], "rounds": 2, "seed": 3}
    colony = {"ants": 20, "iterations": 15}
    plan = client.post(f"/api/fields/{f['id']}/plans", json={**request, "colony": colony})
    wait_job(client, plan.json()["job"]["id"])
    served = client.get(f"/api/plans/{plan.json()['id']}").json()["results"]
    (tmp_path / "farm.txt").write_text("\n".join(FARM))
    args = ["plan", str(tmp_path / "farm.txt"), "--start", "0,2", "--target", "6,11"]
    args += ["--rounds", "2", "--seed", "3", "--ants", "20", "--iterations", "15", "--json"]
    cli = json.loads(fieldant(*args).stdout)["results"]
    keys = ("path", "length", "litres", "water_saved", "refills", "coverage")
    assert [{k: r[k] for k in keys} for r in served] == [{k: r[k] for k in keys} for r in cli]
    # With a simulated sensor, round 2 knows what round 1 read: it waters some cells at
    # their measured drought, where a plan made before anything is driven estimates every
    # cell. (Its litres are not nearer the soil's need on the whole: measured over seeds
    # 0-7, 9.6 % off against 8.9 %, as round 2 goes where round 1 read nothing.)
    farm = ["plan", "farm", "--rounds", "2", "--ants", "20", "--iterations", "10", "--seed", "0"]
    farm.append("--json")
    known = json.loads(fieldant(*farm).stdout)["results"]
    simulated = json.loads(fieldant(*farm, "--simulate-readings").stdout)["results"]
    assert simulated[0] == {**known[0], "seconds": simulated[0]["seconds"]}
    assert known[1]["estimated_share"] == 1.0 > simulated[1]["estimated_share"] > 0


def test_a_finished_plan_read_again_is_the_same_and_a_new_one_is_its_own(
    client: TestClient,
) -> None:
    # A finished plan's body is kept between reads; a plan that gets a deleted plan's id
    # (SQLite reuses the highest rowid) must not be served the old one's.
    first = make_field(client)
    old = submit(client, first["id"])
    wait_job(client, old["job"]["id"])
    body = client.get(f"/api/plans/{old['id']}").json()
    assert client.get(f"/api/plans/{old['id']}").json() == body
    assert client.delete(f"/api/fields/{first['id']}?confirm=true").status_code == 204
    other = make_field(client)
    new = submit(client, other["id"], start=[6, 11], target=[0, 2])
    wait_job(client, new["job"]["id"])
    served = client.get(f"/api/plans/{new['id']}").json()
    assert served["field_id"] == other["id"] and served["start"] == [6, 11]
    assert served["results"][0]["path"][0] == [6, 11]


def test_continuing_rounds_come_back_or_drive_back(client: TestClient) -> None:
    f = make_field(client)
    results = {}
    for how in ("alternate", "return"):
        body = small_plan(rounds=2, continuation=how, seed=2)
        plan = client.post(f"/api/fields/{f['id']}/plans", json=body).json()
        wait_job(client, plan["job"]["id"])
        results[how] = client.get(f"/api/plans/{plan['id']}").json()
        assert results[how]["params"]["continuation"] == how
    back = results["alternate"]["results"][1]
    assert back["path"][0] == [6, 11] and back["path"][-1] == [0, 2]
    home = results["return"]["results"][0]["irrigation"]
    assert [home[-1]["row"], home[-1]["col"]] == [0, 2] and home[-1]["action"] == "return"


def test_a_plan_without_ends_drives_from_the_fields_s_to_its_t(client: TestClient) -> None:
    marked = make_field(client, grid=["S.cccc", "..cccc", "..cccT"])
    r = client.post(
        f"/api/fields/{marked['id']}/plans", json={"colony": {"ants": 10, "iterations": 5}}
    )
    assert r.status_code == 202, r.text
    assert (r.json()["start"], r.json()["target"]) == ([0, 0], [2, 5])
    one = client.post(
        f"/api/fields/{marked['id']}/plans",
        json={"target": [0, 5], "colony": {"ants": 10, "iterations": 5}},
    ).json()
    assert (one["start"], one["target"]) == ([0, 0], [0, 5])  # the given end wins
    bare = make_field(client)
    r = client.post(f"/api/fields/{bare['id']}/plans", json={"target": [6, 11]})
    assert r.status_code == 422
    assert f"start: none given, and field {bare['id']}'s map marks no S" in r.json()["detail"]
    assert client.get(f"/api/fields/{bare['id']}/plans").json()["items"] == []
