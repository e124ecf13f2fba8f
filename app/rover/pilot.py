"""One mission on the vehicle, from its upload to its end: what each phase does.

A `MissionPilot` drives one mission through the phases of `app.rover.machine` (the
table there says which event moves it where). It owns every task its mission starts
(the start, a stop's countdown, the next part's upload, a recovery, a one-off command),
and `stop` cancels them all, waits until no call to the vehicle is in flight, and only
then brakes the rover to a standstill in HOLD, pump off, and disarms it: nothing of a
stopped mission reaches the vehicle afterwards.

* driving: every position is checked by the guard (`app.rover.guard`): off the part,
  into water or obstacles, or past the field's edge, the rover is held and sent the rest
  of the part from where it stands; a waypoint passed wide is taken as passed;
* a part's end: a stop (spray or refill) counted down on the vehicle's clock with the
  rover held still, then the next part uploaded from where the rover stands;
* the end: braked to a standstill in HOLD, pump off, disarmed, the cruise stored.

Progress (phase, part, item, a stop's seconds left) is stored as it changes, so a
restarted server takes the mission up where it was (`take_up`): a stop resumes with the
seconds it had left, a Stop that was under way is finished.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Callable, Coroutine
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

from mavsdk.plugins.action import ActionError
from mavsdk.plugins.mission_raw import MissionRawError
from tenacity import AsyncRetrying, RetryCallState, retry_if_exception_type, wait_fixed

from app.errors import Conflict, RoverUnavailable
from app.rover.builder import Stop, set_off_from
from app.rover.geo import distance_m
from app.rover.guard import rest_of_part
from app.rover.holding import HoldWatch, brake, keep_still
from app.rover.keeper import GiveUp, MoveOn, PartDone, Resend, RouteKeeper
from app.rover.link import RoverLink
from app.rover.machine import ACTIVE, ENDED, STOPS, Event, MissionMachine, Phase
from app.rover.protocol import NAV_WAYPOINT, MissionItemSpec
from app.rover.state import ActiveMission, Sample

log = logging.getLogger("fieldant.rover")
E, P = Event, Phase

# Metres a rover must move to count as moving (the stall check): more than a creep.
MOVED_M = 0.5
# Tries of a next part's upload and start (upload failures, a refusal) while the vehicle
# answers; while it is lost the pilot waits for it, up to the lost timeout.
PART_TRIES = 4
PART_ERRORS = (Conflict, RoverUnavailable, MissionRawError, ActionError)


@dataclass(frozen=True)
class PilotLimits:
    """How far the rover may stray, and how long things may take (settings)."""

    lost_timeout_s: float = 30.0
    confirm_timeout_s: float = 8.0
    off_route_m: float = 3.0
    keep_out_m: float = 0.3
    rejoin_clearance_m: float = 0.1
    stall_timeout_s: float = 60.0
    #: how far the rover may move during a stop before it is disarmed
    hold_drift_m: float = 1.5
    #: how long braking waits for a standstill before it disarms anyway
    brake_timeout_s: float = 10.0


@dataclass(frozen=True)
class PilotHooks:
    """How the pilot stores what it records; run in one thread, in order."""

    save_samples: Callable[[int, list[Sample]], None]
    save_progress: Callable[[int, dict[str, Any]], None]
    #: (mission id, outcome, reason, whether it was driven at all)
    finish: Callable[[int, str, str | None, bool], None]


class _Closed(Exception):
    """The mission has ended or is being stopped: its tasks no longer act."""


class _WhileThere:
    """tenacity's stop: ``tries`` failures while the vehicle answers (a failure while it
    is lost does not count: the lost timeout ends the mission instead)."""

    def __init__(self, link: RoverLink, tries: int) -> None:
        self.link, self.tries, self.failed = link, tries, 0

    def __call__(self, state: RetryCallState) -> bool:
        if self.link.lost_at is None:
            self.failed += 1
        return self.failed >= self.tries


class MissionPilot:
    """One mission on the vehicle; see the module docstring."""

    def __init__(
        self,
        link: RoverLink,
        mission: ActiveMission,
        hooks: PilotHooks,
        limits: PilotLimits,
        executor: Executor,
        on_end: Callable[[MissionPilot], None],
    ) -> None:
        self.link, self.mission, self.hooks, self.limits = link, mission, hooks, limits
        self._executor, self._on_end = executor, on_end
        self.machine = MissionMachine(mission.id)
        self.part = 0
        self.keeper = RouteKeeper(
            mission.keep_out,
            limits.off_route_m,
            limits.keep_out_m,
            limits.rejoin_clearance_m,
            mission.parts[0],
        )
        self.total = len(mission.parts[0])  # items of the part it holds (MISSION_CURRENT's)
        self.pending: list[Sample] = []
        self.started = False  # the vehicle reported the mission active since Start
        self._last_state = 0
        self._seq = 0
        self._tasks: set[asyncio.Task[Any]] = set()
        self._ending: asyncio.Task[Any] | None = None  # the task that ends the mission
        self._closed = False
        self.moved_from: tuple[float, float] | None = None
        self.moved_at = time.monotonic()
        self.stop_left: float | None = None
        self._ticks = 0
        self._drive_s = [_part_seconds(p) for p in mission.parts]

    # -- what the control asks ------------------------------------------------------
    @property
    def phase(self) -> Phase:
        return self.machine.phase

    @property
    def ended(self) -> bool:
        return self.machine.ended

    async def start(self) -> None:
        """Arm, switch to mission mode and confirm the vehicle really drives it."""
        if self.phase is not P.UPLOADED:
            raise Conflict(f"mission {self.mission.id} is {self.phase}, not uploaded")
        self._fire(E.START)
        task = self._spawn(self._starting(), guarded=False)  # its refusal is the answer
        try:
            await asyncio.shield(task)
        except asyncio.CancelledError:
            if task.cancelled() and self.machine.phase is not P.STARTING:
                raise Conflict(
                    f"mission {self.mission.id} was stopped while it started ({self.phase})"
                ) from None
            raise

    async def stop(self) -> str:
        """Stop, whatever the phase: every task of the mission cancelled, then pump off,
        HOLD, braked to a standstill and disarmed. Returns how it was held ("hold", or
        "clear" when the vehicle would not hold and its mission was cleared)."""
        if self.ended:
            raise Conflict(f"mission {self.mission.id} has ended ({self.phase})")
        if self._ending is not None:  # already braking to its end: see it through
            await asyncio.shield(self._ending)
            return "hold"
        self._ending = asyncio.current_task()
        if self.phase is P.UPLOADED:
            self._fire(E.OPERATOR_STOP, "stopped before it started")
            self._closed = True
            await self._cancel_tasks()
            await self.link.pump_off()
            with contextlib.suppress(MissionRawError):
                await self.link.clear_mission()
            await self.link.disarm()
            await self._finish(driven=False)
            return "clear"
        return await self._end_with(E.OPERATOR_STOP, "stopped by the operator")

    async def fault(self, reason: str) -> None:
        """End the mission interrupted (braked, pump off, disarmed) with ``reason``."""
        me = asyncio.current_task()
        if self.ended or self._ending not in (None, me):
            return
        self._ending = me
        await self._end_with(E.FAULT, reason)

    async def _lost(self, reason: str) -> None:
        """The vehicle is gone: the mission ends interrupted without a word to it."""
        if not self.ended:
            await self._end_with(E.LOST, reason)

    async def _end_with(self, event: Event, reason: str) -> str:
        """End on ``event``: close the mission to its own tasks, cancel them, wait until
        no vehicle call is in flight, brake (unless the vehicle is gone), store."""
        # Between parts the vehicle holds the next part, stored and not started yet.
        between_parts = self.phase is P.ADVANCING
        self._fire(event, reason)
        self._closed = True
        # An upload under way first: once its task is cancelled, nothing says one runs.
        cancelled = await self.link.cancel_transfer()
        if cancelled:
            log.info("mission %s: the upload under way cancelled", self.mission.id)
        await self._cancel_tasks()
        how = "hold"
        if self.phase is P.BRAKING:
            if not await self.link.quiet(5.0):
                log.warning(
                    "mission %s: a vehicle call still runs: braking anyway", self.mission.id
                )
            how = await self._brake()
            if cancelled or between_parts:
                # Leave the vehicle no part of a stopped mission it has not driven: the
                # next part stored between parts (or as its upload was cancelled, the last
                # item acknowledged in flight) would run on the next arming in AUTO.
                with contextlib.suppress(MissionRawError):
                    await self.link.clear_mission()
        await self._finish(driven=True)
        return how

    # -- what the link tells --------------------------------------------------------
    def on_position(self, lat: float, lon: float) -> None:
        if self.phase not in ACTIVE:
            return
        self.pending.append(Sample(time.time(), lat, lon, self.link.get("pump") or 0.0))
        if self.moved_from is None or distance_m(self.moved_from, (lat, lon)) > MOVED_M:
            self.moved_from, self.moved_at = (lat, lon), time.monotonic()
        if self.phase is not P.DRIVING or self._closed:
            return
        if self.link.current.get("state") != 3 or self.link.get("mode") != "MISSION":
            return
        seq = self.link.current.get("seq", 0)
        decision = self.keeper.decide(lat, lon, seq, self.link.get("heading"), self.link.vehicle)
        if isinstance(decision, Resend) and decision.rejoin:
            log.info(
                "rover in part %d %s: holding it and turning it onto that leg",
                self.part + 1,
                decision.why,
            )
            self._fire(E.OFF_ROUTE, decision.why)
            self._spawn(self._resend_from_here(decision.seq))
        elif isinstance(decision, Resend):
            log.warning(
                "rover off its route in part %d: %s, heading for item %d: holding it and "
                "sending the rest of the part from where it stands",
                self.part + 1,
                decision.why,
                seq,
            )
            self._fire(E.OFF_ROUTE, decision.why)
            self._spawn(self._resend_from_here(decision.seq))
        elif isinstance(decision, MoveOn):
            log.info(
                "rover passed item %d of part %d outside PX4's acceptance radius: going on",
                seq,
                self.part + 1,
            )
            self._send(self._set_current(decision.seq, self.keeper.upload))
        elif isinstance(decision, PartDone):
            log.info(
                "rover passed the stop at item %d of part %d outside PX4's acceptance "
                "radius: held where it is",
                seq,
                self.part + 1,
            )
            self._part_done(decision.closing_pump)
        elif isinstance(decision, GiveUp):
            self._spawn_end(self.fault(f"{decision.reason} in part {self.part + 1}"))

    def on_reading(self, value: float, lat: float, lon: float) -> None:
        if self.phase in ACTIVE:
            pump = self.link.get("pump") or 0.0
            self.pending.append(Sample(time.time(), lat, lon, pump, value))

    def on_current(self, seq: int, total: int, state: int) -> None:
        if self.phase is P.STARTING and not self.started:
            self.started = state in (3, 4) or (state == 5 and self._last_state in (2, 3, 4))
            self._last_state = state
        if self.phase in ACTIVE and seq != self._seq:
            self._seq = seq
            self._save()
        if self.phase is P.DRIVING and state == 5 and total == self.total and not self._closed:
            self._part_done(None)

    def on_tick(self) -> None:
        if self.phase not in ACTIVE or self._closed:
            return
        self._ticks += 1
        if self._ticks % 2 == 0:
            self._spawn(self._flush())
        self.link.set(time_left_s=self.time_left())
        if self.link.lost_at is not None:
            self.moved_at = time.monotonic()  # standing still is not known while it is gone
            gone = self.link.lost_for
            if gone > self.limits.lost_timeout_s:
                self._spawn_end(self._lost(f"no message from the rover for {gone:.0f} s"))
            return
        self._stall_check()

    # -- starting -------------------------------------------------------------------
    async def _starting(self) -> None:
        began = time.monotonic()
        # The state before the start (not started, after the upload): a short first part
        # can be complete before anyone sees it active.
        self._last_state = self.link.current.get("state", 0)
        self.keeper.set_off(self.link.position)
        self.link.set(mission_id=self.mission.id, part=1, parts=len(self.mission.parts))
        try:
            # The pump off before the motors arm: an output never set reads mid-scale
            # once armed (the simulator's 1500 us: half flow) until the mission's first
            # item sets it, and a transit was recorded with 0.04 L.
            await self.link.pump_off()
            # Always: the armed flag may still say armed just after a disarm (a
            # campaign's next cruise started within a second of the last one's end, and
            # the rover sat disarmed in MISSION mode for good).
            await self.link.arm()
            await self.link.start_mission()
            deadline = time.monotonic() + self.limits.confirm_timeout_s
            while not self.started:
                if time.monotonic() > deadline:
                    words = self.link.texts_since(began) or f"it stayed in {self.link.get('mode')}"
                    raise Conflict(f"the rover did not start the mission: {words}")
                await asyncio.sleep(0.05)
        except (ActionError, MissionRawError) as exc:
            words = self.link.texts_since(began)
            await self._refused()
            raise Conflict(
                f"the rover refused to start: {exc.result.name}" + (f" ({words})" if words else "")
            ) from None
        except Conflict:
            await self._refused()
            raise
        self._fire(E.DRIVING)
        self.link.set(recording=True)

    async def _refused(self) -> None:
        """A start that failed leaves the mission uploaded and the rover disarmed."""
        self._fire(E.START_REFUSED, "the vehicle would not start it")
        self.pending.clear()
        self.started = False
        await self.link.disarm()

    # -- driving ----------------------------------------------------------------
    async def _set_current(self, seq: int, upload: int) -> None:
        # PX4 may have reached it after all, or the part been replaced meanwhile.
        if self.keeper.upload != upload or self.link.current.get("seq") != seq - 1:
            return
        if self.phase is not P.DRIVING or self._closed:
            return
        await self.link.set_current(seq)

    async def _resend_from_here(self, seq: int) -> None:
        """Hold the rover, then send the part from item ``seq`` on, setting off from where
        it stands with a turn onto the leg into that item (`app.rover.guard.rest_of_part`)."""
        try:
            await self.link.hold()
            where = self.link.position
            if where is None:
                raise RoverUnavailable("the rover reports no position")
            self.keeper.set_off(where)
            part = rest_of_part(
                self.keeper.part,
                seq,
                *where,
                self.link.get("heading"),
                keep_out=self.mission.keep_out,
            )
            await self._transfer(part, new_part=False)
            await self.link.start_mission()
        except (Conflict, RoverUnavailable, MissionRawError) as exc:
            self._spawn_end(self.fault(f"could not put the rover back on its route: {exc}"))
            return
        self._fire(E.DRIVING)

    def _stall_check(self) -> None:
        """End a mission whose rover stands still while it should drive. Its mission
        would wait for ever: a disarmed PX4 rover in MISSION mode said "active" for 240 s
        (a campaign's second cruise), and a stuck one, or one PX4 put in HOLD itself,
        would too. Stops, the pilot's own holds and uploads are not standing still."""
        now = time.monotonic()
        if self.phase is not P.DRIVING:
            self.moved_at = now
            return
        still = now - self.moved_at
        if still <= self.limits.stall_timeout_s:
            return
        mode, armed = self.link.get("mode"), self.link.get("armed")
        log.warning("rover has not moved for %.0f s in part %d: stopping", still, self.part + 1)
        self._spawn_end(
            self.fault(
                f"the rover has not moved for {still:.0f} s in part {self.part + 1} "
                f"({mode or 'no mode'}, {'armed' if armed else 'disarmed'})"
            )
        )

    # -- a part's end, its stop, the next part ---------------------------------------
    def _part_done(self, closing_pump: float | None, left: float | None = None) -> None:
        """The vehicle ended the part (or passed its last waypoint wide: then HOLD and
        the pump as the part's closing item sets it, ``closing_pump``): its stop, then
        the next part, or the end."""
        stop = self.mission.stop_after(self.part)
        last = self.part == len(self.mission.parts) - 1
        if stop is not None:
            self._fire(E.REFILL_STOP if stop.refill else E.SPRAY_STOP)
            self._spawn(self._at_stop(stop, last, closing_pump, left))
        elif last:
            self._fire(E.ROUTE_END)
            self._spawn_end(self._brake_and_finish())
        else:
            self._fire(E.PART_END)
            self._spawn(self._next_part(disarmed=False, closing_pump=closing_pump))

    async def _at_stop(
        self, stop: Stop, last: bool, closing_pump: float | None, left: float | None
    ) -> None:
        """Wait out a stop, counted on the vehicle's clock, with the rover held still: its
        segments in order (a refill point's refill, then its own water), ``left`` seconds
        of it when it is taken up after a restart."""
        if closing_pump is not None:
            await self.link.hold()
            await self.link.set_pump(closing_pump)
        watch = HoldWatch(self.link.position)
        self.stop_left = stop.seconds if left is None else max(left, 0.0)
        self._save()
        done = stop.seconds - self.stop_left  # seconds of it already stood
        for k, (kind, seconds, pump) in enumerate(stop.segments):
            if done >= seconds:
                done -= seconds
                continue
            if k:  # from the refill to the spraying
                self._fire(E.REFILLED)
            if pump is not None:
                await self.link.set_pump(pump)
            await self._stand(kind, seconds - done, watch)
            done = 0.0
        self.stop_left = None
        self.link.set(holding=None, hold_left_s=None)
        if last:
            self._fire(E.ROUTE_END)
            self._spawn_end(self._brake_and_finish())
            return
        self._fire(E.STOP_OVER)
        await self._next_part(disarmed=watch.disarmed)

    async def _stand(self, kind: str, seconds: float, watch: HoldWatch) -> None:
        """``seconds`` of the vehicle's clock standing still (`_keep_still`), the stop's
        seconds left counted down and stored every second."""
        end = (self.stop_left or 0.0) - seconds
        last_tick = saved = time.monotonic()
        while (self.stop_left or 0.0) > end:
            self.link.set(holding=kind, hold_left_s=round(self.stop_left or 0.0, 1))
            rate = self.link.clock_rate()
            await asyncio.sleep(min(((self.stop_left or 0.0) - end) / rate, 0.1))
            now = time.monotonic()
            self.stop_left = (self.stop_left or 0.0) - (now - last_tick) * rate
            last_tick = now
            await self._keep_still(watch)
            if now - saved > 1.0:
                saved = now
                self._save()

    async def _next_part(self, *, disarmed: bool, closing_pump: float | None = None) -> None:
        """Upload the next part from where the rover stands, arm it if it was disarmed,
        start it. While the vehicle is lost this waits for it (the lost timeout ends
        the mission); other failures are tried again, `PART_TRIES` in all."""
        if closing_pump is not None:
            await self.link.hold()
            await self.link.set_pump(closing_pump)
        part = self._from_here(self.mission.parts[self.part + 1])
        try:
            async for attempt in AsyncRetrying(
                retry=retry_if_exception_type(PART_ERRORS),
                stop=_WhileThere(self.link, PART_TRIES),
                wait=wait_fixed(1.0),
                before_sleep=lambda s: log.warning(
                    "part %d of mission %s: %s",
                    self.part + 2,
                    self.mission.id,
                    s.outcome.exception() if s.outcome else None,
                ),
                reraise=True,
            ):
                with attempt:
                    await self._until_found()
                    await self._transfer(part, new_part=True)
                    # Disarmed to stop a creep: telemetry may not say so yet.
                    if disarmed or not self.link.get("armed"):
                        await self.link.arm()  # asks again while PX4 denies it
                    await self.link.start_mission()
        except PART_ERRORS as exc:
            self._spawn_end(self.fault(f"part {self.part + 2} failed: {exc}"))
            return
        self.part += 1
        self.keeper.set_off(self.link.position)
        self.link.set(part=self.part + 1)
        self._fire(E.DRIVING)

    async def _until_found(self) -> None:
        while self.link.lost_at is not None:
            await asyncio.sleep(0.2)

    async def _transfer(self, part: list[MissionItemSpec], *, new_part: bool) -> None:
        if self._closed:
            raise _Closed
        await self.link.transfer(part)
        self.keeper.holds(part, new_part=new_part)
        self.total = len(part)

    async def _keep_still(self, watch: HoldWatch) -> None:
        await keep_still(
            self.link,
            watch,
            self.mission.keep_out,
            drift_m=self.limits.hold_drift_m,
            keep_out_m=self.limits.keep_out_m,
            send=self._send,
        )

    def _from_here(self, part: list[MissionItemSpec]) -> list[MissionItemSpec]:
        """The part setting off from where the rover stands (`set_off_from`): a rover
        that braked a little past the stop would otherwise turn round to reach the
        planned point first (a PX4 rover circles back to a waypoint it overshot)."""
        where = self.link.position
        return part if where is None else set_off_from(part, *where)

    # -- the end --------------------------------------------------------------------
    async def _brake_and_finish(self) -> None:
        await self._brake()
        await self._finish(driven=True)

    async def _brake(self) -> str:
        self._save()
        return await brake(self.link, self.limits.brake_timeout_s)

    async def _finish(self, *, driven: bool) -> None:
        """Store the cruise and say the mission ended (only once it is stored, so a page
        that sees the end can load the cruise at once)."""
        if self.phase is P.BRAKING:
            self._fire(E.BRAKED)
        self._closed = True
        await self._flush()
        assert self.machine.outcome is not None
        outcome, reason = self.machine.outcome.value, self.machine.reason
        loop = asyncio.get_running_loop()
        try:
            await loop.run_in_executor(
                self._executor, self.hooks.finish, self.mission.id, outcome, reason, driven
            )
        except Exception:
            log.exception("could not store the cruise of mission %s", self.mission.id)
        self.link.set(
            recording=False,
            holding=None,
            hold_left_s=None,
            part=None,
            parts=None,
            mission_id=None,
            phase=outcome,
            time_left_s=None,
        )
        self._on_end(self)

    async def _flush(self) -> None:
        if not self.pending:
            return
        rows, self.pending = self.pending, []
        loop = asyncio.get_running_loop()
        try:
            await loop.run_in_executor(
                self._executor, self.hooks.save_samples, self.mission.id, rows
            )
        except Exception:
            log.exception(
                "could not store %d track samples of mission %s", len(rows), self.mission.id
            )
            self.pending = rows + self.pending

    # -- after a restart ------------------------------------------------------------
    async def take_up(self, held: int | None) -> None:
        """Take up the mission a restarted server found stored as ``mission.phase``
        (its progress in ``mission.progress``), the vehicle holding part ``held`` (None:
        none of this mission's parts)."""
        progress = self.mission.progress or {}
        phase = Phase(self.mission.phase)
        state = self.link.current.get("state", 0)
        if phase is P.UPLOADED:
            return  # nothing ran: Start as usual (it fails if the vehicle lost the part)
        self.started = True
        self.part = int(progress.get("part", held or 0))
        if phase is P.BRAKING:  # a Stop, or an end, under way when the server stopped
            outcome = Phase(progress.get("outcome") or "stopped")
            self.machine.restore(P.BRAKING, outcome, progress.get("reason"))
            self._spawn_end(self._brake_and_finish())
            return
        self.machine.restore(P.DRIVING)
        if held is None:
            self._spawn_end(self.fault("the rover holds another mission after a restart"))
            return
        self.part = held
        self.keeper.part = self.mission.parts[held]
        self.total = len(self.keeper.part)
        self.link.set(
            mission_id=self.mission.id, recording=True, part=held + 1, parts=len(self.mission.parts)
        )
        self.keeper.set_off(self.link.position)
        stopped_at = int(progress.get("part", -1))
        if phase in STOPS and stopped_at == held and state == 5:
            left = float(progress.get("stop_left_s") or 0.0)
            at, rate = float(progress.get("at") or time.time()), float(progress.get("rate") or 1.0)
            left -= (time.time() - at) * rate  # the vehicle held the stop meanwhile
            log.info("mission %s: taking up its stop with %.1f s left", self.mission.id, left)
            self._part_done(None, left=left)
        elif phase is P.ADVANCING and stopped_at == held and state == 5:
            self.machine.restore(P.ADVANCING)  # its stop is over: on to the next part
            self._spawn(self._next_part(disarmed=not self.link.get("armed")))
        elif state == 5:  # the part ended while no one was watching: its stop from now
            self._part_done(None)
        elif state in (3, 4) and self.link.get("armed"):
            log.info("resumed mission %s (part %d) after a restart", self.mission.id, held + 1)
        else:
            self._spawn_end(self.fault("the rover was not driving it after a restart"))

    # -- plumbing -------------------------------------------------------------------
    def _fire(self, event: Event, reason: str | None = None) -> None:
        self.machine.fire(event, reason)
        self.link.set(phase=self.phase.value)
        self._save()

    def _save(self) -> None:
        """Store where the mission is (in order, in the hooks' thread; not awaited)."""
        progress = {
            "phase": self.phase.value,
            "outcome": self.machine.outcome.value if self.machine.outcome else None,
            "reason": self.machine.reason,
            "part": self.part,
            "item": self._seq,
            "stop_left_s": None if self.stop_left is None else round(self.stop_left, 2),
            "at": time.time(),
            "rate": round(self.link.clock_rate(), 3),
        }
        self._executor.submit(self.hooks.save_progress, self.mission.id, progress)

    def time_left(self) -> float | None:
        """Seconds the forecast says are left: the rest of the route's parts at their
        speed and the stops to come, scaled to the forecast's total."""
        if self.mission.seconds is None or self.phase in ENDED:
            return None
        stops = {s.part: s.seconds for s in self.mission.stops}
        total = sum(self._drive_s) + sum(stops.values())
        if total <= 0:
            return None
        part = self.part
        done_share = _share_done(self.keeper.part, self.link.current.get("seq", 0))
        left = self._drive_s[part] * (1 - done_share) if self.phase is P.DRIVING else 0.0
        if self.phase is P.DRIVING or self.phase is P.STARTING:
            left += stops.get(part, 0.0)
        elif self.phase in STOPS:
            left += self.stop_left or 0.0
        left += sum(self._drive_s[part + 1 :]) + sum(s for k, s in stops.items() if k > part)
        return round(left * self.mission.seconds / total, 1)

    def _spawn(self, coro: Coroutine[Any, Any, None], guarded: bool = True) -> asyncio.Task[None]:
        """A task of this mission (a `stop` cancels it); ``guarded``: an error in it is
        a bug, which ends the mission safely."""
        loop = asyncio.get_running_loop()
        task = loop.create_task(self._guarded(coro) if guarded else coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        return task

    def _spawn_end(self, coro: Coroutine[Any, Any, None]) -> None:
        """A task that ends the mission: once one runs, no other starts."""
        if self._ending is not None or self.ended:
            coro.close()
            return
        self._ending = self._spawn(coro)

    def _send(self, coro: Coroutine[Any, Any, None]) -> None:
        """A one-off command of this mission (cancelled by a Stop like its other tasks)."""
        task = self.link.send(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _guarded(self, coro: Coroutine[Any, Any, None]) -> None:
        try:
            await coro
        except (asyncio.CancelledError, _Closed):
            raise
        except Exception as exc:  # a bug: end the mission safely and say so
            log.exception("mission %s: %s", self.mission.id, exc)
            if not self.ended:
                await self.fault(f"internal error: {type(exc).__name__}: {exc}")

    async def _cancel_tasks(self) -> None:
        """Cancel every task of this mission but the one calling, and wait for them."""
        me = asyncio.current_task()
        tasks = [t for t in self._tasks if t is not me and t is not self._ending]
        for task in tasks:
            task.cancel()
        if tasks:
            await asyncio.wait(tasks, timeout=5.0)


def _part_seconds(items: list[MissionItemSpec]) -> float:
    """Seconds a part's legs take at its speed (DO_CHANGE_SPEED), along its waypoints."""
    pts = [it.latlon for it in items if it.command == NAV_WAYPOINT]
    metres = sum(distance_m(a, b) for a, b in zip(pts[:-1], pts[1:], strict=True))
    speed = next((it.param2 for it in items if it.command == 178 and it.param2 > 0), 1.0)
    return metres / speed


def _share_done(items: list[MissionItemSpec], seq: int) -> float:
    """The share of a part's waypoint legs before item ``seq``."""
    pts = [(k, it.latlon) for k, it in enumerate(items) if it.command == NAV_WAYPOINT]
    legs = [distance_m(a, b) for (_, a), (_, b) in zip(pts[:-1], pts[1:], strict=True)]
    total = sum(legs)
    if total <= 0:
        return 0.0
    done = sum(leg for (k, _), leg in zip(pts[1:], legs, strict=True) if k < seq)
    return min(done / total, 1.0) if math.isfinite(done) else 0.0
