"""Drive a field's default plan with PX4 SITL and print what a farmer would check.

Not a test: the measurement behind the rover's closing notes and ``docs/rover.md``. One
run starts its own PX4 (home on the field's start cell), ``fieldant sim-sensor`` and
``fieldant serve``, plans with default settings, uploads, starts, waits for the end,
watches the rover a minute more (PX4 still running) and prints one table row;
``--readers N`` keeps N clients reading the API meanwhile (a read counts as good only
when it answers 200)::

    PX4_SITL_BUILD=../shared/px4-sitl python -m tests.sitl.measure --field sitl
    PX4_SITL_BUILD=../shared/px4-sitl python -m tests.sitl.measure --field farm --readers 20

Fields: ``farm`` (the bundled 40 x 40 map, turned 180 degrees so that the rover, which
PX4 starts facing north, faces into the field), ``sitl`` (the SITL test's field) and
``orchard`` (the farm's south-west quarter: a road, a pond edge, scattered trees).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.rover.geo import distance_m
from planner import GeoReference, irrigated_mask, load_map, parse_text
from tests.server import ROOT, Server
from tests.sitl import test_px4_rover as sitl_test
from tests.sitl.px4 import stack
from tests.waiting import wait_for

LAT0, LON0 = 20.0586, 110.3238
AFTER_S = 60.0  # the rover is watched this long after the end, PX4 still running


def fields() -> dict[str, tuple[list[str], tuple[int, int], tuple[int, int], float]]:
    farm = load_map(ROOT / "planner" / "maps" / "farm.txt")
    assert farm.start is not None and farm.target is not None
    text = (ROOT / "planner" / "maps" / "farm.txt").read_text().splitlines()
    rows = [line.replace("S", "c").replace("T", "c") for line in text]
    orchard = [row[:25] for row in rows[20:40]]
    return {
        "farm": (rows, farm.start, farm.target, 180.0),
        "sitl": (sitl_test.FIELD, sitl_test.START, sitl_test.TARGET, 0.0),
        "orchard": (orchard, (1, 5), (18, 20), 180.0),
    }


class Readers:
    """N clients reading the API as dashboards do (a read every ``every`` seconds each,
    cycling through the pages' reads), counting failures and latencies."""

    def __init__(self, url: str, field_id: int, n: int, every: float = 0.5) -> None:
        self.url, self.field_id, self.n, self.every = url, field_id, n, every
        self.stop = threading.Event()
        self.ok = self.failed = 0
        self.latencies: list[float] = []
        self.threads = [threading.Thread(target=self._run, daemon=True) for _ in range(n)]

    def _run(self) -> None:
        paths = [
            "/api/rover",
            f"/api/fields/{self.field_id}",
            f"/api/fields/{self.field_id}/plans",
            f"/api/fields/{self.field_id}/readings",
            f"/api/fields/{self.field_id}/cruises",
            f"/api/fields/{self.field_id}/missions",
        ]
        with httpx.Client(base_url=self.url, timeout=30) as c:
            k = 0
            while not self.stop.is_set():
                began = time.monotonic()
                try:
                    # A read that works is a 200: every one of these exists.
                    ok = c.get(paths[k % len(paths)]).status_code == 200
                except httpx.HTTPError:
                    ok = False
                self.latencies.append(time.monotonic() - began)
                self.ok, self.failed = self.ok + ok, self.failed + (not ok)
                k += 1
                self.stop.wait(max(self.every - (time.monotonic() - began), 0.0))

    def __enter__(self) -> Readers:
        for t in self.threads:
            t.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop.set()
        for t in self.threads:
            t.join(timeout=40)


def run(
    name: str, readers: int, instance: int, work: Path, save: Path | None = None
) -> dict[str, Any]:
    grid_rows, start, target, rotation = fields()[name]
    georef = GeoReference(LAT0, LON0, 1.0, rotation)
    with stack(grid_rows, start, georef, instance, work) as (_vehicle, server):
        with server.client() as api:
            return _drive(api, server, name, grid_rows, start, target, georef, readers, save)


def _drive(
    api: httpx.Client,
    server: Server,
    name: str,
    grid_rows: list[str],
    start: tuple[int, int],
    target: tuple[int, int],
    georef: GeoReference,
    readers: int,
    save: Path | None,
) -> dict[str, Any]:
    field = api.post(
        "/api/fields",
        json={
            "name": name,
            "grid": grid_rows,
            "lat": georef.lat,
            "lon": georef.lon,
            "rotation": georef.rotation,
        },
    ).json()
    planned_at = time.monotonic()
    plan = api.post(
        f"/api/fields/{field['id']}/plans", json={"start": list(start), "target": list(target)}
    ).json()
    wait_for(
        lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done", 600, "plan"
    )
    plan_s = time.monotonic() - planned_at
    result = api.get(f"/api/plans/{plan['id']}").json()["results"][0]
    wait_for(lambda: sitl_test.ready(api), 120, "PX4's link, GPS fix and home")
    up = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
    if up.status_code != 201:
        raise SystemExit(f"upload refused: {up.status_code} {up.text}")
    mission = up.json()
    lost: list[float] = []
    with Readers(server.url, field["id"], readers) as crowd:
        began = time.monotonic()
        started = api.post(f"/api/missions/{mission['id']}/start")
        if started.status_code != 200:
            raise SystemExit(f"start refused: {started.text}")

        def finished() -> dict[str, Any] | None:
            if not api.get("/api/rover").json()["connected"]:
                lost.append(time.monotonic())
            m = api.get(f"/api/missions/{mission['id']}").json()
            return m if m["state"] != "running" else None

        done = wait_for(finished, 120 + 3 * mission["seconds"], "the mission to end")
        driven_s = time.monotonic() - began
        # PX4 keeps running after the end: where the rover is a minute later.
        end = api.get("/api/rover").json()
        after = []
        for _ in range(int(AFTER_S * 2)):
            time.sleep(0.5)
            after.append(api.get("/api/rover").json())
    cruise = next(
        c
        for c in api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
        if c["extra"]["mission_id"] == mission["id"]
    )
    grid = parse_text("\n".join(grid_rows))
    track = np.array(cruise["extra"]["track"])
    r, c = georef.latlon_to_grid(track[:, 1], track[:, 2])
    planned = irrigated_mask(grid.shape, np.array(result["path"]), 1) & grid.crop
    watered = np.zeros(grid.shape, dtype=bool)
    for a, b in cruise["irrigated"]:
        watered[a, b] = True
    if save is not None:
        detail = {"mission": mission, "cruise": cruise, "plan_round": result}
        save.mkdir(parents=True, exist_ok=True)
        (save / f"{name}.detail.json").write_text(json.dumps(detail))
        (save / f"{name}.server.log").write_text(server.log.read_text(errors="replace"))
    lat_sorted = sorted(crowd.latencies)
    log = server.log.read_text(errors="replace")
    return {
        "field": f"{name} {grid.shape[0]}x{grid.shape[1]}",
        "state": done["state"],
        "plan_s": round(plan_s, 1),
        "driven_s": round(driven_s),
        "forecast_s": round(mission["seconds"]),
        "metres": round(cruise["extra"]["metres"], 1),
        "forecast_m": round(mission["distance_m"], 1),
        "litres": round(cruise["litres"], 1),
        "forecast_l": round(mission["litres"], 1),
        "watered": f"{int((watered & planned).sum())}/{int(planned.sum())}",
        # The cruise's own figure: from every sample (the stored track is thinned).
        "deepest_m": cruise["extra"]["incursion_m"],
        "off_field_m": cruise["extra"].get("off_field_m"),
        "end_m": round(float(np.hypot(r[-1] - 0.5 - target[0], c[-1] - 0.5 - target[1])), 2),
        "moved_after_end_m": round(
            max(distance_m((end["lat"], end["lon"]), (a["lat"], a["lon"])) for a in after), 2
        ),
        "armed_after_end": any(a["armed"] for a in after),
        "link_lost_polls": len(lost),
        "lost_in_log": log.count("vehicle lost"),
        "readers": readers,
        "reads_ok": crowd.ok,
        "reads_failed": crowd.failed,
        "read_p50_s": round(lat_sorted[len(lat_sorted) // 2], 3) if lat_sorted else None,
        "read_p99_s": round(lat_sorted[int(len(lat_sorted) * 0.99)], 3) if lat_sorted else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--field", choices=sorted(fields()), default="sitl")
    ap.add_argument("--readers", type=int, default=0)
    ap.add_argument("--instance", type=int, default=5)
    ap.add_argument("--save", type=Path, help="write the mission and cruise here as JSON")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix=f"fieldant-measure-{args.field}-") as tmp:
        row = run(args.field, args.readers, args.instance, Path(tmp), args.save)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
