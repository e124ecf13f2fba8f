"""Campaigns end to end: `fieldant serve` plans, uploads and drives cruise after cruise on
`fieldant sim-rover`, streams its progress, stops at a failing step and never outlives a
killed server silently."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from planner import FieldState, GeoReference, parse_text
from planner.targets import choose_target
from tests.data import FARM
from tests.rovers import ENV, LAT0, LON0, START, TARGET, connected, rover_args, sim_rover
from tests.server import Server, free_port, free_udp_port
from tests.waiting import wait_for

pytestmark = pytest.mark.slow

REQUEST = {
    "cruises": 2,
    "plan": {
        "start": list(START),
        "target": list(TARGET),
        "seed": 1,
        "colony": {"ants": 20, "iterations": 10},
    },
}


@pytest.fixture
def served(tmp_path: Path) -> Iterator[tuple[Server, int]]:
    # The first waypoint may be at most 3 m from the rover (the default is 50 m, more
    # than this field): every cruise must set off where the one before it ended.
    port = free_udp_port()
    server = Server(
        tmp_path,
        free_port(),
        FIELDANT_ROVER_URL=f"udpin://127.0.0.1:{port}",
        FIELDANT_MAX_FIRST_WAYPOINT_M="3",
        FIELDANT_SCHEDULER_TICK_S="0.5",
        **ENV,
    )
    server.start()
    (tmp_path / "farm.txt").write_text("\n".join(FARM) + "\n")
    try:
        yield server, port
    finally:
        server.stop()


def a_field(api: httpx.Client) -> dict[str, Any]:
    body = {"name": "plot", "grid": FARM, "lat": LAT0, "lon": LON0}
    return api.post("/api/fields", json=body).json()  # type: ignore[no-any-return]


def ended(api: httpx.Client, campaign_id: int) -> dict[str, Any] | None:
    c = api.get(f"/api/campaigns/{campaign_id}").json()
    return c if c["state"] != "running" else None


def test_a_campaign_drives_its_cruises_there_and_back_and_streams_its_steps(
    served: tuple[Server, int], tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    server, port = served
    api = server.client()
    request.addfinalizer(api.close)
    with sim_rover(*rover_args(tmp_path), speedup=8, port=port):
        wait_for(lambda: connected(api), 20, "the rover link")
        field = a_field(api)
        posted = api.post(f"/api/fields/{field['id']}/campaigns", json=REQUEST)
        assert posted.status_code == 202, posted.text
        campaign = posted.json()
        assert posted.headers["location"] == f"/api/campaigns/{campaign['id']}"
        steps = []
        with api.stream("GET", f"/api/campaigns/{campaign['id']}/events", timeout=300) as s:
            for line in s.iter_lines():
                if line.startswith("data: "):
                    steps.append(json.loads(line[6:]))
        end = steps[-1]
        assert end["state"] == "complete", end
        assert end["done"] == 2 and len(end["plan_ids"]) == 2 and len(end["mission_ids"]) == 2
        # Snapshots every 0.5 s: a step shorter than that (planning this field) may fall
        # between two; each cruise's drive does not.
        seen = {(e["done"], e["step"]) for e in steps}
        assert {(0, "driving"), (1, "driving"), (2, None)} <= seen
        assert seen & {(1, "planning"), (1, "uploading"), (1, "starting")}
    plans = [api.get(f"/api/plans/{p}").json() for p in end["plan_ids"]]
    assert [(p["start"], p["target"]) for p in plans] == [
        (list(START), list(TARGET)),
        (list(TARGET), list(START)),
    ]
    # The second cruise was planned from the first one's record: the maximum-risk rule
    # had moved on, and the readings the rover took aged into its dose.
    assert plans[1]["results"][0]["loss_unexplored"] == 0.5
    assert plans[1]["results"][0]["estimated_share"] < 1.0
    cruises = api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
    assert [(c["mode"], c["status"]) for c in cruises] == [("driven", "complete")] * 2


def test_a_campaign_without_ends_sets_off_from_the_rover_into_unexplored_crop(
    served: tuple[Server, int], tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    server, port = served
    api = server.client()
    request.addfinalizer(api.close)
    body = {"cruises": 2, "plan": {"seed": 1, "colony": {"ants": 20, "iterations": 10}}}
    with sim_rover(*rover_args(tmp_path), speedup=8, port=port):
        wait_for(lambda: connected(api), 20, "the rover link")
        field = a_field(api)
        posted = api.post(f"/api/fields/{field['id']}/campaigns", json=body)
        assert posted.status_code == 202, posted.text
        end = wait_for(lambda: ended(api, posted.json()["id"]), 240, "the campaign")
    assert end["state"] == "complete", end
    first, second = (api.get(f"/api/plans/{p}").json() for p in end["plan_ids"])
    grid = parse_text("\n".join(FARM))
    # The rover stands on the start cell: the first cruise goes from there to the middle
    # of the largest crop region, all of it unexplored yet.
    assert first["start"] == list(START)
    assert tuple(first["target"]) == choose_target(grid, FieldState.empty(grid.shape), START)[0]
    # The second sets off where the first ended, for crop the first did not reach.
    gap = max(abs(a - b) for a, b in zip(second["start"], first["target"], strict=True))
    assert gap <= 1
    assert second["target"] != first["target"] and grid.crop[tuple(second["target"])]
    cruises = api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
    explored = {tuple(c) for cruise in cruises[:1] for c in cruise["irrigated"]}
    assert tuple(second["target"]) not in explored


def test_a_failing_step_stops_the_campaign_and_says_which(
    served: tuple[Server, int], tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    server, port = served
    far = f"{LAT0 + 0.01},{LON0}"  # about 1.1 km north of the field
    api = server.client()
    request.addfinalizer(api.close)
    with sim_rover(*rover_args(tmp_path, home=far), port=port):
        wait_for(lambda: connected(api, near=(LAT0 + 0.01, LON0)), 20, "the far rover")
        field = a_field(api)
        campaign = api.post(f"/api/fields/{field['id']}/campaigns", json=REQUEST).json()
        end = wait_for(lambda: ended(api, campaign["id"]), 60, "the campaign")
    assert end["state"] == "failed" and end["done"] == 0
    # 1.1 km off the field: no drivable way to the cruise's start, and nothing uploaded.
    assert end["error"].startswith(
        "cruise 1 of 2, driving to the start: the rover stands on cell (-1108, 0), not on "
        "the field's drivable ground"
    ), end["error"]
    assert len(end["plan_ids"]) == 1 and end["mission_ids"] == []
    refused = api.post(f"/api/campaigns/{campaign['id']}/cancel")
    assert refused.status_code == 409 and "has ended (failed)" in refused.json()["detail"]


def test_a_campaign_of_a_killed_server_is_marked_interrupted_at_the_next_start(
    served: tuple[Server, int], tmp_path: Path
) -> None:
    server, port = served
    with sim_rover(*rover_args(tmp_path), speedup=1, port=port):
        with server.client() as api:
            wait_for(lambda: connected(api), 20, "the rover link")
            field = a_field(api)
            campaign = api.post(f"/api/fields/{field['id']}/campaigns", json=REQUEST).json()
            wait_for(
                lambda: api.get(f"/api/campaigns/{campaign['id']}").json()["step"] == "driving",
                60,
                "the first cruise under way",
            )
        server.kill()
        server.start()
        with server.client() as api:
            after = api.get(f"/api/campaigns/{campaign['id']}").json()
    assert after["state"] == "interrupted"
    assert after["error"].startswith("the server stopped during cruise 1 of 2 (driving)")


@pytest.mark.parametrize("how", ["campaign", "mission"])
def test_stop_during_a_campaign_ends_it_stopped_with_the_reason(
    served: tuple[Server, int], tmp_path: Path, how: str
) -> None:
    """Stop while a campaign's cruise is being driven: the campaign's own Stop, or the
    mission's. The rover is stopped as any Stop stops it, the campaign ends "stopped"
    (not "failed ... no reason given"), saying which cruise, and drives no more."""
    server, port = served
    record = tmp_path / "record.jsonl"
    with (
        server.client() as api,
        sim_rover(*rover_args(tmp_path, "--record", str(record)), speedup=4, port=port),
    ):
        wait_for(lambda: connected(api), 20, "the rover link")
        field = a_field(api)
        made = api.post(f"/api/fields/{field['id']}/campaigns", json={**REQUEST, "cruises": 3})
        assert made.status_code == 202, made.text
        campaign = made.json()
        wait_for(
            lambda: api.get("/api/rover").json()["phase"] in ("driving", "spraying"),
            60,
            "the first cruise on the move",
        )
        if how == "campaign":
            stopped = api.post(f"/api/campaigns/{campaign['id']}/stop")
            assert stopped.status_code == 200, stopped.text
            done = stopped.json()
        else:
            mission = api.get(f"/api/campaigns/{campaign['id']}").json()["mission_ids"][-1]
            assert api.post(f"/api/missions/{mission}/stop").status_code == 200
            done = wait_for(lambda: ended(api, campaign["id"]), 20, "the campaign to end")
        assert done["state"] == "stopped", done
        assert "cruise 1 of 3" in done["error"] and "stop" in done["error"]
        assert done["done"] == 0 and len(done["mission_ids"]) == 1
        missions = api.get(f"/api/fields/{field['id']}/missions").json()["items"]
        assert [m["state"] for m in missions] == ["stopped"]
        uploads = json.loads(record.read_text().splitlines()[-1])["uploads"]
        assert api.post(f"/api/campaigns/{campaign['id']}/stop").status_code == 409
        time.sleep(5.0)  # a campaign still going would upload its next cruise in this time
    rows = [json.loads(line) for line in record.read_text().splitlines()]
    assert rows[-1]["uploads"] == uploads and not rows[-1]["armed"]


def test_a_campaign_drives_the_rover_to_its_start_first_when_it_stands_away(
    served: tuple[Server, int], tmp_path: Path
) -> None:
    """The rover parked at the far end of the field (the first waypoint may be at most
    3 m from it here): the campaign drives it to the cruise's start by a checked route,
    pump off (a transit, recorded as a cruise without water), then drives the cruise."""
    server, port = served
    lat, lon = GeoReference(LAT0, LON0, 1.0).cell_to_latlon([TARGET[0]], [TARGET[1]])
    args = rover_args(tmp_path, home=f"{lat[0]},{lon[0]}")
    with server.client() as api, sim_rover(*args, speedup=8, port=port):
        wait_for(lambda: connected(api, (float(lat[0]), float(lon[0]))), 20, "the rover link")
        field = a_field(api)
        made = api.post(f"/api/fields/{field['id']}/campaigns", json={**REQUEST, "cruises": 1})
        assert made.status_code == 202, made.text
        done = wait_for(lambda: ended(api, made.json()["id"]), 180, "the campaign to end")
        assert done["state"] == "complete", done["error"]
        transit, cruise = (api.get(f"/api/missions/{m}").json() for m in done["mission_ids"])
        assert transit["plan_id"] is None and transit["state"] == "complete"
        assert cruise["plan_id"] == done["plan_ids"][0] and cruise["state"] == "complete"
        cruises = api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
        assert [c["litres"] == 0.0 for c in cruises] == [True, False]


def dry_south_probes() -> tuple[set[tuple[int, int]], list[dict[str, Any]]]:
    """This morning's probe on every crop cell: south of the road 0.6, north 0.05."""
    grid = parse_text("\n".join(FARM))
    georef = GeoReference(LAT0, LON0, 1.0)
    dry = {(r, c) for r in (5, 6, 7) for c in range(19) if grid.crop[r, c]}
    morning = (datetime.now(UTC) - timedelta(minutes=30)).isoformat()
    probes = []
    for r, c in np.argwhere(grid.crop):
        lat, lon = georef.cell_to_latlon([r], [c])
        value = 0.6 if (r, c) in dry else 0.05
        probes.append(
            {"sensor_id": f"p{r}-{c}", "measured_at": morning, "lat": float(lat[0]),
             "lon": float(lon[0]), "value": value}
        )
    return dry, probes


def test_the_daily_schedule_starts_the_irrigation_day_by_itself(
    served: tuple[Server, int], tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    """A schedule a few seconds ahead (as "every morning at 06:00" would be): nobody
    presses anything, the server starts the irrigation day at that time, once, and the
    schedule names the campaign. The day sets off from the rover, drives cruise after
    cruise into the dry crop, each dosed from the balance (which counts the cruises
    already driven), and ends by itself once no reachable crop needs water; the wet crop
    gets nothing."""
    server, port = served
    api = server.client()
    request.addfinalizer(api.close)
    grid = parse_text("\n".join(FARM))
    dry, probes = dry_south_probes()
    with sim_rover(*rover_args(tmp_path), speedup=8, port=port):
        wait_for(lambda: connected(api), 20, "the rover link")
        fid = a_field(api)["id"]
        assert api.post(f"/api/fields/{fid}/readings", json={"readings": probes}).is_success
        before = api.get(f"/api/fields/{fid}/balance").json()
        assert all(before["drought"][r][c] > 0.5 for r, c in dry)
        at = (datetime.now(UTC) + timedelta(seconds=4)).time().replace(microsecond=0)
        body = {"at": at.isoformat(), "timezone": "UTC", "cruises": 20,
                "colony": {"ants": 20, "iterations": 10}}
        put = api.put(f"/api/fields/{fid}/schedule", json=body)
        assert put.status_code == 200, put.text
        assert put.json()["last_campaign_id"] is None
        started = wait_for(
            lambda: api.get(f"/api/fields/{fid}/schedule").json()["last_campaign_id"],
            30,
            "the scheduled start",
        )
        campaign = api.get(f"/api/campaigns/{started}").json()
        assert campaign["field_id"] == fid
        end = wait_for(lambda: ended(api, started), 400, "the scheduled irrigation day")
    assert end["state"] == "complete", end
    assert end["outcome"].startswith("no crop the rover can reach needs water"), end
    schedule = api.get(f"/api/fields/{fid}/schedule").json()
    assert schedule["last_campaign_id"] == started  # once: no second campaign that day
    assert schedule["last_outcome"].startswith(f"started campaign {started}")
    assert datetime.fromisoformat(schedule["last_run_at"]).time() == at
    plans = [api.get(f"/api/plans/{p}").json() for p in end["plan_ids"]]
    assert plans[0]["start"] == list(START)
    assert all(p["params"]["dose_from"] == "balance" for p in plans)
    for earlier, later in zip(plans, plans[1:], strict=False):  # each from where one ended
        gap = max(abs(a - b) for a, b in zip(later["start"], earlier["target"], strict=True))
        assert gap <= 1
    planned = {(w["row"], w["col"]) for p in plans for w in p["results"][0]["watered"]}
    assert planned and planned <= dry  # no water planned for the wet north
    # What the rover gave, by its pump and track: most of it on the dry crop.
    cruises = api.get(f"/api/fields/{fid}/cruises").json()["items"]
    given = [(int(r), int(c), v) for cr in cruises for r, c, v in cr["extra"]["litres_per_cell"]]
    on_dry = sum(v for r, c, v in given if (r, c) in dry)
    assert on_dry > 0.75 * sum(v for _, _, v in given), given
    # The dry crop came back: 0.6 and every cell stressed this morning; now most of it
    # near the refill target. (A two-cell cruise at the end of a day waters badly: the
    # rover's turn round its start passes the spray point fast; noted in docs/water.md.)
    after = api.get(f"/api/fields/{fid}/balance").json()
    now = [after["drought"][r][c] for r, c in sorted(dry)]
    assert sum(now) / len(now) < 0.4 and sum(v > 0.5 for v in now) <= len(dry) // 4, now
    # The wet crop (0.05 this morning, next to the dry: the estimate spreads a little)
    # needs nothing today.
    wet = [after["drought"][r][c] for r, c in np.argwhere(grid.crop) if (r, c) not in dry]
    assert max(wet) < 0.45
