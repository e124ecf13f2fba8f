"""Seasons through the API: a background job that simulates days on the field's map."""

from __future__ import annotations

import time
from dataclasses import asdict

import pytest
from fastapi.testclient import TestClient

from planner import ColonyParams, PlanParams, parse_text
from planner.season import SeasonParams, simulate_season
from tests.waiting import wait_job

from .helpers import FARM, make_field

SEASON = {
    "start": [0, 2],
    "target": [6, 11],
    "days": 5,
    "seed": 7,
    "colony": {"ants": 10, "iterations": 10},
}


def test_a_season_runs_as_a_job_and_gives_each_algorithm_its_days(client: TestClient) -> None:
    f = make_field(client)
    response = client.post(f"/api/fields/{f['id']}/seasons", json=SEASON)
    assert response.status_code == 202, response.text
    season = response.json()
    assert response.headers["Location"] == f"/api/seasons/{season['id']}"
    assert season["runs"] is None and season["job"]["season_id"] == season["id"]
    assert season["job"]["plan_id"] is None and season["job"]["total"] == 5 * 6
    job = wait_job(client, season["job"]["id"])
    assert job["state"] == "done", job
    season = client.get(f"/api/seasons/{season['id']}").json()
    runs = {run["algorithm"]: run for run in season["runs"]}
    # as asked (the default): FieldAnt's day and every baseline
    assert list(runs) == ["day", "uniform", "full", "none", "classic", "oracle"]
    for run in runs.values():
        assert [d["day"] for d in run["days"]] == [1, 2, 3, 4, 5]
        t = run["totals"]
        assert t["stressed_cell_days"] == sum(d["stressed"] for d in run["days"])
        assert t["litres"] == pytest.approx(sum(d["litres"] for d in run["days"]), abs=1e-3)
    assert runs["none"]["totals"]["litres"] == 0
    assert runs["full"]["totals"]["litres"] > runs["uniform"]["totals"]["litres"] > 0
    assert runs["oracle"]["totals"]["stressed_cell_days"] == 0
    assert runs["day"]["totals"]["litres"] > 0
    # The same season as the planner's own, on the field's map with the stated seed.
    colony = ColonyParams(**{**ColonyParams().__dict__, "ants": 10, "iterations": 10})
    own = simulate_season(
        parse_text("\n".join(FARM)),
        (0, 2),
        (6, 11),
        algorithm="day",
        params=SeasonParams(days=5, probes=10),
        plan_params=PlanParams(colony=colony),
        seed=7,
    )
    for got, expected in zip(runs["day"]["days"], own, strict=True):
        assert got == pytest.approx(asdict(expected))
    listed = client.get(f"/api/fields/{f['id']}/seasons").json()
    assert [s["id"] for s in listed] == [season["id"]] and listed[0]["runs"] is not None


def test_a_long_season_reports_days_and_can_be_cancelled(client: TestClient) -> None:
    f = make_field(client, grid=["." * 40] * 40)
    body = {
        "start": [0, 0],
        "target": [39, 39],
        "days": 365,
        "algorithms": ["classic", "bayes"],
        "colony": {"ants": 50, "iterations": 100, "patience": 0},
    }
    season = client.post(f"/api/fields/{f['id']}/seasons", json=body).json()
    assert 0 <= season["seed"]  # a random one, reported
    job_id = season["job"]["id"]
    wait_job(client, job_id, until=("running",))
    wait_job_done_at_least(client, job_id, 2)
    assert client.post(f"/api/jobs/{job_id}/cancel").status_code == 200
    job = wait_job(client, job_id)
    assert job["state"] == "cancelled" and 2 <= job["done"] < job["total"] == 730
    assert client.get(f"/api/seasons/{season['id']}").json()["runs"] is None


def wait_job_done_at_least(client: TestClient, job_id: int, days: int) -> None:
    deadline = time.monotonic() + 60
    while client.get(f"/api/jobs/{job_id}").json()["done"] < days:
        assert time.monotonic() < deadline, "no simulated day done in 60 s"
        time.sleep(0.05)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"start": [0, 0]}, "start (0, 0) is on water"),
        ({"target": [99, 0]}, "target (99, 0) is outside the 7x12 grid"),
        ({"algorithms": ["bayes", "bayes"]}, "name each algorithm once"),
        ({"algorithms": ["greedy"]}, "algorithms"),
        ({"days": 0}, "days"),
        ({"target": [0, 2]}, "start and target are the same cell"),
    ],
)
def test_a_bad_season_is_a_422_that_says_what(
    client: TestClient, change: dict[str, object], words: str
) -> None:
    f = make_field(client)
    response = client.post(f"/api/fields/{f['id']}/seasons", json={**SEASON, **change})
    assert response.status_code == 422, response.text
    assert words in response.text
    assert client.get(f"/api/fields/{f['id']}/seasons").json() == []  # nothing stored


def test_a_season_of_a_field_that_does_not_exist_is_a_404(client: TestClient) -> None:
    assert client.post("/api/fields/999/seasons", json=SEASON).status_code == 404
    assert client.get("/api/seasons/999").status_code == 404


def test_fixed_probes_reach_the_simulation(client: TestClient) -> None:
    f = make_field(client)
    runs = []
    for probes in (0, 30):
        body = {**SEASON, "days": 3, "algorithms": ["bayes"], "probes": probes}
        season = client.post(f"/api/fields/{f['id']}/seasons", json=body).json()
        assert season["probes"] == probes
        assert wait_job(client, season["job"]["id"])["state"] == "done"
        runs.append(client.get(f"/api/seasons/{season['id']}").json()["runs"][0]["days"])
    assert [d["litres"] for d in runs[0]] != [d["litres"] for d in runs[1]]


def test_a_season_driven_by_the_simulated_rover(client: TestClient) -> None:
    f = make_field(client)
    body = {**SEASON, "days": 2, "algorithms": ["bayes"], "rover": "sim"}
    season = client.post(f"/api/fields/{f['id']}/seasons", json=body).json()
    assert season["rover"] == "sim"
    assert wait_job(client, season["job"]["id"], timeout=120)["state"] == "done"
    (run,) = client.get(f"/api/seasons/{season['id']}").json()["runs"]
    planned = client.post(f"/api/fields/{f['id']}/seasons", json={**body, "rover": "none"}).json()
    assert wait_job(client, planned["job"]["id"])["state"] == "done"
    (plan_run,) = client.get(f"/api/seasons/{planned['id']}").json()["runs"]
    assert run["totals"]["litres"] > 0 and run["totals"]["km"] > 0
    assert run["days"] != plan_run["days"]  # driven, not the plan's own numbers
