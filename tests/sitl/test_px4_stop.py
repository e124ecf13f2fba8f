"""Stop means stop, and an end is an end, on the real PX4 rover (SIH Ackermann, SITL).

PX4 starts facing north on cell (4, 7), a tree two cells ahead of it; the round leaves
southwards, and no turn fits in front of the tree: the upload backs the rover out
(PX4's MANUAL mode, the sticks backwards) and the round sets off from there. Stop at a
spray stop: for 60 s after, PX4 reports itself disarmed, its pump output off, no other
mission stored, and the rover where it stood. Then a mission driven to its end: for 60 s
after, the rover stays within 1 m of where it stopped (a disarmed SIH rover coasts on
almost without friction: 13 m and 41.6 m once, when the end came at speed).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from app.rover.geo import distance_m
from planner import GeoReference
from tests.waiting import wait_for

from .px4 import build_dir, stack
from .test_px4_rover import FIELD, LAT0, LON0, ready

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

HOME, TARGET = (4, 7), (10, 7)
SPRAYED = (3, 12)  # from around TARGET, across the crop: spray stops on the way
INSTANCE = 4
WATCH_S = 60.0


@pytest.fixture(scope="module")
def sitl(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    build_dir()
    data = tmp_path_factory.mktemp("sitl-stop")
    with stack(FIELD, HOME, GeoReference(LAT0, LON0, 1.0), INSTANCE, data) as (vehicle, server):
        with server.client() as api:
            field = api.post(
                "/api/fields", json={"name": "sitl stop", "grid": FIELD, "lat": LAT0, "lon": LON0}
            ).json()
            yield {"api": api, "px4": vehicle, "field": field, "server": server}


def planned(api: httpx.Client, field_id: int, start: tuple[int, int], target: tuple[int, int]):  # type: ignore[no-untyped-def]
    plan = api.post(
        f"/api/fields/{field_id}/plans", json={"start": list(start), "target": list(target)}
    ).json()
    wait_for(
        lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done", 120, "plan"
    )
    return plan["id"]


def watch(api: httpx.Client, seconds: float) -> list[dict[str, Any]]:
    """The rover's state as PX4 reports it, twice a second for ``seconds``."""
    seen, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        seen.append(api.get("/api/rover").json())
        time.sleep(0.5)
    return seen


def rover_cell(api: httpx.Client) -> tuple[int, int]:
    state = api.get("/api/rover").json()
    r, c = GeoReference(LAT0, LON0, 1.0).latlon_to_cell([state["lat"]], [state["lon"]])
    return int(r[0]), int(c[0])


def ended(api: httpx.Client, mission: dict[str, Any]) -> dict[str, Any]:
    return wait_for(  # type: ignore[no-any-return]
        lambda: (m := api.get(f"/api/missions/{mission['id']}").json())["state"] != "running" and m,
        60 + 4 * mission["seconds"],
        "the mission to end",
        every=0.5,
    )


def test_px4_backs_out_of_a_cramped_start_and_ends_standing_still(sitl: dict[str, Any]) -> None:
    """Facing the tree, no turn onto the round fits: the upload backs the rover out, the
    round is driven to its end, braked in HOLD before the disarm, and then it stays put."""
    api: httpx.Client = sitl["api"]
    plan = planned(api, sitl["field"]["id"], HOME, TARGET)
    state = wait_for(lambda: ready(api), 90, "PX4's link, GPS fix and home")
    assert abs(state["heading"]) < 20 or abs(state["heading"] - 360) < 20  # it faces north
    cramped = api.get(f"/api/plans/{plan}/rounds/1/mission/preview")
    assert cramped.status_code == 409 and "backs the rover out" in cramped.json()["detail"]
    before = (state["lat"], state["lon"])
    up = api.post(f"/api/plans/{plan}/rounds/1/mission")
    assert up.status_code == 201, up.text + sitl["px4"].log()[-2000:]
    mission = up.json()
    backed = api.get("/api/rover").json()
    moved = distance_m(before, (backed["lat"], backed["lon"]))
    print(
        f"\nPX4 backed out {moved:.2f} m, heading {state['heading']:.0f} -> {backed['heading']:.0f}"
    )
    # Asked 1.5 m back: 1.56 m on a quiet machine, 1.28 m once under a loaded one (the
    # stick stream and the position lag); the upload routed from where it stopped (201
    # above) is what shows there was room.
    assert 1.0 < moved < 4.5 and backed["armed"] is False
    assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
    done = ended(api, mission)
    assert done["state"] == "complete", done
    end = api.get("/api/rover").json()
    assert end["armed"] is False
    after = watch(api, WATCH_S)
    drift = max(distance_m((end["lat"], end["lon"]), (s["lat"], s["lon"])) for s in after)
    print(f"PX4 after the mission's end: {drift:.2f} m from where it stopped in {WATCH_S:.0f} s")
    assert drift < 1.0 and not any(s["armed"] for s in after)
    assert all(s["moved_after_end_m"] is None for s in after)
    cruise = api.get(f"/api/cruises/{done['cruise_id']}").json()
    assert "after_end" not in cruise["extra"] and cruise["status"] == "complete"


def test_px4_stop_while_spraying_is_absolute(sitl: dict[str, Any]) -> None:
    api: httpx.Client = sitl["api"]
    wait_for(lambda: ready(api), 30, "PX4")
    plan = planned(api, sitl["field"]["id"], rover_cell(api), SPRAYED)
    up = api.post(f"/api/plans/{plan}/rounds/1/mission")
    assert up.status_code == 201, up.text
    mission = up.json()
    assert mission["stops"], "the default pump cannot water this route on the move"
    assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
    wait_for(
        lambda: (
            (s := api.get("/api/rover").json())["phase"] == "spraying"
            and (s["hold_left_s"] or 0) > 3
        ),
        120,
        "a spray stop",
        every=0.2,
    )
    stopped = api.post(f"/api/missions/{mission['id']}/stop")
    assert stopped.status_code == 200, stopped.text
    assert stopped.json()["state"] == "stopped"
    after = watch(api, WATCH_S)
    first = after[0]
    assert all(s["connected"] for s in after)
    assert not any(s["armed"] for s in after), "armed again after Stop"
    assert max(s["pump"] for s in after) == 0.0, "the pump ran after Stop"
    assert {(s["mission_total"], s["vehicle_mission"]) for s in after} == {
        (first["mission_total"], first["vehicle_mission"])
    }, "a mission reached PX4 after Stop"
    drift = max(distance_m((first["lat"], first["lon"]), (s["lat"], s["lon"])) for s in after)
    print(
        f"\nPX4 after Stop: {WATCH_S:.0f} s disarmed, pump off, {drift:.2f} m from where it stood"
    )
    assert drift < 1.0
    assert all(s["phase"] == "stopped" and s["holding"] is None for s in after)
