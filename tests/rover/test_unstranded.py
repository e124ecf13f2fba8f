"""A rover that ends a cruise facing a corner is never stranded there: `fieldant serve`
backs it out (PX4's MANUAL mode, the sticks backwards) and sets the next cruise off from
where it then stands; only with no room behind it either is the operator asked to turn
it by hand. `fieldant sim-rover` drives backwards on the sticks as PX4 SITL did."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import httpx
import pytest

from planner import GeoReference
from tests.data import FARM
from tests.rovers import ENV, LAT0, LON0, START, TARGET, rover_args, sim_rover
from tests.server import Server, free_port, free_udp_port
from tests.waiting import wait_for

pytestmark = pytest.mark.slow
# A lane one cell wide between walls: no turn anywhere, forwards or after backing out.
LANE = ["#########", "#.......#", "#########"]


def serve(data: Path) -> tuple[Server, int]:
    port = free_udp_port()
    (data / "farm.txt").write_text("\n".join(FARM) + "\n")
    server = Server(data, free_port(), FIELDANT_ROVER_URL=f"udpin://127.0.0.1:{port}", **ENV)
    server.start()
    return server, port


def planned(api: httpx.Client, grid: list[str], start: list[int], target: list[int]) -> int:
    field = api.post("/api/fields", json={"name": "f", "grid": grid, "lat": LAT0, "lon": LON0})
    body = {"start": start, "target": target, "seed": 1, "colony": {"ants": 20, "iterations": 20}}
    plan = api.post(f"/api/fields/{field.json()['id']}/plans", json=body).json()
    wait_for(
        lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done", 60, "plan"
    )
    return int(plan["id"])


def home_of(cell: tuple[int, int]) -> str:
    lat, lon = GeoReference(LAT0, LON0, 1.0).cell_to_latlon([cell[0]], [cell[1]])
    return f"{lat[0]},{lon[0]}"


def ready(api: httpx.Client) -> bool:
    s = api.get("/api/rover").json()
    known = ("home", "heading", "lat", "armed", "mode")
    return bool(s["connected"] and all(s[k] is not None for k in known))


def test_a_rover_facing_into_the_corner_backs_out_and_drives_the_round(tmp_path: Path) -> None:
    """On the test farm's start cell (by the river, the north edge beside it) facing
    north-west, no turn onto the round's first leg (south-east) fits the field: the
    upload backs the rover out, then the round is driven to its end without help."""
    record = tmp_path / "record.jsonl"
    server, port = serve(tmp_path)
    try:
        with server.client() as api:
            plan = planned(api, FARM, list(START), list(TARGET))
            preview = api.get(f"/api/plans/{plan}/rounds/1/mission/preview")
            assert preview.status_code == 200  # the rover at rest faces along the route
            args = rover_args(tmp_path, "--record", str(record))
            args[args.index("--heading") + 1] = "315"
            with sim_rover(*args, speedup=4, port=port):
                wait_for(lambda: ready(api), 20, "the rover link")
                cramped = api.get(f"/api/plans/{plan}/rounds/1/mission/preview")
                assert cramped.status_code == 409, cramped.text
                assert "an upload backs the rover out first" in cramped.json()["detail"]
                up = api.post(f"/api/plans/{plan}/rounds/1/mission")
                assert up.status_code == 201, up.text
                mission = up.json()
                assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
                done = wait_for(
                    lambda: (
                        (m := api.get(f"/api/missions/{mission['id']}").json())["state"]
                        not in ("uploaded", "running")
                        and m
                    ),
                    120,
                    "the round",
                )
            assert done["state"] == "complete", done
    finally:
        server.stop()
    rows = [json.loads(line) for line in record.read_text().splitlines()]
    manual = [r for r in rows if r["mode"] == "MANUAL"]
    assert manual and min(r["speed"] for r in manual) < -0.5  # it drove backwards
    before = next(r for r in rows if r["mode"] == "MISSION")
    first = rows[0]
    backed = math.hypot(before["north"] - first["north"], before["east"] - first["east"])
    # Backwards is south-east here (it faced north-west): 1.5 m at least, a little more
    # for the braking, and the first mission uploaded only then. Once: 1.6-1.8 m. Twice
    # when the first stop still left no turn (seen on a loaded machine: 1.76 m, then
    # 1.60 m more; before, that second routing answered 500).
    assert 1.4 < backed < 2 * 3.0, backed
    assert before["north"] < first["north"] and before["east"] > first["east"]
    assert all(r["uploads"] == 0 for r in manual)


def test_with_no_room_behind_either_the_operator_is_asked_to_turn_it(tmp_path: Path) -> None:
    server, port = serve(tmp_path)
    try:
        with server.client() as api:
            plan = planned(api, LANE, [1, 1], [1, 6])
            args = ["--home", home_of((1, 1)), "--heading", "270"]
            with sim_rover(*args, speedup=4, port=port):
                wait_for(lambda: ready(api), 20, "the rover link")
                up = api.post(f"/api/plans/{plan}/rounds/1/mission")
                assert up.status_code == 409, up.text
                detail = up.json()["detail"]
                assert "no room to turn" in detail and "turn the rover by hand" in detail
                state: dict[str, Any] = api.get("/api/rover").json()
                assert state["mode"] != "MANUAL" and state["armed"] is False
    finally:
        server.stop()
