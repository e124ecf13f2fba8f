"""Bad input of every shape gets a 4xx with a message, never a 500, and stores nothing."""

from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.config import Settings

from .helpers import client_for, make_field


@pytest.fixture(scope="module")
def client(module_settings: Settings) -> Iterator[TestClient]:
    """One app for the module: what a case stores would show in every later case."""
    with client_for(module_settings) as c:
        yield c


@pytest.fixture(scope="module")
def f(client: TestClient) -> dict[str, Any]:
    return make_field(client)


BODIES = [
    b"{not json",
    b"[]",
    b'"a string"',
    b"null",
    b'{"name": 5, "grid": "..."}',
    b'{"name": "x", "grid": [".."], "cell_size": NaN}',
    b'{"name": "x", "grid": [".."], "cell_size": Infinity}',
    b'{"name": "x", "grid": [".."], "lat": 1e999}',
    b'{"start": [1e30, 2], "target": [0, 0]}',
    b'{"start": [99999999999999999999999, 0], "target": [0, 0]}',
    b'{"start": [-1, 0], "target": [0, 0]}',
    b'{"start": "0,2", "target": [6, 11]}',
    b'{"readings": [{"sensor_id": "s", "measured_at": "2026-13-45T99:00:00Z", '
    b'"lat": 1, "lon": 1, "value": 1}]}',
    b'{"readings": []}',
    b'{"name": ""}',
]
POSTS = ["/api/fields", "/api/fields/{f}/plans", "/api/fields/{f}/readings"]


@pytest.mark.parametrize("body", BODIES)
@pytest.mark.parametrize("url", POSTS)
def test_garbage_bodies_are_4xx(
    client: TestClient, f: dict[str, Any], url: str, body: bytes
) -> None:
    r = client.post(
        url.format(f=f["id"]), content=body, headers={"Content-Type": "application/json"}
    )
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    assert r.json()["detail"]
    assert len(client.get("/api/fields").json()["items"]) == 1
    assert client.get(f"/api/fields/{f['id']}/plans").json()["items"] == []
    assert client.get(f"/api/fields/{f['id']}/readings").json()["items"] == []


@pytest.mark.parametrize(
    "url",
    [
        "/api/fields/abc",
        "/api/fields/-1",
        "/api/fields/99999999999999999999999",
        "/api/plans/1/rounds/x/export",
        "/api/plans/1/rounds/1/export?format=exe",
        "/api/fields/{f}/readings?since=yesterday",
        "/api/fields/{f}/readings?limit=0",
        "/api/jobs/0/events",
        "/api/missions/7",
    ],
)
def test_bad_urls_are_4xx(client: TestClient, f: dict[str, Any], url: str) -> None:
    r = client.get(url.format(f=f["id"]))
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    assert r.json()["detail"]
