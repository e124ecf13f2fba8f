"""Stop means stop, in every phase of a mission: `fieldant serve` and `fieldant sim-rover`.

Each test drives a round into one phase (driving, spraying, refilling, between parts
while the next part's arming is denied, starting while arming is denied, uploaded),
presses Stop, and then reads the simulator's own record of the vehicle (`--record`: its
clock, position, speed, pump, armed state and the missions it stored) for a while after:
disarmed, pump off, standing where it stopped, and no mission uploaded to it. The
server's pump is small (0.2 L/s), so that spray stops last 16-22 s of the simulator's
clock, and refills take 20 s (`STOP_SETTINGS`).
"""

from __future__ import annotations

import json
import math
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.data import FARM
from tests.rovers import ENV, LAT0, LON0, START, TARGET, connected, rover_args, sim_rover
from tests.server import Server, free_port, free_udp_port
from tests.waiting import wait_for

pytestmark = pytest.mark.slow
STOP_SETTINGS = {"FIELDANT_PUMP_L_PER_S": "0.2", "FIELDANT_REFILL_SECONDS": "20"}
# Seconds the vehicle is watched after a Stop: longer than any stop of the round on the
# simulator's clock (at 4x: under 6 s) and than an arming's asking again (10 s). A
# countdown that outlived a Stop once re-armed the rover when its stop was over (shown
# by this test against that code, watching 25 s: "armed again after Stop").
WATCH_S = 12.0


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    data = tmp_path_factory.mktemp("stop")
    port = free_udp_port()
    (data / "farm.txt").write_text("\n".join(FARM) + "\n")
    server = Server(
        data,
        free_port(),
        FIELDANT_ROVER_URL=f"udpin://127.0.0.1:{port}",
        **{**ENV, **STOP_SETTINGS},
    )
    server.start()
    try:
        with server.client() as api:
            field = api.post(
                "/api/fields", json={"name": "plot", "grid": FARM, "lat": LAT0, "lon": LON0}
            ).json()
            plan = api.post(
                f"/api/fields/{field['id']}/plans",
                json={
                    "start": list(START),
                    "target": list(TARGET),
                    "seed": 1,
                    "tank_litres": 5,
                    "colony": {"ants": 30, "iterations": 30},
                },
            ).json()
            wait_for(
                lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done",
                60,
                "the plan",
            )
            yield {"api": api, "port": port, "data": data, "plan": plan["id"], "field": field}
    finally:
        server.stop()


@pytest.fixture(autouse=True)
def rover_gone_after(stack: dict[str, Any]) -> Iterator[None]:
    """The next test's rover starts where this one's stood: wait until the link lost it."""
    yield
    api: httpx.Client = stack["api"]
    wait_for(lambda: not api.get("/api/rover").json()["connected"], 15, "the rover to be gone")


def record_of(path: Path, since: float = 0.0) -> list[dict[str, Any]]:
    """The simulator's record (`fieldant sim-rover --record`) from wall time ``since``."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [r for r in rows if r["wall"] >= since]


def phase(api: httpx.Client, *names: str) -> dict[str, Any] | None:
    state = api.get("/api/rover").json()
    return state if state["phase"] in names else None


def upload_round(api: httpx.Client, plan_id: int) -> dict[str, Any]:
    up = api.post(f"/api/plans/{plan_id}/rounds/1/mission")
    assert up.status_code == 201, up.text
    return up.json()


def assert_stays_stopped(api: httpx.Client, mission: dict[str, Any], record: Path) -> None:
    """Stop answered: for `WATCH_S` the vehicle stays disarmed, pump off, where it stood,
    and stores no mission after Stop answered (a part whose upload Stop cut short, which
    the vehicle may have stored as it was cancelled, is cleared); the mission is stopped
    with its cruise."""
    stopped = api.post(f"/api/missions/{mission['id']}/stop")
    assert stopped.status_code == 200, stopped.text
    assert stopped.json()["state"] == "stopped" and stopped.json()["phase"] == "stopped"
    at = time.time()
    time.sleep(WATCH_S)
    after = record_of(record, since=at)
    assert len(after) > WATCH_S * 10, "the simulator stopped recording"
    first = after[0]
    assert not any(r["armed"] for r in after), "armed again after Stop"
    assert max(r["pump"] for r in after) == 0.0, "the pump ran after Stop"
    held = first["uploads"]
    assert {r["uploads"] for r in after} == {held}, "a mission reached it after Stop"
    moved = max(math.hypot(r["north"] - first["north"], r["east"] - first["east"]) for r in after)
    assert moved < 1.0, f"the rover moved {moved:.2f} m after Stop"
    assert first["speed"] < 0.1, "Stop answered before the rover stood still"
    state = api.get("/api/rover").json()
    assert state["armed"] is False and state["pump"] == 0.0 and state["phase"] == "stopped"
    assert state["holding"] is None and state["mission_id"] is None
    again = api.get(f"/api/missions/{mission['id']}").json()
    assert again["state"] == "stopped" and again["reason"] == "stopped by the operator"


@pytest.mark.parametrize("when", ["driving", "spraying", "refilling"])
def test_stop_while_the_mission_runs_is_absolute(stack: dict[str, Any], when: str) -> None:
    api: httpx.Client = stack["api"]
    record = stack["data"] / f"record-{when}.jsonl"
    with sim_rover(
        *rover_args(stack["data"], "--record", str(record)), speedup=4, port=stack["port"]
    ):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = upload_round(api, stack["plan"])
        assert mission["phase"] == "uploaded"
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        if when == "driving":  # past the first stop, on the move
            wait_for(
                lambda: (s := phase(api, "driving")) and s["part"] >= 2 and s["speed"] > 0.5,
                60,
                "driving",
            )
        else:
            state = wait_for(lambda: phase(api, when), 90, when)
            assert state["holding"] == ("refill" if when == "refilling" else "spray")
            assert state["hold_left_s"] > 2  # in the middle of it
        assert_stays_stopped(api, mission, record)


def test_stop_between_parts_while_the_next_arming_is_denied(stack: dict[str, Any]) -> None:
    """A rover that creeps at a stop is disarmed; the next part's arming is then denied
    for a while (PX4 denies it while a health check fails) and asked again every second:
    a Stop meanwhile ends the asking, and the rover is never armed again."""
    api: httpx.Client = stack["api"]
    record = stack["data"] / "record-advancing.jsonl"
    args = rover_args(
        stack["data"], "--hold-creep", "1.0", "--deny-arming", "8", "--record", str(record)
    )
    with sim_rover(*args, speedup=4, port=stack["port"]):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = upload_round(api, stack["plan"])
        start = threading.Thread(
            target=lambda: api.post(f"/api/missions/{mission['id']}/start"), daemon=True
        )
        start.start()  # denied eight times: it takes about eight seconds
        start.join(30)
        wait_for(
            lambda: (s := phase(api, "advancing")) and s["armed"] is False,
            90,
            "the next part's arming",
        )
        assert_stays_stopped(api, mission, record)
        last = record_of(record)[-1]
        # Part 2 stored before Stop (it waits for arming) or not yet (a loaded machine):
        # either way Stop leaves the vehicle no mission to drive.
        assert last["uploads"] in (1, 2) and last["items"] == 0, last


def test_stop_while_the_start_waits_for_arming(stack: dict[str, Any]) -> None:
    """Stop during the start (arming denied and asked again): the start answers 409, the
    mission is stopped, and the rover is never armed."""
    api: httpx.Client = stack["api"]
    record = stack["data"] / "record-starting.jsonl"
    args = rover_args(stack["data"], "--deny-arming", "1000", "--record", str(record))
    with sim_rover(*args, speedup=4, port=stack["port"]):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = upload_round(api, stack["plan"])
        answer: dict[str, httpx.Response] = {}
        start = threading.Thread(
            target=lambda: answer.update(
                start=api.post(f"/api/missions/{mission['id']}/start", timeout=60)
            ),
            daemon=True,
        )
        start.start()
        wait_for(lambda: phase(api, "starting"), 10, "the start")
        time.sleep(1.5)  # denied at least once, asking again
        assert_stays_stopped(api, mission, record)
        start.join(10)
        assert answer["start"].status_code == 409, answer["start"].text
        assert "stopped while it started" in answer["start"].json()["detail"]
        assert not any(r["armed"] for r in record_of(record))


def test_stop_of_an_uploaded_mission_clears_it_from_the_rover(stack: dict[str, Any]) -> None:
    api: httpx.Client = stack["api"]
    with sim_rover(*rover_args(stack["data"]), speedup=4, port=stack["port"]):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = upload_round(api, stack["plan"])
        stopped = api.post(f"/api/missions/{mission['id']}/stop")
        assert stopped.status_code == 200, stopped.text
        body = stopped.json()
        assert body["state"] == "stopped" and body["cruise_id"] is None
        assert body["stop_method"] == "clear"
        wait_for(
            lambda: api.get("/api/rover").json()["mission_state"] == "no_mission", 5, "cleared"
        )
        refused = api.post(f"/api/missions/{mission['id']}/start")
        assert refused.status_code == 409 and "has ended (stopped)" in refused.json()["detail"]


def test_the_rover_stop_works_with_no_mission_at_all(stack: dict[str, Any]) -> None:
    """`POST /api/rover/stop` stops whatever the rover does without being told what: the
    mission it drives, and with none, it still answers with the rover held and disarmed."""
    api: httpx.Client = stack["api"]
    record = stack["data"] / "record-halt.jsonl"
    with sim_rover(
        *rover_args(stack["data"], "--record", str(record)), speedup=4, port=stack["port"]
    ):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = upload_round(api, stack["plan"])
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        wait_for(lambda: phase(api, "driving", "spraying"), 30, "the mission")
        halted = api.post("/api/rover/stop")
        assert halted.status_code == 200, halted.text
        assert halted.json()["stopped"] == "hold" and halted.json()["armed"] is False
        at = time.time()
        time.sleep(3)
        after = record_of(record, since=at)
        assert not any(r["armed"] for r in after) and max(r["pump"] for r in after) == 0.0
        assert api.get(f"/api/missions/{mission['id']}").json()["state"] == "stopped"
        again = api.post("/api/rover/stop")
        assert again.status_code == 200 and again.json()["armed"] is False


def pump_seconds_at_stop(rows: list[dict[str, Any]], since: float) -> float:
    """Seconds (the simulator's clock) the rover stood with the pump on at the first stop
    it made after wall time ``since``: from the pump's start there to the rover moving on."""
    after = [r for r in rows if r["wall"] >= since]
    standing = next(k for k, r in enumerate(after) if r["speed"] < 0.05 and r["pump"] > 0.5)
    total = 0.0
    for a, b in zip(after[standing:], after[standing + 1 :], strict=False):
        if a["speed"] > 0.2:
            break
        if a["pump"] > 0.5:
            total += b["t"] - a["t"]
    return total


def test_a_server_killed_during_a_spray_stop_resumes_it_without_watering_twice(
    tmp_path: Path,
) -> None:
    """kill -9 of the server in the middle of a spray stop: the vehicle holds, pump on,
    while no server runs; the restarted one counts down what was left, so the pump's time
    at that stop is the planned time (it once counted the whole stop again)."""
    record = tmp_path / "record.jsonl"
    port = free_udp_port()
    (tmp_path / "farm.txt").write_text("\n".join(FARM) + "\n")
    server = Server(
        tmp_path,
        free_port(),
        FIELDANT_ROVER_URL=f"udpin://127.0.0.1:{port}",
        **{**ENV, **STOP_SETTINGS},
    )
    server.start()
    try:
        with (
            sim_rover(*rover_args(tmp_path, "--record", str(record)), speedup=1, port=port),
            server.client() as api,
        ):
            field = api.post(
                "/api/fields", json={"name": "plot", "grid": FARM, "lat": LAT0, "lon": LON0}
            ).json()
            plan = api.post(
                f"/api/fields/{field['id']}/plans",
                json={"start": list(START), "target": list(TARGET), "seed": 1},
            ).json()
            wait_for(
                lambda: api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] == "done",
                60,
                "the plan",
            )
            wait_for(lambda: connected(api), 20, "the rover link")
            mission = upload_round(api, plan["id"])
            began = time.time()
            assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
            state = wait_for(lambda: phase(api, "spraying"), 60, "the first spray stop")
            stop = next(s for s in mission["stops"] if s["part"] == state["part"] - 1)
            assert stop["seconds"] > 12 and not stop["refill"]
            wait_for(
                lambda: (api.get("/api/rover").json()["hold_left_s"] or 0) < stop["seconds"] / 2,
                stop["seconds"],
                "half the stop",
            )
            server.kill()
            time.sleep(3.0)  # the vehicle holds, pump on, with no server
            server.start()
            wait_for(
                lambda: (s := api.get("/api/rover").json())["part"] and s["part"] > state["part"],
                60,
                "the next part after the stop",
            )
            assert api.get(f"/api/missions/{mission['id']}").json()["state"] == "running"
            assert api.post(f"/api/missions/{mission['id']}/stop").status_code == 200
    finally:
        server.stop()
    pumped = pump_seconds_at_stop(record_of(record), since=began)
    print(f"\npump at the stop: {pumped:.1f} s of {stop['seconds']:.1f} s planned")
    assert pumped == pytest.approx(stop["seconds"], rel=0.10), (pumped, stop["seconds"])


def test_a_vehicle_lost_at_a_stop_ends_the_mission_after_the_lost_timeout(
    stack: dict[str, Any],
) -> None:
    """The simulator killed while the rover stands at a spray stop: the next part waits
    for the vehicle (its upload failing meanwhile does not count), and the mission ends
    interrupted for the loss after FIELDANT_ROVER_LOST_TIMEOUT_S (it once ended 15 s in,
    "part 2 failed: the vehicle refused the mission: BUSY")."""
    api: httpx.Client = stack["api"]
    with sim_rover(*rover_args(stack["data"]), speedup=4, port=stack["port"]) as (_, sim):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = upload_round(api, stack["plan"])
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        wait_for(lambda: phase(api, "spraying"), 60, "a spray stop")
        sim.kill()
        sim.wait(10)
        done = wait_for(
            lambda: (
                (m := api.get(f"/api/missions/{mission['id']}").json())["state"]
                not in ("uploaded", "running")
                and m
            ),
            60,
            "the mission to end",
        )
    assert done["state"] == "interrupted", done
    lost = re.fullmatch(r"no message from the rover for (\d+) s", done["reason"])
    assert lost is not None and int(lost.group(1)) >= 6, done["reason"]
    assert done["cruise_id"] is not None


def test_stop_during_the_next_parts_upload_cancels_it(stack: dict[str, Any]) -> None:
    """A slow link (each item asked for 0.3 s after the last): Stop while the next part
    is being uploaded cancels the upload (the vehicle keeps the part it held) and the
    rover stays stopped."""
    api: httpx.Client = stack["api"]
    record = stack["data"] / "record-uploading.jsonl"
    args = rover_args(stack["data"], "--slow-upload", "0.3", "--record", str(record))
    with sim_rover(*args, speedup=4, port=stack["port"]):
        wait_for(lambda: connected(api), 20, "the rover link")
        mission = upload_round(api, stack["plan"])
        assert api.post(f"/api/missions/{mission['id']}/start").status_code == 200
        wait_for(lambda: phase(api, "advancing"), 120, "the next part's upload", every=0.05)
        assert_stays_stopped(api, mission, record)
