"""One click to the rover, end to end: `fieldant serve` and `fieldant sim-rover` over UDP.

The pump of these runs is large (1.5 L/s) so that the stops the ground station makes
last a second or two: they run on the wall clock, while the simulator's own clock runs
faster.
"""

from __future__ import annotations

import json
import math
import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from planner import GeoReference, drought_truth, parse_text
from tests.data import FARM
from tests.rovers import (
    ENV,
    LAT0,
    LON0,
    START,
    TARGET,
    connected,
    rover_args,
    sim_rover,
)
from tests.server import Server, free_port, free_udp_port
from tests.waiting import wait_for

pytestmark = pytest.mark.slow


def make_server(data: Path, port: int, **settings: str) -> Server:
    return Server(
        data, free_port(), FIELDANT_ROVER_URL=f"udpin://127.0.0.1:{port}", **{**ENV, **settings}
    )


@contextmanager
def own_server(data: Path, **settings: str) -> Iterator[tuple[Server, int]]:
    """A server of the test's own with these settings (FIELDANT_* variables), the test
    farm in ``data`` for the simulator's truth, and the UDP port its rover link listens on."""
    port = free_udp_port()
    (data / "farm.txt").write_text("\n".join(FARM) + "\n")
    server = make_server(data, port, **settings)
    server.start()
    try:
        yield server, port
    finally:
        server.stop()


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    data = tmp_path_factory.mktemp("rover")
    port = free_udp_port()
    server = make_server(data, port)
    server.start()
    (data / "farm.txt").write_text("\n".join(FARM) + "\n")
    try:
        with server.client() as api:
            yield {"api": api, "port": port, "data": data, "server": server}
    finally:
        server.stop()


@pytest.fixture(autouse=True)
def rover_gone_after(request: pytest.FixtureRequest) -> Iterator[None]:
    """After a test on the module's server, wait until its link has lost that test's
    rover: otherwise the next test's `connected` can pass on the stale state of a rover
    that has exited (it stood on the same start cell), and its first upload goes to the
    dead rover's address (a CI flake: "the upload ... timed out")."""
    yield
    if "stack" not in request.fixturenames:
        return
    api: httpx.Client = request.getfixturevalue("stack")["api"]
    wait_for(lambda: not api.get("/api/rover").json()["connected"], 15, "the rover to be gone")


def planned_round(api: httpx.Client) -> tuple[dict[str, Any], dict[str, Any]]:
    field = api.post(
        "/api/fields", json={"name": "plot", "grid": FARM, "lat": LAT0, "lon": LON0}
    ).json()
    body = {
        "start": list(START),
        "target": list(TARGET),
        "seed": 1,
        "colony": {"ants": 30, "iterations": 30},
    }
    plan = api.post(f"/api/fields/{field['id']}/plans", json=body).json()
    wait_for(
        lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done", 60, "the plan"
    )
    return field, api.get(f"/api/plans/{plan['id']}").json()


def ended(api: httpx.Client, mission_id: int) -> dict[str, Any] | None:
    m = api.get(f"/api/missions/{mission_id}").json()
    return m if m["state"] not in ("uploaded", "running") else None


def test_upload_drive_record_and_plan_again(stack: dict[str, Any]) -> None:
    api: httpx.Client = stack["api"]
    field, plan = planned_round(api)
    result = plan["results"][0]
    assert result["drive"]["incursion_m"] == 0.0 and result["drive_error"] is None
    with sim_rover(*rover_args(stack["data"]), speedup=4, port=stack["port"]):
        state = wait_for(lambda: connected(api), 20, "the rover link")
        assert state["url"] == f"udpin://127.0.0.1:{stack['port']}"
        assert state["mode"] == "HOLD" and not state["armed"] and state["pump"] == 0.0
        assert set(state) >= {"battery", "mission_state", "holding", "lost_for_s"}
        with api.stream("GET", "/api/rover/events") as stream:
            first = next(line for line in stream.iter_lines() if line.startswith("data: "))
        event = json.loads(first[6:])
        assert event["connected"] and event["lat"] == state["lat"]
        preview = api.get(f"/api/plans/{plan['id']}/rounds/1/mission/preview").json()
        up = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
        assert up.status_code == 201, up.text
        mission = up.json()
        assert mission["verified"] and mission["state"] == "uploaded"
        assert mission["count"] == preview["count"] and mission["waypoints"] >= 2
        assert len(mission["checksum"]) == 8 and len(mission["stops"]) == preview["stops"]
        assert mission["distance_m"] == preview["distance_m"] > 5
        assert mission["litres"] == pytest.approx(result["drive"]["litres"], rel=0.05)
        assert api.get("/api/rover").json()["mission_id"] == mission["id"]
        again = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
        assert again.status_code == 201  # uploading anew while parked is fine
        mission = again.json()
        started = api.post(f"/api/missions/{mission['id']}/start")
        assert started.status_code == 200 and started.json()["state"] == "running"
        busy = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
        assert busy.status_code == 409 and "stop it first" in busy.json()["detail"]
        holds = set()

        def finished() -> dict[str, Any] | None:
            holds.add(api.get("/api/rover").json()["holding"])
            return ended(api, mission["id"])

        done = wait_for(finished, 180, "the mission to end", every=0.1)
        assert done["state"] == "complete" and done["cruise_id"] is not None
        assert "spray" in holds  # the ground station held the rover to spray
        after = wait_for(
            lambda: (s := api.get("/api/rover").json())["armed"] is False and s, 10, "disarm"
        )
        assert after["recording"] is False and after["mission_id"] is None
        assert after["pump"] == 0.0
        refused = api.post(f"/api/missions/{mission['id']}/stop")
        assert refused.status_code == 409 and "has ended (complete)" in refused.json()["detail"]
    cruises = api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
    assert len(cruises) == 1
    cruise = cruises[0]
    assert cruise["mode"] == "driven" and cruise["status"] == "complete"
    assert cruise["path"][0] == list(START)
    assert max(abs(a - b) for a, b in zip(cruise["path"][-1], TARGET, strict=True)) <= 1
    assert cruise["extra"]["incursion_m"] == 0.0
    track = cruise["extra"]["track"]
    assert len(track) > 50 and max(row[3] for row in track) == 1.0 and track[-1][3] == 0.0
    assert all(a[0] <= b[0] for a, b in zip(track, track[1:], strict=False))
    assert cruise["litres"] > 0.3 * result["drive"]["litres"]
    irrigated = {tuple(c) for c in cruise["irrigated"]}
    planned = {tuple(c) for c in result["path"]}
    assert len(irrigated) >= len(planned) // 2
    assert all(min(max(abs(a - p), abs(b - q)) for p, q in planned) <= 2 for a, b in irrigated)
    readings = api.get(f"/api/fields/{field['id']}/readings", params={"sensor_id": "rover"}).json()[
        "items"
    ]
    assert len(readings) == cruise["readings_taken"] > 5
    cells = [(r["row"], r["col"]) for r in readings]
    assert len(cells) == len(set(cells))  # one reading per cell and cruise
    truth = drought_truth(parse_text("\n".join(FARM)), 0)
    # Each reading is the truth of the cell it was taken in, but for cells where the mean
    # mixes in readings taken just across the border (the sensor reads between positions).
    matches = [abs(r["drought"] - truth[r["row"], r["col"]]) < 0.02 for r in readings]
    assert np.mean(matches) > 0.7
    second = api.post(
        f"/api/fields/{field['id']}/plans",
        json={
            "start": list(START),
            "target": list(TARGET),
            "colony": {"ants": 20, "iterations": 10},
        },
    ).json()
    wait_for(
        lambda: api.get(f"/api/jobs/{second['job']['id']}").json()["state"] == "done",
        60,
        "the second plan",
    )
    first = api.get(f"/api/plans/{second['id']}").json()["results"][0]
    assert first["loss_unexplored"] == 0.5 and first["weights"] == [0.25, 0.25, 0.1, 0.4]


def test_no_rover_is_a_503_naming_the_url(tmp_path: Path) -> None:
    url = f"udpin://127.0.0.1:{free_udp_port()}"
    server = Server(
        tmp_path, free_port(), FIELDANT_ROVER_URL=url, **{**ENV, "FIELDANT_ROVER_TIMEOUT_S": "2"}
    )
    server.start()
    try:
        with server.client() as api:
            _, plan = planned_round(api)
            r = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
            assert r.status_code == 503 and r.json()["type"] == "rover_unavailable"
            assert r.json()["detail"] == f"no rover answered on {url} within 2 s"
            assert api.get("/api/rover").json()["connected"] is False
            assert api.post("/api/missions/99/start").status_code == 404
            assert api.post(f"/api/plans/{plan['id'] + 9}/rounds/1/mission").status_code == 404
    finally:
        server.stop()


def test_a_refused_item_is_a_409_with_the_mavlink_result(stack: dict[str, Any]) -> None:
    api: httpx.Client = stack["api"]
    _, plan = planned_round(api)
    with sim_rover(*rover_args(stack["data"], "--refuse-item", "2"), port=stack["port"]):
        wait_for(lambda: connected(api), 20, "the rover link")
        r = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
        assert r.status_code == 409, r.text
        detail = r.json()["detail"]
        assert (
            detail == "the vehicle refused the mission at item 2 (NAV_WAYPOINT): MAV_MISSION_DENIED"
        )


def test_a_read_back_mismatch_is_a_409_naming_the_item(stack: dict[str, Any]) -> None:
    api: httpx.Client = stack["api"]
    _, plan = planned_round(api)
    with sim_rover(*rover_args(stack["data"], "--corrupt-item", "2"), port=stack["port"]):
        wait_for(lambda: connected(api), 20, "the rover link")
        r = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
        assert r.status_code == 409, r.text
        assert r.json()["detail"] == (
            "read-back mismatch: item 2 (NAV_WAYPOINT): param2 sent 0.5, read back 1.5"
        )


def test_first_waypoint_far_from_the_rover_is_refused(stack: dict[str, Any]) -> None:
    api: httpx.Client = stack["api"]
    _, plan = planned_round(api)
    far_home = f"{LAT0 + 0.01},{LON0}"  # about 1.1 km north
    with sim_rover(*rover_args(stack["data"], home=far_home), port=stack["port"]):
        wait_for(lambda: connected(api, near=(LAT0 + 0.01, LON0)), 20, "the far rover")
        r = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
        assert r.status_code == 409
        assert "m from the rover (limit 50 m)" in r.json()["detail"]
        assert float(r.json()["detail"].split(" is ")[1].split(" m")[0]) > 1000


def test_stop_holds_and_a_vehicle_gone_too_long_interrupts(stack: dict[str, Any]) -> None:
    api: httpx.Client = stack["api"]
    field, plan = planned_round(api)
    with sim_rover(*rover_args(stack["data"]), speedup=1, port=stack["port"]) as (_, sim):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
        api.post(f"/api/missions/{mission['id']}/start")
        wait_for(
            lambda: (api.get("/api/rover").json()["mission_current"] or 0) >= 4, 30, "progress"
        )
        stopped = api.post(f"/api/missions/{mission['id']}/stop")
        assert stopped.status_code == 200, stopped.text
        assert stopped.json()["stop_method"] == "hold" and stopped.json()["state"] == "stopped"
        state = wait_for(
            lambda: (s := api.get("/api/rover").json())["armed"] is False and s, 10, "disarm"
        )
        assert state["mode"] == "HOLD" and state["pump"] == 0.0
        assert api.post(f"/api/missions/{mission['id']}/stop").status_code == 409
        os.kill(sim.pid, signal.SIGSTOP)  # a frozen vehicle: no message at all
        try:
            gone = wait_for(lambda: api.get("/api/rover").json()["lost_for_s"], 10, "the loss")
            assert gone > 0
        finally:
            os.kill(sim.pid, signal.SIGCONT)
    cruises = {
        c["extra"]["mission_id"]: c
        for c in api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
    }
    stopped_cruise = cruises[mission["id"]]
    assert stopped_cruise["status"] == "stopped"
    assert 0 < len(stopped_cruise["path"]) < len(plan["results"][0]["path"])


def test_a_server_killed_mid_mission_takes_it_up_again(tmp_path: Path) -> None:
    """kill -9 of the server while the rover drives: the restarted server reconciles."""
    port = free_udp_port()
    (tmp_path / "farm.txt").write_text("\n".join(FARM) + "\n")
    server = make_server(tmp_path, port)
    server.start()
    with sim_rover(*rover_args(tmp_path), speedup=1, port=port):
        try:
            with server.client() as api:
                field, plan = planned_round(api)
                wait_for(lambda: connected(api), 20, "the rover link")
                mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
                assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
                wait_for(
                    lambda: (api.get("/api/rover").json()["mission_current"] or 0) >= 4,
                    30,
                    "progress",
                )
            server.kill()
            server.start()
            with server.client() as api:
                state = wait_for(
                    lambda: (s := api.get("/api/rover").json())["recording"] and s,
                    30,
                    "the recording to resume",
                )
                assert state["mission_id"] == mission["id"]
                assert api.get(f"/api/missions/{mission['id']}").json()["state"] == "running"
                stop = api.post(f"/api/missions/{mission['id']}/stop")
                assert stop.status_code == 200 and stop.json()["state"] == "stopped", stop.text
                cruise = api.get(f"/api/fields/{field['id']}/cruises").json()["items"][-1]
                assert cruise["extra"]["mission_id"] == mission["id"]
                times = [row[0] for row in cruise["extra"]["track"]]
                assert times[-1] - times[0] > 5  # the track from before the kill is kept
        finally:
            server.stop()


def test_a_rover_that_runs_off_its_route_is_put_back_on_it(stack: dict[str, Any]) -> None:
    """As PX4's rover did in SITL: it misses a waypoint and drives straight on for good.

    The link holds it once it is ``rover_off_route_m`` (3 m) off the part it drives and
    sends the rest of the part from where it stands: the mission still completes, and
    the track never strays far."""
    api: httpx.Client = stack["api"]
    field, plan = planned_round(api)
    args = rover_args(stack["data"], "--runaway-after", "3")
    with sim_rover(*args, speedup=4, port=stack["port"]):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        done = wait_for(lambda: ended(api, mission["id"]), 120, "the mission to end")
    assert done["state"] == "complete", done
    cruise = next(
        c
        for c in api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
        if c["extra"]["mission_id"] == mission["id"]
    )
    georef = GeoReference(LAT0, LON0, 1.0)
    track = np.array(cruise["extra"]["track"])
    r, c = georef.latlon_to_grid(track[:, 1], track[:, 2])
    grid = parse_text("\n".join(FARM))
    inside = (r >= -1) & (r <= grid.shape[0] + 1) & (c >= -1) & (c <= grid.shape[1] + 1)
    assert inside.all()  # without the guard it leaves the field and never comes back
    log = stack["server"].log.read_text()
    assert "off its route" in log


def test_a_waypoint_passed_wide_of_is_taken_as_passed(stack: dict[str, Any]) -> None:
    """As PX4's rover did in SITL: it passes a waypoint outside its acceptance radius and
    follows that leg's extension. The link takes the waypoint as passed once the rover is
    beyond it and moves PX4 on to the next item: no detour, no recovery. Once: the rover
    answers in its 1 Hz MISSION_CURRENT stream, and by then it may have moved on (a
    client that repeats the request while the answer names another item, as MAVSDK's
    set_current_mission_item does, sends it back)."""
    api: httpx.Client = stack["api"]
    field, plan = planned_round(api)
    seen = len(stack["server"].log.read_text())  # the module's tests share the server
    rover_log = stack["data"] / "passed-wide-rover.log"
    args = rover_args(stack["data"], "--miss-after", "3")
    with sim_rover(*args, speedup=4, port=stack["port"], log=rover_log):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        done = wait_for(lambda: ended(api, mission["id"]), 120, "the mission to end")
    assert done["state"] == "complete", done
    log = stack["server"].log.read_text()[seen:]
    moved_on = log.count("outside PX4's acceptance radius: going on")
    assert moved_on >= 1
    assert rover_log.read_text().count("MISSION_SET_CURRENT") == moved_on
    assert "off its route" not in log
    cruise = next(
        c
        for c in api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
        if c["extra"]["mission_id"] == mission["id"]
    )
    # No detour: it drives about what the forecast says (a runaway adds metres).
    assert cruise["extra"]["metres"] < 1.1 * mission["forecast"]["metres"] + 1.0


def test_a_wide_pass_whose_way_back_nears_no_go_ground_is_turned_onto_the_leg(
    tmp_path: Path,
) -> None:
    """Moved on after a waypoint passed wide, PX4 steers from where it is at the next leg,
    and once cut across a tree's corner that way. Where the model of that way comes
    closer to no-go ground than FIELDANT_ROVER_REJOIN_CLEARANCE_M (here: any way at
    all), the link holds the rover and sends the part on from the next waypoint with a
    turn onto its leg, instead of MISSION_SET_CURRENT."""
    with own_server(tmp_path, FIELDANT_ROVER_REJOIN_CLEARANCE_M="100") as (server, port):
        rover_log = tmp_path / "rejoin-rover.log"
        with (
            server.client() as api,
            sim_rover(
                *rover_args(tmp_path, "--miss-after", "3"), speedup=4, port=port, log=rover_log
            ),
        ):
            field, plan = planned_round(api)
            wait_for(lambda: connected(api), 20, "the rover link")
            mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
            assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
            done = wait_for(lambda: ended(api, mission["id"]), 120, "the mission to end")
            assert done["state"] == "complete", done
            cruise = api.get(f"/api/fields/{field['id']}/cruises").json()["items"][-1]
        log = server.log.read_text()
        assert "holding it and turning it onto that leg" in log
        assert "off its route" not in log
        # No set-current for the waypoint it turned past; any later plain move-on has one.
        assert rover_log.read_text().count("MISSION_SET_CURRENT") == log.count(": going on")
        # The turn onto the leg behind it is at most one loop at the 1.5 m radius this
        # rover turns at (measured: 9 m on a 15 m route); nothing else is driven extra.
        turns = log.count("turning it onto that leg")
        loop = 2 * math.pi * 1.5
        assert cruise["extra"]["metres"] < mission["forecast"]["metres"] + turns * loop + 1.5


def test_a_rover_that_stands_still_mid_mission_ends_it_interrupted(tmp_path: Path) -> None:
    """A rover whose wheels stop turning mid-part (stuck, or disarmed in MISSION mode as
    PX4 once was) leaves its mission "active" for ever: after
    FIELDANT_ROVER_STALL_TIMEOUT_S without moving, the link holds and disarms it and ends
    the mission interrupted, saying why; the cruise is recorded up to there."""
    with own_server(tmp_path, FIELDANT_ROVER_STALL_TIMEOUT_S="4") as (server, port):
        with (
            server.client() as api,
            sim_rover(*rover_args(tmp_path, "--stall-after", "4"), speedup=4, port=port),
        ):
            field, plan = planned_round(api)
            wait_for(lambda: connected(api), 20, "the rover link")
            mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
            assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
            began = time.monotonic()
            done = wait_for(lambda: ended(api, mission["id"]), 60, "the mission to end")
            took = time.monotonic() - began
            wait_for(lambda: api.get("/api/rover").json()["armed"] is False, 10, "a disarm")
            cruise = api.get(f"/api/fields/{field['id']}/cruises").json()["items"][-1]
        assert done["state"] == "interrupted", done
        assert "the rover has not moved for" in done["reason"], done
        assert took < 30  # four seconds after it stuck, not the mission's own length
        assert cruise["status"] == "interrupted" and cruise["extra"]["metres"] > 0


def started(api: httpx.Client, plan: dict[str, Any]) -> tuple[dict[str, Any], httpx.Response]:
    """Round 1 of ``plan`` uploaded to the linked rover and started: the mission and the
    start's answer."""
    wait_for(lambda: connected(api), 20, "the rover link")
    mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
    return mission, api.post(f"/api/missions/{mission['id']}/start")


def armings(record: Path) -> list[int]:
    """From the simulator's record: for each time it was armed, the arm requests it had
    denied by then (in all)."""
    out, armed = [], False
    for row in (json.loads(line) for line in record.read_text().splitlines() if line):
        if row["armed"] and not armed:
            out.append(row["denials"])
        armed = row["armed"]
    return out


def test_the_next_part_asks_again_while_the_vehicle_denies_arming_for_a_moment(
    tmp_path: Path,
) -> None:
    """A rover disarmed during a stop (it crept) is armed for the next part; while PX4
    denies that arming for a moment the pilot asks again, as at the start, and the
    mission completes. Denied five times, a second apart, at every arming: more than
    the four tries an upload of the next part gets (with four, the part failed
    "interrupted": tried). The pump is small, so that every spray stop lasts long
    enough (16-22 s of the simulator's clock) for the creep to reach 1.5 m."""
    record = tmp_path / "record-next-part-denied.jsonl"
    args = rover_args(
        tmp_path, "--hold-creep", "1.0", "--deny-arming", "5", "--record", str(record)
    )
    with own_server(tmp_path, FIELDANT_PUMP_L_PER_S="0.2") as (server, port):
        with server.client() as api, sim_rover(*args, speedup=4, port=port):
            _, plan = planned_round(api)
            mission, start = started(api, plan)
            assert start.status_code == 200, start.text
            assert mission["part_count"] > 1
            done = wait_for(lambda: ended(api, mission["id"]), 240, "the mission to end")
    assert done["state"] == "complete", done
    arms = armings(record)
    # Armed at the start after five denials, then again after each disarm at a creeping
    # stop, each time after five more.
    assert len(arms) >= 2, arms
    assert all(denied >= 5 * k for k, denied in enumerate(arms, start=1)), arms


def test_a_start_asks_again_while_the_vehicle_denies_arming_for_a_moment(
    stack: dict[str, Any],
) -> None:
    """PX4 denies arming while a health check fails, on a busy machine for a moment (a
    CI campaign was refused so): the start asks again and the mission runs."""
    api: httpx.Client = stack["api"]
    _, plan = planned_round(api)
    record = stack["data"] / "record-start-denied.jsonl"
    args = rover_args(stack["data"], "--deny-arming", "2", "--record", str(record))
    with sim_rover(*args, speedup=4, port=stack["port"]):
        mission, start = started(api, plan)
        assert start.status_code == 200, start.text
        assert start.json()["state"] == "running"
        wait_for(lambda: api.get("/api/rover").json()["armed"], 10, "the rover armed")
        assert armings(record)[0] >= 2  # armed once it had denied twice
        assert api.post(f"/api/missions/{mission['id']}/stop").status_code == 200


def test_a_lasting_arming_denial_fails_the_start_in_the_vehicles_words(tmp_path: Path) -> None:
    """Denied for longer than FIELDANT_ROVER_ARM_WAIT_S: a 409 in PX4's words, and the
    mission stays uploaded, to be started again."""
    record = tmp_path / "record.jsonl"
    with own_server(tmp_path, FIELDANT_ROVER_ARM_WAIT_S="2") as (server, port):
        with (
            server.client() as api,
            sim_rover(
                *rover_args(tmp_path, "--deny-arming", "100", "--record", str(record)),
                speedup=4,
                port=port,
            ),
        ):
            mission, start = started(api, planned_round(api)[1])
            assert start.status_code == 409, start.text
            detail = start.json()["detail"]
            assert detail.startswith("the rover refused to start: COMMAND_DENIED"), detail
            # The simulator's words end at STATUSTEXT's 50 characters (PX4 sends more in chunks).
            assert "(Arming denied: Resolve system health failures" in detail, detail
            assert api.get(f"/api/missions/{mission['id']}").json()["state"] == "uploaded"
            assert api.get("/api/rover").json()["armed"] is False
            time.sleep(1.0)  # any asking still under way would show now
    rows = [json.loads(line) for line in record.read_text().splitlines() if line]
    # Asked about once a second for the two seconds allowed (MAVSDK may send a request
    # twice), then no more; never armed.
    assert 2 <= rows[-1]["denials"] <= 6 and not any(r["armed"] for r in rows)


def test_a_rover_parked_at_the_target_is_driven_to_the_next_start(
    stack: dict[str, Any],
) -> None:
    """After a cruise the rover stands at its target, away from where the next cruise
    starts (on a farm, farther than the 50 m an upload accepts). A transit drives it
    there, pump off, and is recorded as a cruise without water; then the round uploads
    setting off where the rover is."""
    api: httpx.Client = stack["api"]
    field, _ = planned_round(api)
    start = (9, 5)  # the open ground south of the crop: room to turn round
    body = {"start": list(start), "target": list(TARGET), "seed": 1}
    body["colony"] = {"ants": 30, "iterations": 30}
    plan = api.post(f"/api/fields/{field['id']}/plans", json=body).json()
    wait_for(lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done", 60, "")
    georef = GeoReference(LAT0, LON0, 1.0)
    lat, lon = georef.cell_to_latlon(np.array([TARGET[0]]), np.array([TARGET[1]]))
    parked = (float(lat[0]), float(lon[0]))
    home = f"{parked[0]},{parked[1]}"
    with sim_rover(*rover_args(stack["data"], home=home), speedup=4, port=stack["port"]):
        wait_for(lambda: connected(api, parked), 20, "the rover link")
        to_water = api.post(f"/api/fields/{field['id']}/transit", json={"to": [0, 0]})
        assert to_water.status_code == 422 and "(0, 0) is on water" in to_water.text
        up = api.post(f"/api/fields/{field['id']}/transit", json={"to": list(start)})
        assert up.status_code == 201, up.text
        transit = up.json()
        assert transit["plan_id"] is None and transit["round"] == 0 and transit["litres"] == 0
        assert api.post(f"/api/missions/{transit['id']}/start").status_code == 200
        again = api.post(f"/api/fields/{field['id']}/transit", json={"to": list(start)})
        assert again.status_code == 409 and "a mission is running" in again.text
        done = wait_for(lambda: ended(api, transit["id"]), 120, "the transit to end")
        assert done["state"] == "complete", done
        rover = api.get("/api/rover").json()
        r, c = georef.latlon_to_grid(np.array([rover["lat"]]), np.array([rover["lon"]]))
        assert np.hypot(r[0] - 0.5 - start[0], c[0] - 0.5 - start[1]) < 1.5
        cruise = api.get(f"/api/cruises/{done['cruise_id']}").json()
        assert cruise["status"] == "complete" and cruise["litres"] == 0
        assert cruise["irrigated"] == [] and cruise["extra"]["metres"] > 5
        up = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
        assert up.status_code == 201, up.text  # the round sets off where the rover is


def test_a_stop_passed_wide_of_is_held_where_the_rover_is(stack: dict[str, Any]) -> None:
    """As PX4's rover did in SITL: coming into a spray stop on a sharp turn, it missed
    the part's last waypoint and drove straight on, spraying, until the guard put it back
    3 m later (a 12 m loop, 1.5x the forecast litres). The link takes the stop as reached
    once the rover is past it: HOLD there, the pump as the stop wants it, the stop's
    seconds, the next part from where it stands."""
    api: httpx.Client = stack["api"]
    field, plan = planned_round(api)
    seen = len(stack["server"].log.read_text())
    rover_log = stack["data"] / "missed-stop-rover.log"
    with sim_rover(
        *rover_args(stack["data"], "--miss-stop"), speedup=4, port=stack["port"], log=rover_log
    ):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
        assert mission["stops"], "the test needs a route with a stop"
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        done = wait_for(lambda: ended(api, mission["id"]), 120, "the mission to end")
    assert done["state"] == "complete", done
    log = stack["server"].log.read_text()[seen:]
    assert "rover passed the stop at item" in log
    assert "off its route" not in log
    cruise = next(
        c
        for c in api.get(f"/api/fields/{field['id']}/cruises").json()["items"]
        if c["extra"]["mission_id"] == mission["id"]
    )
    forecast = mission["forecast"]
    assert cruise["extra"]["metres"] < 1.1 * forecast["metres"] + 1.0  # no loop back
    pump = plan["params"]["pump_l_per_s"]
    standing = sum(s["seconds"] for s in mission["stops"] if not s["refill"]) * pump
    assert cruise["litres"] >= 0.9 * standing  # the stops' water came out (4x clock on the move)


def test_a_rover_running_into_keep_out_ground_is_held_at_once(tmp_path: Path) -> None:
    """With the off-route limit and the turn back after a wide pass out of the way, the
    field's own ground stops a runaway: the rover is held once it is
    FIELDANT_ROVER_KEEP_OUT_M into water or obstacles, or FIELDANT_ROVER_EDGE_M beyond
    the field's edge."""
    with own_server(
        tmp_path,
        FIELDANT_ROVER_OFF_ROUTE_M="100",
        FIELDANT_ROVER_KEEP_OUT_M="0.25",
        FIELDANT_ROVER_EDGE_M="0.5",
        FIELDANT_ROVER_REJOIN_CLEARANCE_M="-10",  # the runaway is not turned back first
    ) as (server, port):
        with (
            server.client() as api,
            sim_rover(*rover_args(tmp_path, "--runaway-after", "3"), speedup=4, port=port),
        ):
            field, plan = planned_round(api)
            wait_for(lambda: connected(api), 20, "the rover link")
            mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
            assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
            done = wait_for(lambda: ended(api, mission["id"]), 120, "the mission to end")
            assert done["state"] == "complete", done
            cruise = api.get(f"/api/fields/{field['id']}/cruises").json()["items"][-1]
        grid = parse_text("\n".join(FARM))
        track = np.array(cruise["extra"]["track"])
        r, c = GeoReference(LAT0, LON0, 1.0).latlon_to_grid(track[:, 1], track[:, 2])
        from planner.clearance import beyond_edge

        # This runaway leaves across the field's edge (water and obstacles: test_guard).
        off_field = float(beyond_edge(grid, r - 0.5, c - 0.5).max())
        assert 1.5 < off_field < 2.5  # past the headland and 1 m more; held within a metre
        assert cruise["extra"]["off_field_m"] == pytest.approx(off_field, abs=0.01)
        assert "m beyond the field's edge, heading for" in server.log.read_text()


def test_a_rover_coasting_at_a_stop_is_held_where_it_rolled_to(stack: dict[str, Any]) -> None:
    """PX4's SIH rover rolled on 0.5 m after a part ended and then drove back to its hold
    point in a loop at cruise speed: the link moves the hold point to the coasting rover
    (DO_REPOSITION), so it never loops and sprays where it stands."""
    api: httpx.Client = stack["api"]
    field, plan = planned_round(api)
    seen = len(stack["server"].log.read_text())
    # At 2x the sim's clock, a 0.4 m/s coast moves as far between two looks of the link
    # (10 a second) as PX4's 0.6 m/s in real time.
    args = rover_args(stack["data"], "--hold-coast", "0.4")
    with sim_rover(*args, speedup=2, port=stack["port"], log=stack["data"] / "sim-coast.log"):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
        assert mission["part_count"] > 1  # it has stops between parts
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        done = wait_for(lambda: ended(api, mission["id"]), 120, "the mission to end")
    assert done["state"] == "complete", done
    log = stack["server"].log.read_text()[seen:]
    assert "moving during a stop" not in log and "could not move the hold point" not in log
    assert "hold point moved" in (stack["data"] / "sim-coast.log").read_text()


def test_a_rover_creeping_during_a_stop_is_disarmed_and_armed_for_the_next_part(
    stack: dict[str, Any],
) -> None:
    """PX4's rover loitering back to its hold point once drove 5 m into a pond during a
    refill stop: a rover that moves during a stop is disarmed, and armed again to drive
    the next part."""
    api: httpx.Client = stack["api"]
    field, plan = planned_round(api)
    with sim_rover(
        *rover_args(stack["data"], "--hold-creep", "1.0"), speedup=4, port=stack["port"]
    ):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = api.post(f"/api/plans/{plan['id']}/rounds/1/mission").json()
        assert mission["part_count"] > 1  # it has stops between parts
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        done = wait_for(lambda: ended(api, mission["id"]), 120, "the mission to end")
    assert done["state"] == "complete", done
    log = stack["server"].log.read_text()
    assert "moving during a stop" in log and "disarming it until the next part" in log
    assert "could not disarm" not in log
