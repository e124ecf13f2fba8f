"""The one arbiter of what the rover does: the link, the mission on it, and its aftermath.

`RoverControl` is what the app talks to (`app.state.rover`). It owns the MAVLink link
(`app.rover.link`), at most one mission pilot (`app.rover.pilot`: the uploaded or running
mission) and, after a mission ends, a watch on the rover for ``watch_s`` seconds: a rover
that moves more than ``watch_limit_m`` after its end (a disarmed SIH rover coasts on; a
vehicle that came back after the link lost it may still be driving) is reported in the
state, recorded with the cruise, and held (braked in HOLD, pump off, disarmed; after an
operator's Stop it is never armed again to do so).

Everything here runs in the link's loop: callers from other loops use `call`.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import logging
import math
import time
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, replace
from typing import Any, TypeVar

from mavsdk.plugins.mission_raw import MissionRawError

from app.errors import Conflict, RoverUnavailable
from app.rover.geo import distance_m, frame_near
from app.rover.holding import brake
from app.rover.link import PumpWiring, RoverLink
from app.rover.machine import ACTIVE, Phase
from app.rover.pilot import MissionPilot, PilotHooks, PilotLimits
from app.rover.protocol import NAV_WAYPOINT, MissionItemSpec, first_difference
from app.rover.state import ActiveMission
from app.rover.transfer import UploadReport
from planner.vehicle import Vehicle

log = logging.getLogger("fieldant.rover")
T = TypeVar("T")
# Backing out (`RoverControl.back_out`): the throttle (of full, backwards and then forwards
# to brake) and how far short of the distance the braking begins (PX4 SITL: at a quarter
# throttle 0.95-1.1 m/s back, braked with a quarter forward in 0.3-0.4 m).
BACK_THROTTLE = 0.25
BACK_BRAKE_M = 0.35


@dataclass(frozen=True)
class ControlHooks(PilotHooks):
    """The pilot's hooks, and where a move after the end is recorded
    (mission id, metres moved, whether the rover was held)."""

    after_end: Callable[[int, float, bool], None] = lambda *_: None


@dataclass
class _AfterEnd:
    mission_id: int
    at: tuple[float, float] | None
    until: float
    #: may arm the rover to brake it (not after an operator's Stop)
    may_arm: bool
    #: the mission ended because the vehicle was lost: when it is found again still
    #: driving (armed, MISSION) it is held; any other watch ends with the link (the
    #: vehicle that answers next may be another one, standing elsewhere)
    lost: bool = False
    moved: float = 0.0
    reported: bool = False
    holding: asyncio.Task[None] | None = None


class RoverControl:
    """See the module docstring."""

    def __init__(
        self,
        url: str,
        hooks: ControlHooks,
        *,
        limits: PilotLimits | None = None,
        connect_timeout_s: float = 5.0,
        arm_wait_s: float = 10.0,
        edge_m: float = 1.5,
        watch_s: float = 60.0,
        watch_limit_m: float = 1.0,
        pump: PumpWiring | None = None,
        resume: ActiveMission | None = None,
    ) -> None:
        self.link = RoverLink(
            url, connect_timeout_s=connect_timeout_s, arm_wait_s=arm_wait_s, pump=pump
        )
        self.link.observer = self
        self.hooks, self.limits = hooks, limits or PilotLimits()
        #: how far beyond the field's edge the rover may go (`app.rover.guard.KeepOut`)
        self.edge_m = edge_m
        self.watch_s, self.watch_limit_m = watch_s, watch_limit_m
        #: how much longer a rover lost at its end is waited for (to hold it if it comes
        #: back still driving): the lost timeout again
        self.pilot_lost_extra_s = self.limits.lost_timeout_s
        self.pilot: MissionPilot | None = None
        self._watch: _AfterEnd | None = None
        self._manoeuvre: asyncio.Task[float] | None = None  # a back-out under way
        self._resume = resume
        # The database hooks in one thread, in order: progress, samples, the cruise.
        self._store = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="fieldant-store")

    # -- what the app uses ----------------------------------------------------------
    @property
    def url(self) -> str:
        return self.link.url

    @property
    def vehicle(self) -> Vehicle:
        return self.link.vehicle

    @property
    def version(self) -> int:
        return self.link.version

    def snapshot(self) -> dict[str, Any]:
        return self.link.snapshot()

    async def changed(self, seen: int, timeout: float) -> int:
        return await self.link.changed(seen, timeout)

    async def call(self, coro: Coroutine[Any, Any, T]) -> T:
        return await self.link.call(coro)

    def start(self) -> None:
        self.link.start()
        if self._resume is not None:
            asyncio.run_coroutine_threadsafe(self._take_up(self._resume), self.link.loop)
            self._resume = None

    def stop(self) -> None:
        """Close the link; a running mission keeps running on the vehicle (a restarted
        server takes it up)."""
        if self.pilot is not None and not self.pilot.ended:
            with contextlib.suppress(Exception):
                asyncio.run_coroutine_threadsafe(self._flush(), self.link.loop).result(5)
        self.link.stop()
        self._store.shutdown(wait=True)

    async def _flush(self) -> None:
        if self.pilot is not None:
            await self.pilot._flush()

    # -- missions (in the link's loop) ----------------------------------------------
    async def upload(self, items: list[MissionItemSpec]) -> UploadReport:
        """Upload a new mission's first part, read it back, and wait for the vehicle to
        accept it; refused while a mission drives."""
        await self.link.require_vehicle()
        await self.link.require_home()
        if self.pilot is not None and self.pilot.phase in ACTIVE:
            raise Conflict(f"the rover is driving mission {self.pilot.mission.id}: stop it first")
        # Just after a mission's end telemetry may still say armed in MISSION mode for a
        # moment: an upload right then was refused.
        deadline = time.monotonic() + 3.0
        while self._driving_on_its_own() and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        if self._driving_on_its_own():
            raise Conflict("the rover is driving a mission of its own: stop it first")
        self.pilot = None  # whatever the vehicle held is being replaced
        self.link.set(mission_id=None)
        return await self.link.transfer(items)

    def _driving_on_its_own(self) -> bool:
        return bool(self.link.get("armed")) and self.link.get("mode") == "MISSION"

    def load(self, mission: ActiveMission) -> None:
        """The uploaded mission FieldAnt recorded; from the app, after `upload`. The state
        names it at once (the upload's answer must not race the rover's state), the
        loop takes it up in turn."""
        self.link.set(mission_id=mission.id, phase=Phase.UPLOADED.value)
        self.link.loop.call_soon_threadsafe(self._load, mission)

    def _load(self, mission: ActiveMission) -> None:
        self.pilot = self._pilot(mission)

    def _pilot(self, mission: ActiveMission) -> MissionPilot:
        if mission.keep_out is not None:  # the edge is the control's setting, not the field's
            mission = replace(mission, keep_out=replace(mission.keep_out, edge_m=self.edge_m))
        return MissionPilot(self.link, mission, self.hooks, self.limits, self._store, self._ended)

    async def start_mission(self, mission_id: int) -> None:
        """Arm, switch to mission mode and confirm the vehicle is really driving it."""
        await self.link.require_vehicle()
        pilot = self.pilot
        if pilot is None or pilot.mission.id != mission_id or pilot.phase is not Phase.UPLOADED:
            held = pilot.mission.id if pilot is not None else "none"
            raise Conflict(
                f"mission {mission_id} is not the one on the rover ({held}): upload it again"
            )
        self._end_watch()
        await pilot.start()

    async def stop_mission(self, mission_id: int) -> str:
        """Stop the mission: absolute, in every phase (`MissionPilot.stop`). A mission the
        control does not know (a restarted server) is stopped on the vehicle all the same."""
        pilot = self.pilot
        if pilot is not None and pilot.mission.id == mission_id and not pilot.ended:
            return await pilot.stop()
        return await self.halt()

    async def halt(self) -> str:
        """Stop whatever the rover does: the mission on it, a manoeuvre, or, with none,
        pump off, HOLD, braked and disarmed."""
        pilot = self.pilot
        if pilot is not None and not pilot.ended and pilot.phase is not Phase.UPLOADED:
            return await pilot.stop()
        if self._manoeuvre is not None:
            self._manoeuvre.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._manoeuvre
        await self.link.require_vehicle()
        self._end_watch()
        await self.link.quiet(5.0)
        return await brake(self.link, self.limits.brake_timeout_s)

    # -- backing out ----------------------------------------------------------------
    async def back_out(self, metres: float) -> float:
        """Reverse ``metres`` in a straight line (PX4's MANUAL mode: the only one in
        which its rover drives backwards), brake, HOLD, disarm; the metres backed.

        For a rover with no room to turn where it stands (a cruise that ended by an
        edge or in a corner): it came in forwards, so the way behind it is the way it
        came. Measured against PX4 SITL (docs/rover.md): at a quarter throttle back it
        reverses at about 1 m/s, holds its heading within a few degrees and drifts
        0.1-0.3 m sideways over 2 m; forward throttle brakes it within 0.4 m, and the
        next mission arms and drives. A Stop (`halt`) ends it at once."""
        if self.pilot is not None and self.pilot.phase in ACTIVE:
            raise Conflict(f"the rover is driving mission {self.pilot.mission.id}: stop it first")
        if self._manoeuvre is not None:
            raise Conflict("the rover is already backing out")
        await self.link.require_vehicle()
        self._end_watch()
        task = self._manoeuvre = self.link.loop.create_task(self._backing(metres))
        try:
            return await asyncio.shield(task)
        finally:
            if task.done():
                self._manoeuvre = None

    async def _backing(self, metres: float) -> float:
        start, heading = self.link.position, self.link.get("heading")
        if start is None or heading is None:
            raise RoverUnavailable("the rover reports no position or heading: it cannot back out")
        frame = frame_near(*start)
        origin = frame.point(*start)
        h = math.radians(heading)

        def backed() -> float:
            here = self.link.position
            if here is None:
                return 0.0
            n, e = frame.point(*here)
            return -((n - origin[0]) * math.cos(h) + (e - origin[1]) * math.sin(h))

        sticks = {"throttle": 0.0}

        async def hold_the_sticks() -> None:  # PX4 wants a stick signal in MANUAL
            while True:
                await self.link.sticks(sticks["throttle"], 0.0)
                await asyncio.sleep(0.05)

        stream = self.link.loop.create_task(hold_the_sticks())
        self.link.set(manoeuvre=f"backing out {metres:.1f} m")
        log.info("backing the rover out %.1f m (it faces %.0f deg)", metres, heading)
        try:
            await self.link.pump_off()
            if not await self.link.manual_mode():
                raise Conflict("the rover would not switch to MANUAL mode to back out")
            await self.link.arm()
            deadline = time.monotonic() + metres / 0.3 + 5.0
            sticks["throttle"] = -BACK_THROTTLE
            while backed() < metres - BACK_BRAKE_M and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            sticks["throttle"] = BACK_THROTTLE  # brake: forward throttle while it rolls back
            deadline = time.monotonic() + 3.0
            while self.link.forward_speed() < -0.08 and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            sticks["throttle"] = 0.0
            # HOLD, a standstill, disarmed (the sticks still on: PX4 wants them till then)
            await brake(self.link, self.limits.brake_timeout_s)
        finally:
            stream.cancel()
            self.link.set(manoeuvre=None)
        done = backed()
        log.info("the rover backed out %.2f m", done)
        return done

    # -- what the link tells --------------------------------------------------------
    def on_position(self, lat: float, lon: float) -> None:
        if self.pilot is not None:
            self.pilot.on_position(lat, lon)
        watch = self._watch
        if watch is None:
            return
        if time.monotonic() > watch.until and watch.holding is None:
            self._end_watch()
            return
        if watch.lost:
            if self.link.get("armed") and self.link.get("mode") == "MISSION" and not watch.reported:
                watch.reported = True
                log.warning(
                    "the rover came back driving mission %s, ended while it was lost: holding it",
                    watch.mission_id,
                )
                watch.may_arm = False
                watch.holding = self.link.loop.create_task(self._hold_after_end(watch))
            return
        if watch.at is None:
            watch.at = (lat, lon)
        moved = distance_m(watch.at, (lat, lon))
        if moved <= watch.moved:
            return
        watch.moved = moved
        if moved > self.watch_limit_m:
            self.link.set(moved_after_end_m=round(moved, 2))
            if not watch.reported:
                watch.reported = True
                log.warning(
                    "the rover moved %.1f m after mission %s ended: holding it",
                    moved,
                    watch.mission_id,
                )
                watch.holding = self.link.loop.create_task(self._hold_after_end(watch))

    def on_current(self, seq: int, total: int, state: int) -> None:
        if self.pilot is not None:
            self.pilot.on_current(seq, total, state)

    def on_reading(self, value: float, lat: float, lon: float) -> None:
        if self.pilot is not None:
            self.pilot.on_reading(value, lat, lon)

    def on_tick(self) -> None:
        if self.pilot is not None:
            self.pilot.on_tick()
        watch = self._watch
        if watch is not None and not watch.lost and self.link.lost_at is not None:
            self._end_watch()

    # -- after the end --------------------------------------------------------------
    def _ended(self, pilot: MissionPilot) -> None:
        """A mission ended: watch the rover for a while."""
        self._end_watch()
        lost = self.link.lost_at is not None
        self._watch = _AfterEnd(
            pilot.mission.id,
            self.link.position,
            time.monotonic() + self.watch_s + (self.pilot_lost_extra_s if lost else 0.0),
            may_arm=pilot.machine.outcome is not Phase.STOPPED,
            lost=lost,
        )
        self.link.set(moved_after_end_m=None)

    def _end_watch(self) -> None:
        watch, self._watch = self._watch, None
        if watch is not None and watch.reported:
            self._store.submit(self.hooks.after_end, watch.mission_id, round(watch.moved, 2), True)
        if watch is not None and watch.holding is not None:
            watch.holding.cancel()

    async def _hold_after_end(self, watch: _AfterEnd) -> None:
        """Brake a rover that moves after its end: HOLD, pump off; arm it first (a
        disarmed PX4 rover does not brake) unless the mission was stopped."""
        self._store.submit(self.hooks.after_end, watch.mission_id, round(watch.moved, 2), True)
        try:
            if watch.may_arm and not self.link.get("armed") and self.link.lost_at is None:
                with contextlib.suppress(Exception):
                    await self.link.arm()
            await brake(self.link, self.limits.brake_timeout_s)
        finally:
            watch.holding = None
            watch.at = self.link.position  # measured again from where it was held

    # -- after a restart ------------------------------------------------------------
    async def _take_up(self, mission: ActiveMission) -> None:
        """Take up the mission the database says is on the vehicle."""
        await self._known()
        held: int | None = None
        with contextlib.suppress(MissionRawError):
            got = await self.link.download()
            held = next(
                (k for k, items in enumerate(mission.parts) if _same_part(items, got)), None
            )
        pilot = self.pilot = self._pilot(mission)
        self.link.set(mission_id=mission.id, phase=mission.phase)
        if held is None and mission.phase == Phase.UPLOADED.value:
            log.warning("mission %s is no longer on the rover", mission.id)
            self.pilot = None
            self.link.set(mission_id=None, phase=None)
            return
        await pilot.take_up(held)

    async def _known(self, timeout: float = 30.0) -> None:
        """Until the vehicle's mission state and armed flag are known (the first
        telemetry after a restart arrives in any order)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.link.found and self.link.current and self.link.get("armed") is not None:
                return
            await asyncio.sleep(0.2)


def _same_part(planned: list[MissionItemSpec], got: list[MissionItemSpec]) -> bool:
    """Whether the vehicle holds this part (its first waypoint may have been moved to
    set off from where the rover stood, see `app.rover.builder.set_off_from`)."""
    if len(planned) != len(got):
        return False
    k = next((i for i, it in enumerate(planned) if it.command == NAV_WAYPOINT), None)
    if k is not None:
        got = [*got[:k], replace(got[k], x=planned[k].x, y=planned[k].y), *got[k + 1 :]]
    return first_difference(planned, got) is None
