"""Hostile input found by probing the service from outside: each a 4xx that says what and
where, never a 500, and nothing stored."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings

from .helpers import FARM, client_for

FAR_FUTURE = "9999-12-31T23:00-05:00"  # valid ISO 8601, but year 10000 in UTC


@pytest.fixture(scope="module")
def api(module_settings: Settings) -> Iterator[TestClient]:
    with client_for(module_settings, max_upload_mb=1) as c:
        yield c


@pytest.fixture(scope="module")
def field(api: TestClient) -> dict[str, object]:
    r = api.post("/api/fields", json={"name": "plot", "grid": FARM})
    assert r.status_code == 201
    return r.json()  # type: ignore[no-any-return]


def readings_count(api: TestClient, field_id: object) -> int:
    return int(api.get(f"/api/fields/{field_id}/readings").json()["total"])


def test_times_out_of_range_in_utc_are_named(api: TestClient, field: dict[str, object]) -> None:
    fid, lat, lon = field["id"], field["lat"], field["lon"]
    one = {"sensor_id": "p1", "measured_at": FAR_FUTURE, "lat": lat, "lon": lon, "value": 0.5}
    r = api.post(f"/api/fields/{fid}/readings", json={"readings": [one]})
    assert r.status_code == 422 and "readings.0.measured_at" in r.json()["detail"]
    assert "out of range" in r.json()["detail"]
    csv = f"sensor_id,measured_at,lat,lon,value,kind\np1,{FAR_FUTURE},{lat},{lon},0.5,drought\n"
    r = api.post(f"/api/fields/{fid}/readings/csv", files={"file": ("r.csv", csv, "text/csv")})
    assert r.status_code == 422 and r.json()["detail"].startswith("line 2: measured_at")
    r = api.get(f"/api/fields/{fid}/readings", params={"since": FAR_FUTURE})
    assert r.status_code == 422 and r.json()["detail"].startswith("since:")
    assert readings_count(api, fid) == 0


def test_a_csv_field_over_the_csv_limit_names_its_line(
    api: TestClient, field: dict[str, object]
) -> None:
    good = f"p1,2026-06-01T08:00Z,{field['lat']},{field['lon']},0.5,drought\n"
    csv = "sensor_id,measured_at,lat,lon,value,kind\n" + good + "x" * 140_000 + good[2:]
    r = api.post(
        f"/api/fields/{field['id']}/readings/csv", files={"file": ("r.csv", csv, "text/csv")}
    )
    assert r.status_code == 422, r.text
    assert r.json()["detail"] == "line 3: field larger than field limit (131072)"
    assert readings_count(api, field["id"]) == 0


def test_geojson_outside_the_globe_is_refused(api: TestClient) -> None:
    ring = [[10, 95], [10.001, 95], [10.001, 95.001], [10, 95]]
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"kind": "boundary"},
                "geometry": {"type": "Polygon", "coordinates": [ring]},
            }
        ],
    }
    before = len(api.get("/api/fields").json()["items"])
    r = api.post(
        "/api/fields/upload",
        files={"file": ("f.geojson", json.dumps(doc), "application/geo+json")},
        data={"name": "north pole"},
    )
    assert r.status_code == 422 and "latitudes 95..95.001" in r.json()["detail"]
    assert len(api.get("/api/fields").json()["items"]) == before


def test_json_nested_too_deep_and_routing_errors_have_the_error_shape(api: TestClient) -> None:
    deep = "[" * 100_000 + "]" * 100_000
    r = api.post("/api/fields", content=deep, headers={"Content-Type": "application/json"})
    assert r.status_code == 400 and r.json()["type"] == "bad_request"
    r = api.get("/api/no-such-thing")
    assert r.status_code == 404
    assert r.json() == {"type": "not_found", "detail": "no API endpoint /api/no-such-thing"}
    # Every method the path takes (FastAPI has one route per method), not the first's.
    r = api.put("/api/fields")
    assert r.status_code == 405 and r.json()["type"] == "method_not_allowed"
    assert r.headers["allow"] == "GET, POST"
    r = api.delete("/api/fields/1/readings")
    assert r.status_code == 405 and r.headers["allow"] == "GET, POST"
    # "upload" is no field id: a PATCH there is refused as a method, not as a bad id.
    r = api.patch("/api/fields/upload", json={"name": "x"})
    assert r.status_code == 405 and r.headers["allow"] == "POST"
    # A non-GET on the dashboard's files.
    r = api.post("/index.html")
    assert r.status_code == 405 and r.headers["allow"] == "GET, HEAD"


def chunks(total: int, size: int = 64 * 1024) -> Iterator[bytes]:
    sent = 0
    while sent < total:
        yield b" " * min(size, total - sent)
        sent += size


def test_a_chunked_body_over_the_limit_is_refused_before_auth(
    api: TestClient, tmp_path: Path
) -> None:
    anonymous = TestClient(api.app)
    r = anonymous.post(
        "/api/fields",
        content=chunks(3 * 2**20),
        headers={"Content-Type": "application/json", "Transfer-Encoding": "chunked"},
    )
    assert r.status_code == 413 and r.json()["type"] == "too_large"
    # Under the limit, a chunked body is read as usual.
    body = json.dumps({"name": "chunked", "grid": FARM}).encode()
    r = api.post(
        "/api/fields",
        content=iter([body[:10], body[10:]]),
        headers={"Content-Type": "application/json", "Transfer-Encoding": "chunked"},
    )
    assert r.status_code == 201, r.text


def test_an_image_too_large_to_decode_is_refused_from_its_header(api: TestClient) -> None:
    import io

    from PIL import Image

    png = io.BytesIO()
    Image.new("RGB", (2049, 2049), (0, 160, 0)).save(png, format="PNG")
    assert len(png.getvalue()) < 100_000  # small on the wire, 4.2 M pixels decoded
    before = len(api.get("/api/fields").json()["items"])
    r = api.post(
        "/api/fields/upload",
        files={"file": ("big.png", png.getvalue(), "image/png")},
        data={"name": "big"},
    )
    assert r.status_code == 422 and "2049x2049 pixels, over the limit" in r.json()["detail"]
    assert len(api.get("/api/fields").json()["items"]) == before


def test_csv_rows_and_geojson_features_are_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    from app.errors import InvalidInput
    from app.services import geojson, readings

    monkeypatch.setattr(readings, "MAX_CSV_ROWS", 3)
    rows = "".join(f"p{k},2026-06-01T08:00Z,20.0,110.0,0.5,drought\n" for k in range(4))
    with pytest.raises(InvalidInput, match="line 5: the CSV has more than 3 readings"):
        readings.parse_csv("sensor_id,measured_at,lat,lon,value,kind\n" + rows)
    monkeypatch.setattr(geojson, "MAX_FEATURES", 2)
    point = {"type": "Feature", "properties": {"kind": "obstacle"}}
    point["geometry"] = {"type": "Point", "coordinates": [110.0, 20.0]}
    doc = {"type": "FeatureCollection", "features": [point] * 3}
    with pytest.raises(InvalidInput, match="3 features; at most 2"):
        geojson.rasterise(json.dumps(doc), 1.0)


def test_a_plan_beyond_the_work_limit_is_refused_before_it_is_queued(api: TestClient) -> None:
    big = api.post("/api/fields", json={"name": "big", "grid": ["." * 500] * 500}).json()
    body = {"start": [0, 0], "target": [499, 499], "rounds": 20}
    body["colony"] = {"ants": 1000, "iterations": 1000}
    r = api.post(f"/api/fields/{big['id']}/plans", json=body)
    assert r.status_code == 422 and "over the server's limit" in r.json()["detail"]
    assert api.get(f"/api/fields/{big['id']}/plans").json()["items"] == []
