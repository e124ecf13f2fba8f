"""The real PX4 rover drives the plan: PX4 SITL, `fieldant serve` and `fieldant sim-sensor`.

Default plan and rover settings. PX4 starts facing north with its home on the field's
start cell; the route leaves eastwards, so the mission begins with a turn manoeuvre.
What a farmer would check: the rover drove the whole route and the mission completed,
the pump ran where planned and about as much water came out as forecast, the track kept
off water and obstacles, the sensor's readings are stored, and the next plan builds on it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

from planner import GeoReference, drought_truth, irrigated_mask, parse_text
from planner.clearance import beyond_edge, clearance_at
from tests.waiting import wait_for

from .px4 import Px4, build_dir, stack

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

FIELD = [
    "~~..............",
    "~~..........cc..",
    "~~.....#....cc..",
    "~~.....#.cc.....",
    "~~.......cc.....",
    "~~.....ccc......",
    "~~.....ccc......",
    "~~..............",
    "~~..............",
    "~~..............",
    "~~..............",
    "~~..............",
    "~~..............",
]
# The target has room to turn round (3 m to the edge and to obstacles all round, the rule
# `planner.choose_target` keeps): the campaign test sets off from where this test's rover
# stopped, and PX4 coasts up to 1.5 m past a mission's end. The target was (1, 14) once:
# a rover that coasted into the corner cell (0, 15) facing 18 deg could not turn out
# within the headland, and the campaign was refused "turn the rover by hand" (a CI run).
START, TARGET = (6, 5), (3, 12)
LAT0, LON0 = 20.0586, 110.3238
INSTANCE = 3


@pytest.fixture(scope="module")
def sitl(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    build_dir()  # skip early without a build
    data = tmp_path_factory.mktemp("sitl")
    georef = GeoReference(LAT0, LON0, 1.0)
    with stack(FIELD, START, georef, INSTANCE, data) as (vehicle, server):
        with server.client() as api:
            yield {"api": api, "px4": vehicle, "data": data, "server": server}


def ready(api: httpx.Client) -> dict[str, Any] | None:
    s = api.get("/api/rover").json()
    known = ("home", "lat", "heading", "mode", "armed")
    return s if s["connected"] and all(s[k] is not None for k in known) else None


def test_px4_drives_the_default_plan_and_the_cruise_is_recorded(sitl: dict[str, Any]) -> None:
    api: httpx.Client = sitl["api"]
    vehicle: Px4 = sitl["px4"]
    field = api.post(
        "/api/fields", json={"name": "sitl", "grid": FIELD, "lat": LAT0, "lon": LON0}
    ).json()
    plan = api.post(
        f"/api/fields/{field['id']}/plans", json={"start": list(START), "target": list(TARGET)}
    ).json()
    wait_for(
        lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done", 120, "plan"
    )
    result = api.get(f"/api/plans/{plan['id']}").json()["results"][0]
    state = wait_for(lambda: ready(api), 90, "PX4's link, GPS fix and home")
    assert abs(state["heading"]) < 20 or abs(state["heading"] - 360) < 20  # SIH faces north
    up = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
    assert up.status_code == 201, up.text
    mission = up.json()
    assert mission["stops"], "the default pump cannot water this route on the move"
    began = time.monotonic()
    start = api.post(f"/api/missions/{mission['id']}/start")
    assert start.status_code == 200, start.text + vehicle.log()[-2000:]
    lost = []

    def finished() -> dict[str, Any] | None:
        s = api.get("/api/rover").json()
        if not s["connected"]:
            lost.append(time.monotonic())
        m = api.get(f"/api/missions/{mission['id']}").json()
        return m if m["state"] != "running" else None

    done = wait_for(finished, 20 + 4 * mission["seconds"], "the mission to end", every=0.5)
    driven_s = time.monotonic() - began
    assert done["state"] == "complete", done
    assert lost == []  # a healthy vehicle is never lost
    cruise = next(
        c
        for c in api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
        if c["extra"]["mission_id"] == mission["id"]
    )
    grid = parse_text("\n".join(FIELD))
    georef = GeoReference(LAT0, LON0, 1.0)
    track = np.array(cruise["extra"]["track"])
    r, c = georef.latlon_to_grid(track[:, 1], track[:, 2])
    end = np.hypot(r[-1] - 0.5 - TARGET[0], c[-1] - 0.5 - TARGET[1])
    deepest = max(-clearance_at(grid, r - 0.5, c - 0.5, edge=False).min(), 0.0)
    off_field = beyond_edge(grid, r - 0.5, c - 0.5).max()
    planned = irrigated_mask(grid.shape, np.array(result["path"]), 1) & grid.crop
    watered = np.zeros(grid.shape, dtype=bool)
    for a, b in cruise["irrigated"]:
        watered[a, b] = True
    readings = api.get(f"/api/fields/{field['id']}/readings", params={"sensor_id": "rover"}).json()[
        "items"
    ]
    truth = drought_truth(grid, 0)
    print(
        f"\nPX4 SITL: {driven_s:.0f} s driven (forecast {mission['seconds']:.0f} s), "
        f"{cruise['extra']['metres']:.1f} m (forecast {mission['distance_m']:.1f} m), "
        f"{cruise['litres']:.2f} L recorded vs {mission['litres']:.2f} L forecast, "
        f"{int((watered & planned).sum())}/{int(planned.sum())} planned crop cells watered, "
        f"deepest {deepest:.2f} m into water/obstacles, {off_field:.2f} m off the field, "
        f"end {end:.2f} m from the target, "
        f"{len(readings)} cells read"
    )
    assert end < 1.0  # it drove the whole route
    assert cruise["extra"]["metres"] > 0.8 * mission["distance_m"]
    assert deepest < 0.5 and cruise["extra"]["incursion_m"] < 0.5
    assert off_field < 1.5 and cruise["extra"]["off_field_m"] < 1.5
    assert (watered & planned).sum() >= 0.8 * planned.sum()
    assert cruise["litres"] == pytest.approx(mission["litres"], rel=0.3)
    assert len(readings) >= 5
    assert np.mean([abs(x["drought"] - truth[x["row"], x["col"]]) < 0.05 for x in readings]) > 0.7
    after = wait_for(
        lambda: (s := api.get("/api/rover").json())["armed"] is False and s, 20, "disarm"
    )
    assert after["pump"] == 0.0 and after["mode"] == "HOLD"
    again = api.post(
        f"/api/fields/{field['id']}/plans", json={"start": list(START), "target": list(TARGET)}
    ).json()
    wait_for(
        lambda: api.get(f"/api/jobs/{again['job']['id']}").json()["state"] == "done", 120, "plan 2"
    )
    second = api.get(f"/api/plans/{again['id']}").json()["results"][0]
    assert second["weights"] == [0.25, 0.25, 0.1, 0.4]  # it knows the field was driven
    assert second["total_coverage"] >= (watered & grid.crop).sum() / grid.crop.sum() - 1e-9


def test_px4_drives_a_campaign_that_chooses_its_ends(sitl: dict[str, Any]) -> None:
    """Two cruises in a row on a fresh field, each planned when the one before it is
    recorded, from where PX4's rover stands (where the test before left it, beside
    `TARGET`, or home)
    into the crop no cruise has reached: both driven to the end, the second setting off
    where the first stopped, each off water and obstacles and with its forecast water."""
    api: httpx.Client = sitl["api"]
    field = api.post(
        "/api/fields", json={"name": "sitl campaign", "grid": FIELD, "lat": LAT0, "lon": LON0}
    ).json()
    wait_for(lambda: ready(api), 90, "PX4's link, GPS fix and home")
    made = api.post(f"/api/fields/{field['id']}/campaigns", json={"cruises": 2, "plan": {}})
    assert made.status_code == 202, made.text
    campaign = wait_for(
        lambda: (
            (c := api.get(f"/api/campaigns/{made.json()['id']}").json())["state"] != "running" and c
        ),
        600,
        "the campaign to end",
        every=1.0,
    )
    assert campaign["state"] == "complete", campaign["error"]
    grid = parse_text("\n".join(FIELD))
    georef = GeoReference(LAT0, LON0, 1.0)
    cruises = sorted(
        api.get(f"/api/fields/{field['id']}/cruises").json()["items"], key=lambda c: c["id"]
    )
    assert [c["status"] for c in cruises] == ["complete", "complete"]
    plans = [api.get(f"/api/plans/{plan_id}").json() for plan_id in campaign["plan_ids"]]
    ends = []
    for cruise, mission_id, plan in zip(cruises, campaign["mission_ids"], plans, strict=True):
        mission = api.get(f"/api/missions/{mission_id}").json()
        assert mission["state"] == "complete" and cruise["extra"]["mission_id"] == mission_id
        track = np.array(cruise["extra"]["track"])
        r, c = georef.latlon_to_grid(track[:, 1], track[:, 2])
        ends.append(((r[0], c[0]), (r[-1], c[-1])))
        assert max(-clearance_at(grid, r - 0.5, c - 0.5, edge=False).min(), 0.0) < 0.5
        assert beyond_edge(grid, r - 0.5, c - 0.5).max() < 1.5
        # Each cruise is planned from the cell the rover stands on when it is planned. The
        # cell's centre is up to 0.71 m from where the rover stood, and PX4's rover coasts
        # about 1 m after a mission (0.6 m/s slowing to 0.06 in 3 s): a run under load
        # measured 1.51 m (docs/rover.md).
        offset = float(np.hypot(r[0] - plan["start"][0] - 0.5, c[0] - plan["start"][1] - 0.5))
        assert offset < 2.0
        # The forecast is measured from that centre and PX4 accepts the last waypoint
        # NAV_ACC_RAD (0.5 m) short of it; on a short cruise that is most of the route
        # (a CI run drove 1.24 m of a 1.68 m forecast).
        forecast = mission["forecast"]
        print(
            f"\ncampaign cruise {plan['start']} -> {plan['target']}: "
            f"{cruise['extra']['metres']:.2f} m (forecast {forecast['metres']:.2f} m, "
            f"set off {offset:.2f} m from the start cell's centre), "
            f"{cruise['litres']:.2f} L (forecast {forecast['litres']:.2f} L)"
        )
        least = min(0.8 * forecast["metres"], forecast["metres"] - offset - 0.5)
        assert cruise["extra"]["metres"] > least, (plan["start"], plan["target"], offset, forecast)
        assert cruise["litres"] == pytest.approx(forecast["litres"], rel=0.3, abs=0.5)
    (_, first_end), (second_start, _) = ends
    assert np.hypot(*np.subtract(second_start, first_end)) < 3.0  # no drive in between
    # Crop the first cruise left unexplored: neither watered nor read by its sensor (a
    # cell it drove over at a dose of 0 was read, so it is explored: the chooser's rule,
    # `planner.choose_target`).
    readings, url = [], f"/api/fields/{field['id']}/readings?limit=500"
    while url:
        page = api.get(url).json()
        readings += page["items"]
        url = page["next"]
    read = {(x["row"], x["col"]) for x in readings if x["cruise_id"] == cruises[0]["id"]}
    watered = [{tuple(x) for x in c["irrigated"] if grid.crop[tuple(x)]} for c in cruises]
    left = {tuple(x) for x in np.argwhere(grid.crop).tolist()} - watered[0] - read
    target = tuple(plans[1]["target"])
    if left:  # the second cruise goes for crop the first did not explore
        assert target in left, f"the second cruise aimed at {target}, not into {left}"
    else:  # the first explored it all: the second goes for the driest crop
        assert grid.crop[target]


def test_px4_refusals_are_reported_in_its_own_words(sitl: dict[str, Any]) -> None:
    """A mission PX4 stores but will not run, and a start without one."""
    import asyncio
    import math

    from app.errors import Conflict
    from app.rover.control import ControlHooks, RoverControl
    from app.rover.protocol import (
        FRAME_GLOBAL_RELATIVE_ALT_INT,
        NAV_TAKEOFF,
        NAV_WAYPOINT,
        MissionItemSpec,
    )

    sitl["server"].stop()  # one ground station at a time on the API link
    vehicle: Px4 = sitl["px4"]
    link = RoverControl(
        f"udpin://127.0.0.1:{vehicle.api_port}",
        ControlHooks(
            save_samples=lambda *_: None, save_progress=lambda *_: None, finish=lambda *_: None
        ),
        connect_timeout_s=30,
    )
    link.start()
    try:
        wait_for(lambda: link.snapshot()["home"] and link.snapshot()["lat"], 60, "home")
        lat, lon = link.snapshot()["lat"], link.snapshot()["lon"]

        def at(seq: int, command: int, north: float) -> MissionItemSpec:
            return MissionItemSpec(
                seq,
                FRAME_GLOBAL_RELATIVE_ALT_INT,
                command,
                int(seq == 0),
                1,
                0.0,
                0.5 if command == NAV_WAYPOINT else 0.0,
                0.0,
                math.nan,
                round((lat + north / 111_320) * 1e7),
                round(lon * 1e7),
                0.0,
            )

        with pytest.raises(Conflict) as refused:
            asyncio.run(link.call(link.upload([at(0, NAV_TAKEOFF, 0.0), at(1, NAV_WAYPOINT, 5.0)])))
        assert refused.value.detail.startswith("the vehicle stored the mission but will not run it")
    finally:
        link.stop()
        sitl["server"].start()
