"""The OpenAPI document tells the truth about errors, auth and pages (the generated
client and Schemathesis check the rest end to end: tests/e2e)."""

from __future__ import annotations

from fastapi.testclient import TestClient

from .helpers import make_field

ERROR = {"$ref": "#/components/schemas/ErrorBody"}


def test_every_operation_declares_its_errors_with_the_one_error_body(client: TestClient) -> None:
    doc = client.get("/openapi.json").json()
    scheme = doc["components"]["securitySchemes"]["token"]
    assert (scheme["type"], scheme["scheme"]) == ("http", "bearer")
    assert "HTTPValidationError" not in doc["components"]["schemas"]
    # Two models of one name get module-qualified names, which generated clients trip on.
    assert not [name for name in doc["components"]["schemas"] if "__" in name]
    writes = 0
    for path, methods in doc["paths"].items():
        for method, op in methods.items():
            responses = op["responses"]
            errors = {code: r for code, r in responses.items() if code[0] in "45"}
            for code, r in errors.items():
                assert r["content"]["application/json"]["schema"] == ERROR, (method, path, code)
            if "{" in path:
                assert "404" in errors, (method, path)
            if method != "get":
                writes += 1
                assert op["security"] == [{"token": []}] and "401" in errors, (method, path)
            if "requestBody" in op:
                assert {"400", "413", "422"} <= set(errors), (method, path)
    assert writes == 24
    created = doc["paths"]["/api/fields"]["post"]["responses"]["201"]
    assert "Location" in created["headers"]
    events = doc["paths"]["/api/jobs/{job_id}/events"]["get"]["responses"]["200"]["content"]
    kinds = events["text/event-stream"]["itemSchema"]["oneOf"]
    assert [k["properties"]["event"]["const"] for k in kinds] == ["progress", "end"]


def test_numbers_are_numbers_and_times_are_iso(client: TestClient) -> None:
    r = client.post("/api/fields", json={"name": "a", "grid": ["c"], "rotation": False})
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == ["body", "rotation"]
    r = client.post("/api/fields", json={"name": "a", "grid": ["c"], "cell_size": "2"})
    assert (
        r.status_code == 422 and "cell_size: Input should be a valid number" in r.json()["detail"]
    )
    f = make_field(client)
    r = client.get(f"/api/fields/{f['id']}/readings", params={"until": "0.5"})
    assert r.status_code == 422 and "ISO 8601" in r.json()["detail"]
    one = {"sensor_id": "p", "lat": f["lat"], "lon": f["lon"], "value": 0.5}
    r = client.post(
        f"/api/fields/{f['id']}/readings", json={"readings": [{**one, "measured_at": 1e9}]}
    )
    assert r.status_code == 422 and "ISO 8601" in r.json()["detail"]
    r = client.post(
        f"/api/fields/{f['id']}/readings",
        json={"readings": [{**one, "measured_at": "2026-06-01T08:00:00+02:00"}]},
    )
    assert r.status_code == 201
    assert r.headers["location"] == f"/api/fields/{f['id']}/readings"


def test_lists_come_in_pages_that_link_to_the_next(client: TestClient) -> None:
    ids = [make_field(client, name=f"plot {k}")["id"] for k in range(5)]
    first = client.get("/api/fields", params={"limit": 2}).json()
    assert [x["id"] for x in first["items"]] == ids[:2] and first["total"] == 5
    seen = [x["id"] for x in first["items"]]
    page = first
    while page["next"]:
        page = client.get(page["next"]).json()
        seen += [x["id"] for x in page["items"]]
    assert seen == ids and page["offset"] == 4
    r = client.get("/api/fields", params={"limit": 1001})
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == ["query", "limit"]


def test_every_response_says_the_servers_own_time(client: TestClient) -> None:
    for path in ("/api/fields", "/api/nowhere", "/"):
        timing = client.get(path).headers["server-timing"]
        name, duration = timing.split(";dur=")
        assert name == "app" and 0.0 <= float(duration) < 10_000.0
