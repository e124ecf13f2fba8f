"""The hostile inputs of issue 9's table against a real `fieldant serve`: each answered
with a 4xx that says what (the one legitimate input stored), in seconds rather than the
minutes they once took, the server and its worker processes together growing by less
than 200 MB. The times are printed (``-s``): on the 2-core development machine at most
1.3 s quiet, 2.8 s with both cores busy beside it (the 300,000-row CSV); the bound here
only catches work that is no longer bounded."""

from __future__ import annotations

import io
import json
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest
from PIL import Image

from tests.data import FARM
from tests.server import running_server

pytestmark = pytest.mark.slow

LIMIT_S = 10.0
GROWTH_MB = 200.0


def resident_mb(pid: int) -> float:
    """Resident memory of ``pid`` and every process below it (the CPU workers decode)."""
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        try:
            status = Path(f"/proc/{p}/status").read_text()
            children = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        rss = next(line for line in status.splitlines() if line.startswith("VmRSS:"))
        total += int(rss.split()[1]) / 1024
        todo += [int(c) for c in children]
    return total


def png(side: int) -> bytes:
    out = io.BytesIO()
    Image.new("RGB", (side, side), (0, 160, 0)).save(out, format="PNG")
    return out.getvalue()


def polygons(n: int) -> str:
    """``n`` small obstacle squares inside a boundary: a legitimate (if busy) field."""
    lat, lon, d = 20.0586, 110.3238, 0.00002
    ring = [[lon, lat], [lon + 0.002, lat], [lon + 0.002, lat - 0.002], [lon, lat - 0.002]]
    features = [
        {
            "type": "Feature",
            "properties": {"kind": "boundary"},
            "geometry": {"type": "Polygon", "coordinates": [ring + [ring[0]]]},
        }
    ]
    for k in range(n):
        x, y = lon + 0.00004 * (k % 45) + d, lat - 0.00004 * (k // 45) - d
        square = [[x, y], [x + d, y], [x + d, y - d], [x, y - d], [x, y]]
        features.append(
            {
                "type": "Feature",
                "properties": {"kind": "obstacle"},
                "geometry": {"type": "Polygon", "coordinates": [square]},
            }
        )
    return json.dumps({"type": "FeatureCollection", "features": features})


def chunks(total: int, size: int = 1 << 20) -> Iterator[bytes]:
    block = b" " * size
    for _ in range(total // size):
        yield block


def test_hostile_inputs_are_answered_in_time_and_memory(tmp_path: Path) -> None:
    with running_server(tmp_path / "data") as server, server.client() as api:
        assert server.proc is not None
        token = (server.data_dir / "api-token").read_text().strip()
        field = api.post("/api/fields", json={"name": "plot", "grid": FARM}).json()
        fid, lat, lon = field["id"], field["lat"], field["lon"]
        far = "9999-12-31T23:00-05:00"
        reading = {"sensor_id": "s", "lat": lat - 1e-5, "lon": lon + 1e-5, "value": 0.5}
        rows = "".join(
            f"p,2026-06-01T08:00Z,{lat - 1e-5},{lon + 1e-5},0.5,drought\n" for _ in range(300_000)
        )
        upload = f"/api/fields/{fid}/readings/csv"
        big_png, busy_field = png(5000), polygons(2000)  # made before the clock starts
        cases: dict[str, tuple[Callable[[httpx.Client], httpx.Response], set[int]]] = {
            "PNG of 5000x5000 pixels": (
                lambda c: c.post(
                    "/api/fields/upload",
                    data={"name": "p"},
                    files={"file": ("m.png", big_png, "image/png")},
                ),
                {422},
            ),
            "GeoJSON of 2000 small polygons (legitimate)": (
                lambda c: c.post(
                    "/api/fields/upload",
                    data={"name": "g", "cell_size": "0.5"},
                    files={"file": ("f.geojson", busy_field, "application/geo+json")},
                ),
                {201},
            ),
            "CSV of 300,000 rows": (
                lambda c: c.post(
                    upload,
                    files={
                        "file": (
                            "r.csv",
                            "sensor_id,measured_at,lat,lon,value,kind\n" + rows,
                            "text/csv",
                        )
                    },
                ),
                {422},
            ),
            "chunked 1 GB body, no token": (
                lambda c: httpx.post(
                    f"{server.url}/api/fields",
                    content=chunks(1 << 30),
                    headers={"Content-Type": "application/json"},
                    timeout=30,
                ),
                {413},
            ),
            "year 10000 in JSON readings": (
                lambda c: c.post(
                    f"/api/fields/{fid}/readings",
                    json={"readings": [{**reading, "measured_at": far}]},
                ),
                {422},
            ),
            "year 10000 in CSV readings": (
                lambda c: c.post(
                    upload,
                    files={
                        "file": (
                            "r.csv",
                            f"sensor_id,measured_at,lat,lon,value,kind\np,{far},{lat},{lon},0.5,"
                            "drought\n",
                            "text/csv",
                        )
                    },
                ),
                {422},
            ),
            "year 10000 in ?since=": (
                lambda c: c.get(f"/api/fields/{fid}/readings", params={"since": far}),
                {422},
            ),
            "CSV field over 131072 characters": (
                lambda c: c.post(
                    upload,
                    files={
                        "file": (
                            "r.csv",
                            "sensor_id,measured_at,lat,lon,value,kind\n" + "x" * 200_000,
                            "text/csv",
                        )
                    },
                ),
                {422},
            ),
            "non-ASCII Authorization": (
                lambda c: httpx.post(
                    f"{server.url}/api/fields",
                    json={"name": "x", "grid": FARM},
                    headers={"Authorization": "Bearer t\u00f6ken".encode()},
                ),
                {401},
            ),
            "GeoJSON boundary at latitude 95": (
                lambda c: c.post(
                    "/api/fields/upload",
                    data={"name": "n"},
                    files={
                        "file": (
                            "f.geojson",
                            json.dumps(
                                {
                                    "type": "Polygon",
                                    "coordinates": [[[0, 94], [1, 94], [1, 95], [0, 94]]],
                                }
                            ),
                            "application/geo+json",
                        )
                    },
                ),
                {422},
            ),
            "JSON nested 100,000 deep": (
                lambda c: c.post(
                    "/api/fields",
                    content=b"[" * 100_000 + b"]" * 100_000,
                    headers={"Content-Type": "application/json"},
                ),
                {400, 422},
            ),
            "the largest legal plan (1000x1000, 1000 ants, 1000 iterations, 20 rounds)": (
                lambda c: c.post(
                    f"/api/fields/{big}/plans",
                    json={
                        "start": [0, 0],
                        "target": [999, 999],
                        "rounds": 20,
                        "colony": {"ants": 1000, "iterations": 1000},
                    },
                ),
                {422},
            ),
        }
        big = api.post(
            "/api/fields", json={"name": "huge", "grid": ["c" * 1000] * 1000}, timeout=60
        ).json()["id"]
        before = resident_mb(server.proc.pid)
        seen: dict[str, tuple[int, float]] = {}
        with httpx.Client(
            base_url=server.url, timeout=60, headers={"Authorization": f"Bearer {token}"}
        ) as c:
            for name, (send, expected) in cases.items():
                began = time.perf_counter()
                response = send(c)
                seen[name] = (response.status_code, time.perf_counter() - began)
                assert response.status_code in expected, (name, response.text[:300])
                if response.status_code >= 400:
                    assert response.json()["detail"], name
        growth = resident_mb(server.proc.pid) - before
        print()
        for name, (code, seconds) in seen.items():
            print(f"  {code} in {seconds:5.2f} s: {name}")
        print(f"  server and workers grew by {growth:.0f} MB (from {before:.0f} MB)")
        assert all(seconds < LIMIT_S for _, seconds in seen.values()), seen
        assert growth < GROWTH_MB
