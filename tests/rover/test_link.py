"""The rover control and its link (their own thread and loop) against the simulator over
UDP loopback."""

from __future__ import annotations

import asyncio
import math
import os
import signal
import time
from typing import Any

import pytest

from app.errors import Conflict
from app.rover.control import ControlHooks, RoverControl
from app.rover.pilot import PilotLimits
from app.rover.protocol import FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, MissionItemSpec
from app.rover.state import ActiveMission, Sample
from tests.rovers import sim_rover
from tests.waiting import wait_for

pytestmark = pytest.mark.slow
HOME = (20.0, 110.0)


def grid_mission(n: int) -> list[MissionItemSpec]:
    """``n`` waypoints on a 1 m lawnmower pattern next to home."""
    items = []
    for k in range(n):
        row, col = divmod(k, 20)
        col = col if row % 2 == 0 else 19 - col
        lat, lon = HOME[0] - row / 110_700, HOME[1] + col / 104_650
        items.append(
            MissionItemSpec(
                k,
                FRAME_GLOBAL_RELATIVE_ALT_INT,
                NAV_WAYPOINT,
                int(k == 0),
                1,
                0.0,
                0.5,
                0.0,
                math.nan,
                round(lat * 1e7),
                round(lon * 1e7),
                0.0,
            )
        )
    return items


class Store:
    """The control's hooks, keeping what it would write to the database."""

    def __init__(self) -> None:
        self.samples: dict[int, list[Sample]] = {}
        self.ended: list[tuple[int, str, str | None]] = []
        self.progress: dict[int, list[dict[str, Any]]] = {}

    def hooks(self) -> ControlHooks:
        return ControlHooks(
            save_samples=lambda m, rows: self.samples.setdefault(m, []).extend(rows),
            save_progress=lambda m, p: self.progress.setdefault(m, []).append(p),
            finish=lambda m, status, reason, _driven: self.ended.append((m, status, reason)),
        )


def linked(port: int, store: Store, lost_timeout_s: float = 30.0) -> RoverControl:
    link = RoverControl(
        f"udpin://127.0.0.1:{port}",
        store.hooks(),
        limits=PilotLimits(lost_timeout_s=lost_timeout_s),
        connect_timeout_s=15,
    )
    link.start()
    wait_for(lambda: link.snapshot()["lat"] is not None, 15, "the rover's position")
    return link


def test_uploads_of_10_100_500_items_are_verified(capsys: pytest.CaptureFixture[str]) -> None:
    store = Store()
    with sim_rover("--home", f"{HOME[0]},{HOME[1]}") as (port, _):
        link = linked(port, store)
        try:

            async def run() -> dict[int, float]:
                times = {}
                for n in (10, 100, 500):
                    report = await link.call(link.upload(grid_mission(n)))
                    assert report.count == n
                    times[n] = report.seconds
                # One transfer at a time: a second upload waits for the first.
                both = await asyncio.gather(
                    link.call(link.upload(grid_mission(50))),
                    link.call(link.upload(grid_mission(60))),
                )
                assert [b.count for b in both] == [50, 60]
                return times

            times = asyncio.run(run())
        finally:
            link.stop()
    with capsys.disabled():
        print(
            "\nupload seconds (read-back not included):", {n: round(t, 3) for n, t in times.items()}
        )
    assert times[500] > times[10]


def test_a_mission_beyond_the_vehicle_capacity_is_refused() -> None:
    store = Store()
    with sim_rover("--home", f"{HOME[0]},{HOME[1]}", "--capacity", "20") as (port, _):
        link = linked(port, store)
        try:
            with pytest.raises(Conflict) as refused:
                asyncio.run(link.call(link.upload(grid_mission(30))))
        finally:
            link.stop()
    assert refused.value.detail.endswith("MAV_MISSION_NO_SPACE")


def test_a_vehicle_that_falls_silent_briefly_keeps_its_recording() -> None:
    """SIGSTOP freezes the simulator: heartbeats stop, the link notices, then recovers."""
    store = Store()
    with sim_rover("--home", f"{HOME[0]},{HOME[1]}", speedup=1) as (port, proc):
        link = linked(port, store, lost_timeout_s=8)
        try:
            items = grid_mission(20)
            asyncio.run(link.call(link.upload(items)))
            link.load(ActiveMission(1, [items], []))
            asyncio.run(link.call(link.start_mission(1)))
            assert link.snapshot()["recording"]
            os.kill(proc.pid, signal.SIGSTOP)
            wait_for(lambda: not link.snapshot()["connected"], 10, "the link to notice")
            time.sleep(1.0)
            os.kill(proc.pid, signal.SIGCONT)
            wait_for(lambda: link.snapshot()["connected"], 10, "the vehicle to come back")
            assert link.snapshot()["recording"] and store.ended == []
            before = len(store.samples.get(1, []))
            wait_for(lambda: len(store.samples.get(1, [])) > before + 5, 10, "new samples")
            os.kill(proc.pid, signal.SIGSTOP)
            wait_for(lambda: store.ended, 20, "the recording to be closed")
            assert store.ended[0][:2] == (1, "interrupted")
            assert "no message from the rover" in (store.ended[0][2] or "")
            os.kill(proc.pid, signal.SIGCONT)
            wait_for(lambda: link.snapshot()["connected"], 10, "the vehicle to come back")
            assert link.snapshot()["lat"] is not None  # where the rover is, after the loss
        finally:
            link.stop()


def test_positions_that_are_not_real_never_reach_the_track() -> None:
    store = Store()
    with sim_rover("--home", f"{HOME[0]},{HOME[1]}", "--glitch-every", "3", speedup=2) as (port, _):
        link = linked(port, store)
        try:
            items = grid_mission(60)
            asyncio.run(link.call(link.upload(items)))
            link.load(ActiveMission(7, [items], []))
            asyncio.run(link.call(link.start_mission(7)))
            wait_for(lambda: len(store.samples.get(7, [])) > 40, 20, "samples")
        finally:
            link.stop()
    rows = store.samples[7]
    assert all(abs(s.lat - HOME[0]) < 0.001 and abs(s.lon - HOME[1]) < 0.001 for s in rows)
