"""Campaign requests refused before anything runs (driving them: tests/rover)."""

from fastapi.testclient import TestClient

from .helpers import make_field

PLAN = {"start": [0, 2], "target": [6, 11], "colony": {"ants": 5, "iterations": 3}}


def test_bad_campaigns_are_refused_before_anything_runs(client: TestClient) -> None:
    f = make_field(client)
    url = f"/api/fields/{f['id']}/campaigns"
    r = client.post(url, json={"cruises": 2, "plan": {**PLAN, "rounds": 2}})
    assert r.status_code == 422 and "one round a cruise" in r.json()["detail"]
    r = client.post(url, json={"cruises": 2, "plan": {**PLAN, "target": [2, 6]}})
    assert r.status_code == 422 and "(2, 6)" in r.json()["detail"]
    r = client.post(url, json={"cruises": 2, "plan": {"target": [6, 11]}})
    assert r.status_code == 422 and "give plan.start and plan.target" in r.json()["detail"]
    r = client.post(url, json={"cruises": 0, "plan": PLAN})
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == ["body", "cruises"]
    # A good request with no rover configured: nothing to drive.
    r = client.post(url, json={"cruises": 2, "plan": PLAN})
    assert r.status_code == 503 and "FIELDANT_ROVER_URL" in r.json()["detail"]
    assert client.get("/api/campaigns/1").status_code == 404
    assert client.get(f"/api/fields/{f['id']}/plans").json()["items"] == []
