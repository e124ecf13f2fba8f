import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from PIL import Image

from app.config import Settings
from app.main import create_app
from planner import TERRAIN_COLOURS, GeoReference
from tests.waiting import wait_job

from .helpers import FARM, TOKEN, client_for, make_field
from .test_plans import submit


def field_count(client: TestClient) -> int:
    return len(client.get("/api/fields").json()["items"])


def test_create_list_read_rename(client: TestClient) -> None:
    created = make_field(client, lat=52.0, lon=5.0, rotation=10.0)
    assert created["rows"] == 7 and created["cols"] == 12
    assert created["grid"] == FARM
    assert created["counts"]["water"] == 7 and created["counts"]["obstacle"] == 4
    listed = client.get("/api/fields").json()["items"]
    assert [f["id"] for f in listed] == [created["id"]]
    assert "grid" not in listed[0]
    got = client.get(f"/api/fields/{created['id']}").json()
    assert got["lat"] == 52.0 and got["rotation"] == 10.0
    renamed = client.patch(f"/api/fields/{created['id']}", json={"name": "South plot"})
    assert renamed.status_code == 200 and renamed.json()["name"] == "South plot"
    assert client.get(f"/api/fields/{created['id']}").json()["name"] == "South plot"


def test_upload_text_json_and_png(client: TestClient) -> None:
    text = client.post(
        "/api/fields/upload",
        files={"file": ("plot.txt", "\n".join(FARM).encode())},
        data={"name": "text", "cell_size": "2.5"},
    )
    assert text.status_code == 201, text.text
    assert text.json()["cell_size"] == 2.5 and text.json()["grid"] == FARM

    doc = json.dumps({"grid": ["..c", "c#."]}).encode()
    as_json = client.post("/api/fields/upload", files={"file": ("g.json", doc)}, data={"name": "j"})
    assert as_json.status_code == 201 and as_json.json()["grid"] == ["..c", "c#."]

    classes = np.array([[4, 2], [0, 3]])
    pixels = TERRAIN_COLOURS[classes.repeat(10, 0).repeat(10, 1)].astype(np.uint8)
    png = io.BytesIO()
    Image.fromarray(pixels, "RGB").save(png, format="PNG")
    image = client.post(
        "/api/fields/upload",
        files={"file": ("map.png", png.getvalue(), "image/png")},
        data={"name": "photo", "rows": "2", "cols": "2"},
    )
    assert image.status_code == 201, image.text
    assert image.json()["grid"] == [".c", "#~"]


def test_upload_geojson_is_rasterised(client: TestClient) -> None:
    # A 40 m x 20 m boundary at 5 m cells: 4 rows x 8 cols; crop in the west half,
    # a pond in the north-east corner.
    lat0, lon0 = 20.0, 110.0
    dlat = 1 / 111_000  # about 1 m of latitude
    dlon = 1 / (111_320 * np.cos(np.radians(lat0)))

    def box(x0: float, y0: float, x1: float, y1: float) -> dict:
        ring = [
            [lon0 + x0 * dlon, lat0 - y0 * dlat],
            [lon0 + x1 * dlon, lat0 - y0 * dlat],
            [lon0 + x1 * dlon, lat0 - y1 * dlat],
            [lon0 + x0 * dlon, lat0 - y1 * dlat],
        ]
        return {"type": "Polygon", "coordinates": [[*ring, ring[0]]]}

    doc = {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "properties": {"kind": "boundary"}, "geometry": box(0, 0, 40, 20)},
            {"type": "Feature", "properties": {"kind": "crop"}, "geometry": box(0, 0, 20, 20)},
            {"type": "Feature", "properties": {"kind": "water"}, "geometry": box(30, 0, 40, 10)},
        ],
    }
    r = client.post(
        "/api/fields/upload",
        files={"file": ("farm.geojson", json.dumps(doc).encode())},
        data={"name": "geo", "cell_size": "5"},
    )
    assert r.status_code == 201, r.text
    body = r.json()
    assert (body["rows"], body["cols"]) == (4, 8)
    assert body["grid"] == ["cccc..~~", "cccc..~~", "cccc....", "cccc...."]
    assert abs(body["lat"] - lat0) < 1e-6 and abs(body["lon"] - lon0) < 1e-6


def test_map_png(client: TestClient) -> None:
    f = make_field(client)
    r = client.get(f"/api/fields/{f['id']}/map.png")
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    image = Image.open(io.BytesIO(r.content)).convert("RGB")
    k = image.width // 12
    assert image.getpixel((0, 0)) == tuple(TERRAIN_COLOURS[3])  # water at (0, 0)
    assert image.getpixel((4 * k + 1, 2 * k + 1)) == tuple(TERRAIN_COLOURS[0])  # obstacle (2, 4)


def test_delete_needs_confirmation_and_takes_the_history(client: TestClient) -> None:
    f = make_field(client)
    refused = client.delete(f"/api/fields/{f['id']}")
    assert refused.status_code == 409 and "?confirm=true" in refused.json()["detail"]
    assert field_count(client) == 1
    assert client.delete(f"/api/fields/{f['id']}?confirm=true").status_code == 204
    assert client.get(f"/api/fields/{f['id']}").status_code == 404
    assert field_count(client) == 0


def test_bad_maps_are_422_with_the_place_and_store_nothing(client: TestClient) -> None:
    cases = [
        ({"file": ("m.txt", b"..x\n...")}, "unknown character 'x' at line 1, column 3"),
        ({"file": ("m.txt", b"...\n..")}, "line 2 has 2 cells, expected 3"),
        ({"file": ("m.png", b"\x89PNG\r\n\x1a\n\x00\x00")}, "not a readable image"),
        ({"file": ("m.txt", b"")}, "is empty"),
        ({"file": ("m.txt", b"###\n~~~")}, "no cell a rover can drive on"),
        ({"file": ("m.geojson", b'{"type": "FeatureCollection", "features": []}')}, "no features"),
        (
            {"file": ("m.geojson", b'{"type": "FeatureCollection", "features": [7]}')},
            "features[0]: a feature must be an object",
        ),
        (
            {
                "file": (
                    "m.geojson",
                    b'{"type": "FeatureCollection", "features": [{"properties": '
                    b'{"kind": "crop"}, "geometry": {"type": "Polygon", "coordinates": [[1]]}}]}',
                )
            },
            "features[0]: not a valid geometry",
        ),
    ]
    for files, message in cases:
        r = client.post("/api/fields/upload", files=files, data={"name": "bad"})
        assert r.status_code == 422, (message, r.text)
        assert message in r.json()["detail"], r.json()
    r = client.post("/api/fields", json={"name": "bad", "grid": ["..", ".q"]})
    assert (
        r.status_code == 422
        and "grid: unknown character 'q' at line 2, column 2" in r.json()["detail"]
    )
    r = client.post("/api/fields", json={"name": "x", "grid": [".."], "wilting_point": 40})
    assert (
        r.status_code == 422
        and "wilting_point (40.0) must be below field_capacity" in r.json()["detail"]
    )
    r = client.post("/api/fields", json={"name": "x", "grid": [".."], "cell_size": -1})
    assert r.status_code == 422 and r.json()["detail"].startswith("cell_size:")
    r = client.post("/api/fields", json={"name": "x", "grid": [".."], "colour": "red"})
    assert r.status_code == 422 and "colour" in r.json()["detail"]
    assert field_count(client) == 0


def test_upload_limit(settings: Settings) -> None:
    small = settings.model_copy(update={"max_upload_mb": 0.001})
    with TestClient(create_app(small)) as c:
        c.headers["Authorization"] = f"Bearer {TOKEN}"
        r = c.post(
            "/api/fields/upload", files={"file": ("big.txt", b"." * 5000)}, data={"name": "b"}
        )
        assert r.status_code == 413 and "larger than the 0.001 MB limit" in r.json()["detail"]
        # Any body declared over the limit (plus room for form fields) is refused unread.
        body = b"{" + b" " * 200_000 + b"}"
        r = c.post("/api/fields", content=body, headers={"Content-Type": "application/json"})
        assert r.status_code == 413 and "over the" in r.json()["detail"]
        assert c.get("/api/fields").json()["items"] == []


def test_writes_need_the_token_reads_do_not(client: TestClient) -> None:
    f = make_field(client)
    anonymous = TestClient(client.app)
    r = anonymous.post("/api/fields", json={"name": "x", "grid": [".."]})
    assert r.status_code == 401 and "Bearer" in r.json()["detail"]
    r = anonymous.post(
        "/api/fields", json={"name": "x", "grid": [".."]}, headers={"Authorization": "Bearer nope"}
    )
    assert r.status_code == 401
    assert anonymous.get(f"/api/fields/{f['id']}").status_code == 200
    assert anonymous.delete(f"/api/fields/{f['id']}?confirm=true").status_code == 401
    assert field_count(client) == 1


def test_a_non_ascii_authorization_header_is_a_401(client: TestClient) -> None:
    anonymous = TestClient(client.app)
    r = anonymous.post(
        "/api/fields",
        json={"name": "x", "grid": [".."]},
        headers={"Authorization": "Bearer caf\u00e9".encode("latin-1")},  # type: ignore[dict-item]
    )
    assert r.status_code == 401 and field_count(client) == 0


def test_a_blank_or_unreadable_token_stops_the_server_from_starting(tmp_path: Path) -> None:
    from app.serve import TokenError, ensure_token

    (tmp_path / "api-token").write_text("  \n")
    with pytest.raises(TokenError, match="api-token is empty"):
        ensure_token(Settings(data_dir=tmp_path))
    with pytest.raises(TokenError, match="FIELDANT_API_TOKEN is empty"):
        ensure_token(Settings(data_dir=tmp_path, api_token=" "))
    (tmp_path / "api-token").write_bytes(b"\xff\xfe")
    with pytest.raises(TokenError, match="cannot read"):
        ensure_token(Settings(data_dir=tmp_path))
    # And an app without a token refuses to start rather than open its doors.
    with pytest.raises(RuntimeError, match="no API token"):
        with TestClient(create_app(Settings(data_dir=tmp_path, demo_field=False))):
            pass
    assert not (tmp_path / "fieldant.db").exists()


def test_a_write_is_committed_before_its_response_is_sent(settings: Settings) -> None:
    # Otherwise a client that reads right after a write can get a 404.
    from sqlalchemy import event
    from sqlalchemy.orm import Session

    order: list[str] = []
    app = create_app(settings)

    async def watched(scope: Any, receive: Any, send: Any) -> None:
        async def tell(message: Any) -> None:
            if message["type"] == "http.response.start":
                order.append("response")
            await send(message)

        await app(scope, receive, tell)

    def committed(session: Session) -> None:
        order.append("commit")

    event.listen(Session, "after_commit", committed)
    try:
        with TestClient(watched) as c:  # type: ignore[arg-type]
            order.clear()
            body = {"name": "North plot", "grid": FARM}
            r = c.post("/api/fields", json=body, headers={"Authorization": f"Bearer {TOKEN}"})
            assert r.status_code == 201
    finally:
        event.remove(Session, "after_commit", committed)
    assert order.index("commit") < order.index("response")


def test_unknown_ids_are_404(client: TestClient) -> None:
    for url in ("/api/fields/99", "/api/plans/99", "/api/jobs/99", "/api/fields/99/readings"):
        r = client.get(url)
        assert r.status_code == 404 and "99 does not exist" in r.json()["detail"]


def test_a_fields_locator_places_points_as_its_geo_reference_does(client: TestClient) -> None:
    """The dashboard places the rover with the field's linear locator: across a rotated
    750 x 1000 m field at 61.5 degrees north it agrees with the projection to 6 cm."""
    body = {"name": "big", "grid": ["c" * 400] * 300, "cell_size": 2.5, "rotation": 33.0}
    f = client.post("/api/fields", json={**body, "lat": 61.5, "lon": 24.0}).json()
    loc = f["locator"]
    g = GeoReference(f["lat"], f["lon"], f["cell_size"], f["rotation"])
    rows, cols = (a.ravel() for a in np.meshgrid([0.0, 150, 299.9], [0.0, 200, 399.9]))
    lat, lon = g.cell_to_latlon(rows - 0.5, cols - 0.5)
    dlat, dlon = lat - loc["lat0"], lon - loc["lon0"]
    row = loc["row0"] + loc["drow_dlat"] * dlat + loc["drow_dlon"] * dlon
    col = loc["col0"] + loc["dcol_dlat"] * dlat + loc["dcol_dlon"] * dlon
    metres = np.hypot(row - rows, col - cols) * f["cell_size"]
    assert metres.max() < 0.06, metres
    assert metres[4] < 0.001  # exact at the centre (150, 200)


def test_a_map_files_start_and_target_come_with_the_field(client: TestClient) -> None:
    marked = ["~.Sccc", "~.cccT"]
    got = make_field(client, grid=marked)
    assert got["start"] == [0, 2] and got["target"] == [1, 5]
    assert got["grid"] == marked  # S and T stay in the map, ground underneath
    assert got["counts"]["ground"] == 4 and got["counts"]["crop"] == 6
    plain = make_field(client)
    assert plain["start"] is None and plain["target"] is None
    # A field at the API's default corner says so: the dashboard flags it.
    assert plain["located"] is False and make_field(client, lat=52.0, lon=5.0)["located"] is True
    placed = client.patch(f"/api/fields/{plain['id']}", json={"lat": 52.0, "lon": 5.0}).json()
    assert placed["located"] is True and placed["revision"] == 2


def test_correcting_a_field_keeps_its_history_and_places_readings_again(
    client: TestClient,
) -> None:
    from .test_readings import reading

    f = make_field(client, lat=52.0, lon=5.0)
    batch = [reading(f, 3, 4, 0.4), reading(f, 5, 8, 25.0, kind="moisture", sensor="m")]
    assert (
        client.post(f"/api/fields/{f['id']}/readings", json={"readings": batch}).status_code == 201
    )
    plan = submit(client, f["id"])
    wait_job(client, plan["job"]["id"])
    history = client.get(f"/api/plans/{plan['id']}").json()["params"]["history"]
    assert history["field_revision"] == 1 and history["readings"] == 2
    assert f["revision"] == 1

    # The corner was a cell's width too far east: the sensors sit one cell further east.
    # (Cell coordinates count from cell centres: the corner is at -0.5, one cell west -1.5.)
    east = GeoReference(52.0, 5.0, 1.0, 0.0).cell_to_latlon([-0.5], [-1.5])
    fixed = client.patch(f"/api/fields/{f['id']}", json={"lon": float(east[1][0])})
    assert fixed.status_code == 200, fixed.text
    assert fixed.json()["revision"] == 2 and fixed.json()["grid"] == FARM
    cells = {r["sensor_id"]: (r["row"], r["col"]) for r in readings_of(client, f["id"])}
    assert cells == {"s1": (3, 5), "m": (5, 9)}
    # New soil values convert the moisture reading again: (30 - 25) / (30 - 10) = 0.25.
    soil = client.patch(f"/api/fields/{f['id']}", json={"field_capacity": 30, "wilting_point": 10})
    assert soil.status_code == 200 and soil.json()["revision"] == 3
    moisture = [r for r in readings_of(client, f["id"]) if r["sensor_id"] == "m"]
    assert moisture[0]["drought"] == pytest.approx(0.25)
    # Renaming changes nothing plans depend on.
    assert client.patch(f"/api/fields/{f['id']}", json={"name": "N"}).json()["revision"] == 3
    # The plan made before says which revision it was for, and cannot be uploaded.
    preview = client.get(f"/api/plans/{plan['id']}/rounds/1/mission/preview")
    assert preview.status_code == 409 and "plan again" in preview.json()["detail"]


def test_a_correction_that_would_lose_readings_changes_nothing(client: TestClient) -> None:
    from .test_readings import reading

    f = make_field(client, lat=52.0, lon=5.0)
    batch = [reading(f, 6, 11, 0.4, sensor="corner")]
    assert (
        client.post(f"/api/fields/{f['id']}/readings", json={"readings": batch}).status_code == 201
    )
    smaller = client.patch(f"/api/fields/{f['id']}", json={"cell_size": 0.5, "name": "x"})
    assert smaller.status_code == 409 and "'corner'" in smaller.json()["detail"]
    after = client.get(f"/api/fields/{f['id']}").json()
    assert after["cell_size"] == 1.0 and after["name"] == "North plot" and after["revision"] == 1
    assert [(r["row"], r["col"]) for r in readings_of(client, f["id"])] == [(6, 11)]
    bad = client.patch(f"/api/fields/{f['id']}", json={"wilting_point": 40})
    assert bad.status_code == 422 and "below field_capacity" in bad.json()["detail"]


def readings_of(client: TestClient, field_id: int) -> list[dict[str, Any]]:
    items: list[dict[str, Any]] = client.get(f"/api/fields/{field_id}/readings").json()["items"]
    return items


def test_no_basemap_tiles_unless_configured(client: TestClient, settings: Settings) -> None:
    assert client.get("/api/config").json() == {"tile_url": "", "tile_attribution": ""}
    url = "https://tiles.example/{z}/{x}/{y}.png"
    with client_for(settings, tile_url=url, tile_attribution="(c) them") as other:
        assert other.get("/api/config").json() == {"tile_url": url, "tile_attribution": "(c) them"}
    with pytest.raises(ValueError, match="tile_url"):
        Settings(tile_url="https://tiles.example/map.png")  # no {z}/{x}/{y}: refused
