import io

import numpy as np
from fastapi.testclient import TestClient
from PIL import Image

from planner import GeoReference

from .helpers import make_field


def centre(field: dict, row: int, col: int) -> tuple[float, float]:
    g = GeoReference(field["lat"], field["lon"], field["cell_size"], field["rotation"])
    lat, lon = g.cell_to_latlon([row], [col])
    return float(lat[0]), float(lon[0])


def reading(
    field: dict,
    row: int,
    col: int,
    value: float,
    kind: str = "drought",
    at: str = "2026-06-01T08:00:00Z",
    sensor: str = "s1",
) -> dict:
    lat, lon = centre(field, row, col)
    return {
        "sensor_id": sensor,
        "measured_at": at,
        "lat": lat,
        "lon": lon,
        "value": value,
        "kind": kind,
    }


def test_batch_readings_map_to_cells_and_convert_moisture(client: TestClient) -> None:
    f = make_field(client, rotation=25.0, field_capacity=35.0, wilting_point=15.0)
    batch = [reading(f, 3, 4, 0.7), reading(f, 5, 9, 25.0, kind="moisture")]
    r = client.post(f"/api/fields/{f['id']}/readings", json={"readings": batch})
    assert r.status_code == 201 and r.json()["stored"] == 2
    got = sorted(
        client.get(f"/api/fields/{f['id']}/readings").json()["items"], key=lambda x: x["row"]
    )
    assert [(x["row"], x["col"]) for x in got] == [(3, 4), (5, 9)]
    assert got[0]["drought"] == 0.7
    assert got[1]["drought"] == (35.0 - 25.0) / (35.0 - 15.0)  # 0.5


def test_bad_readings_name_the_one_at_fault_and_store_nothing(client: TestClient) -> None:
    f = make_field(client)
    far = reading(f, 3, 4, 0.5)
    far["lat"] += 0.01  # about a kilometre north
    cases = [
        ([reading(f, 1, 1, 0.5), far], "readings[1]: point"),
        ([reading(f, 1, 1, 1.5)], "readings[0]: a drought index must be in [0, 1]"),
        ([reading(f, 1, 1, 0.5, at="yesterday")], "readings.0.measured_at"),
        ([reading(f, 1, 1, 0.5, at="2026-06-01T08:00:00")], "timezone"),
        ([reading(f, 1, 1, 0.5, kind="ph")], "readings.0.kind"),
    ]
    for batch, message in cases:
        r = client.post(f"/api/fields/{f['id']}/readings", json={"readings": batch})
        assert r.status_code == 422 and message in r.json()["detail"], r.json()
    assert (
        "outside field"
        in client.post(f"/api/fields/{f['id']}/readings", json={"readings": [far]}).json()["detail"]
    )
    assert client.get(f"/api/fields/{f['id']}/readings").json()["items"] == []


def csv_text(f: dict, n: int, broken: int | None = None) -> str:
    lines = ["sensor_id,measured_at,lat,lon,value,kind"]
    for k in range(n):
        lat, lon = centre(f, k % 7, 2 + k % 10)
        lines.append(
            f"probe-{k % 3},2026-06-0{1 + k % 9}T06:00:00+02:00,{lat},{lon},{(k % 10) / 10},drought"
        )
    if broken is not None:
        lines[broken - 1] = "probe-1,2026-06-01T06:00:00Z,not-a-number,110.3,0.5,drought"
    return "\n".join(lines) + "\n"


def test_csv_upload_and_time_filters(client: TestClient) -> None:
    f = make_field(client)
    r = client.post(
        f"/api/fields/{f['id']}/readings/csv", files={"file": ("r.csv", csv_text(f, 30))}
    )
    assert r.status_code == 201 and r.json()["stored"] == 30
    everything = client.get(f"/api/fields/{f['id']}/readings").json()["items"]
    assert len(everything) == 30
    assert everything[0]["measured_at"] >= everything[-1]["measured_at"]  # newest first
    # 06:00+02:00 is 04:00 UTC: days 3..5 inclusive hold readings k % 9 in {2, 3, 4}.
    window = client.get(
        f"/api/fields/{f['id']}/readings",
        params={"since": "2026-06-03T00:00:00Z", "until": "2026-06-05T23:59:59Z"},
    ).json()["items"]
    assert len(window) == sum(1 for k in range(30) if k % 9 in (2, 3, 4))
    assert all(
        x["measured_at"].startswith(("2026-06-03T04", "2026-06-04T04", "2026-06-05T04"))
        for x in window
    )
    one = client.get(f"/api/fields/{f['id']}/readings", params={"sensor_id": "probe-2"}).json()[
        "items"
    ]
    assert len(one) == 10


def test_csv_with_a_broken_line_stores_nothing_and_names_it(client: TestClient) -> None:
    f = make_field(client)
    r = client.post(
        f"/api/fields/{f['id']}/readings/csv", files={"file": ("r.csv", csv_text(f, 30, broken=17))}
    )
    assert r.status_code == 422
    assert r.json()["detail"] == "line 17: lat ('not-a-number') is not a number", r.json()
    assert client.get(f"/api/fields/{f['id']}/readings").json()["items"] == []
    # Every bad line is listed, in plain words, and still nothing is stored.
    lines = csv_text(f, 5).splitlines()
    lines[2] = lines[2].replace("2026-06-", "2026-6-")  # a date written by hand
    lines[4] = lines[4].rsplit(",", 2)[0] + ",wet,drought"
    lines.append("s9,2026-06-01T00:00:00Z,0.0,0.0,0.5,drought")  # far from the field
    r = client.post(
        f"/api/fields/{f['id']}/readings/csv", files={"file": ("r.csv", "\n".join(lines))}
    )
    detail = r.json()["detail"]
    assert r.status_code == 422 and detail.startswith("2 bad lines, nothing was stored: "), detail
    assert "line 3: measured_at ('2026-6-02T06:00:00+02:00'): expected an ISO 8601" in detail
    assert "line 5: value ('wet') is not a number" in detail
    assert client.get(f"/api/fields/{f['id']}/readings").json()["items"] == []
    # Once the lines parse, readings off the field are listed too.
    del lines[2], lines[3]
    r = client.post(
        f"/api/fields/{f['id']}/readings/csv", files={"file": ("r.csv", "\n".join(lines))}
    )
    assert (
        r.status_code == 422 and "line 5: point (0.0, 0.0) is outside field" in r.json()["detail"]
    )
    short = "sensor_id,measured_at,lat,lon,value,kind\ns1,2026-06-01T00:00:00Z,20.0\n"
    r = client.post(f"/api/fields/{f['id']}/readings/csv", files={"file": ("r.csv", short)})
    assert r.status_code == 422 and "line 2: expected 6 columns" in r.json()["detail"]
    r = client.post(f"/api/fields/{f['id']}/readings/csv", files={"file": ("r.csv", "a,b\n1,2\n")})
    assert r.status_code == 422 and "line 1: the CSV header lacks sensor_id" in r.json()["detail"]
    r = client.post(
        f"/api/fields/{f['id']}/readings/csv", files={"file": ("r.csv", b"\xff\xfe\x00")}
    )
    assert r.status_code == 422 and "not UTF-8" in r.json()["detail"]


def test_drought_grid_uses_latest_reading_and_maximum_risk(client: TestClient) -> None:
    f = make_field(client)
    batch = [
        reading(f, 3, 4, 0.9, at="2026-06-01T08:00:00Z"),
        reading(f, 3, 4, 0.3, at="2026-06-02T08:00:00Z"),  # the latest wins
        reading(f, 3, 4, 0.6, at="2026-05-30T08:00:00Z", sensor="old"),
    ]
    assert (
        client.post(f"/api/fields/{f['id']}/readings", json={"readings": batch}).status_code == 201
    )
    d = client.get(f"/api/fields/{f['id']}/drought").json()
    grid = np.array(d["drought"])
    assert grid.shape == (7, 12) and d["measured_cells"] == 1 and d["readings"] == 3
    assert grid[3, 4] == 0.3
    assert grid[3, 6] == 1.0  # unexplored and unmeasured: assumed driest
    assert grid[0, 0] == 0.0  # water holds no soil
    names = d["basis_names"]
    assert names[d["basis"][3][4]] == "its own reading"
    assert names[d["basis"][3][6]] == "assumed driest: never explored"
    assert names[d["basis"][0][0]] == "not drivable"
    # The dose's best estimate ages the reading by the field's drying rate: 0.3 in June
    # plus 0.05 a day for months is bone dry by now; water still holds no soil.
    estimate = np.array(d["estimate"])
    assert estimate[3, 4] == 1.0 and estimate[0, 0] == 0.0
    png = client.get(f"/api/fields/{f['id']}/drought.png")
    assert png.status_code == 200
    image = Image.open(io.BytesIO(png.content)).convert("RGB")
    k = image.width // 12
    assert image.getpixel((4 * k + 1, 3 * k + 1)) != image.getpixel((6 * k + 1, 3 * k + 1))


def test_latest_per_sensor_takes_each_sensors_newest_admitted_reading(client: TestClient) -> None:
    f = make_field(client)
    days = ["2026-06-01T08:00:00Z", "2026-06-03T08:00:00Z", "2026-06-02T08:00:00Z"]
    # Reading k is sensor s(k % 4)'s, on day days[k % 3], of value 0.05 (k + 1).
    batch = [
        reading(f, 1, k, round(0.05 * (k + 1), 2), at=days[k % 3], sensor=f"s{k % 4}")
        for k in range(12)
    ]
    batch.append(reading(f, 2, 2, 25.0, kind="moisture", at="2026-06-09T08:00:00Z", sensor="s0"))
    # s3 reads twice at one time (k = 7 and this one): the one stored later wins.
    batch.append(reading(f, 2, 3, 0.77, at=days[1], sensor="s3"))
    url = f"/api/fields/{f['id']}/readings"
    assert client.post(url, json={"readings": batch}).status_code == 201

    def latest(**params: str | int) -> dict:
        response = client.get(f"{url}/latest", params=params)
        assert response.status_code == 200, response.text
        return response.json()

    def values(page: dict) -> dict[str, float]:
        return {r["sensor_id"]: r["value"] for r in page["items"]}

    every = latest()
    assert every["total"] == 4
    assert values(every) == {"s0": 25.0, "s1": 0.1, "s2": 0.55, "s3": 0.77}
    assert every["items"][0]["kind"] == "moisture"
    assert values(latest(kind="drought")) == {"s0": 0.25, "s1": 0.1, "s2": 0.55, "s3": 0.77}
    assert values(latest(until="2026-06-01T12:00:00Z")) == {
        "s0": 0.05,
        "s1": 0.5,
        "s2": 0.35,
        "s3": 0.2,
    }
    pages = [latest(limit=3), latest(limit=3, offset=3)]
    assert [p["total"] for p in pages] == [4, 4]
    assert [r["sensor_id"] for p in pages for r in p["items"]] == ["s0", "s1", "s2", "s3"]
    assert pages[0]["next"] is not None and pages[1]["next"] is None
    assert values(latest(sensor_id="s2")) == {"s2": 0.55}
    assert latest(source="rover")["total"] == 0
