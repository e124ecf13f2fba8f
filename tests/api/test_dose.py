"""The dose follows each cell's best estimate: readings aged by the field's drying rate."""

from datetime import UTC, datetime, timedelta

import pytest
from fastapi.testclient import TestClient

from tests.waiting import wait_job

from .helpers import make_field
from .test_readings import reading

ROW = ["c" * 8]


def days_ago(days: float) -> str:
    return (datetime.now(UTC) - timedelta(days=days)).isoformat()


def rounds_of(client: TestClient, field: dict, **extra: object) -> list[dict]:
    body = {"start": [0, 0], "target": [0, 7], "spray_radius": 0, **extra}
    body["colony"] = {"ants": 5, "iterations": 3}
    plan = client.post(f"/api/fields/{field['id']}/plans", json=body)
    assert plan.status_code == 202, plan.text
    assert wait_job(client, plan.json()["job"]["id"])["state"] == "done"
    return client.get(f"/api/plans/{plan.json()['id']}").json()["results"]  # type: ignore[no-any-return]


def sprayed(round_: dict) -> dict[int, float]:
    return {s["col"]: s["litres"] for s in round_["irrigation"] if s["action"] == "spray"}


def test_a_plan_doses_readings_aged_by_the_fields_drying_rate(client: TestClient) -> None:
    f = make_field(client, grid=ROW, dry_rate_per_day=0.1)
    batch = [reading(f, 0, 3, 0.3, at=days_ago(4)), reading(f, 0, 6, 0.9, at=days_ago(0))]
    assert (
        client.post(f"/api/fields/{f['id']}/readings", json={"readings": batch}).status_code == 201
    )
    first = rounds_of(client, f)[0]
    litres = sprayed(first)
    # 1 m2 cells at 1 L/m2: 0.3 four days ago at 0.1 a day is 0.7 now; 0.9 is fresh.
    assert litres[3] == pytest.approx(0.7, abs=2e-3) and litres[6] == pytest.approx(0.9, abs=1e-3)
    # Unmeasured cells lie between the readings' mean (0.8) and their neighbours'.
    assert all(0.7 < litres[c] < 0.9 for c in (1, 2, 4, 5))
    assert first["estimated_share"] == pytest.approx(1 - 1.6 / sum(litres.values()), abs=1e-3)
    # The plan says what it assumed; a later change of the rate is the next plan's.
    client.patch(f"/api/fields/{f['id']}", json={"dry_rate_per_day": 0.0})
    assert client.get(f"/api/fields/{f['id']}").json()["dry_rate_per_day"] == 0.0
    again = sprayed(rounds_of(client, f)[0])
    assert again[3] == pytest.approx(0.3, abs=1e-3)


def test_a_field_without_readings_is_dosed_at_the_prior_and_a_cautious_quantile_more(
    client: TestClient,
) -> None:
    f = make_field(client, grid=ROW)
    plain = rounds_of(client, f)[0]
    assert plain["litres"] == pytest.approx(0.5 * plain["uniform_litres"], abs=1e-3)
    assert plain["estimated_share"] == 1.0
    cautious = rounds_of(client, f, estimate={"dose_quantile": 0.9, "prior": 0.4})[0]
    # 0.4 + 1.2816 * 0.25 (one prior observation, no reading)
    assert cautious["litres"] == pytest.approx(8 * (0.4 + 1.2816 * 0.25), abs=1e-2)
    plans = client.get(f"/api/fields/{f['id']}/plans").json()["items"]
    used = sorted(
        (p["params"]["estimate"]["dose_quantile"], p["params"]["estimate"]["prior"]) for p in plans
    )
    assert used == [(0.5, 0.5), (0.9, 0.4)]
    assert {p["params"]["estimate"]["dry_rate_per_day"] for p in plans} == {0.05}


def test_bad_estimate_settings_and_drying_rates_are_refused(client: TestClient) -> None:
    f = make_field(client, grid=ROW)
    body = {"start": [0, 0], "target": [0, 7], "estimate": {"dose_quantile": 1.0}}
    r = client.post(f"/api/fields/{f['id']}/plans", json=body)
    assert r.status_code == 422 and r.json()["errors"][0]["loc"][-1] == "dose_quantile"
    r = client.patch(f"/api/fields/{f['id']}", json={"dry_rate_per_day": -1})
    assert r.status_code == 422 and "dry_rate_per_day" in r.text
    assert client.get(f"/api/fields/{f['id']}").json()["dry_rate_per_day"] == 0.05
