"""The route guard's side of a running mission: keeping the rover on the part it drives.

`RoverLink` watches the vehicle; this mixin decides from each position what to do while a
part runs, and does it through the link's commands:

* off the route, into water or obstacles, or past the field's edge: hold, and send the
  rest of the part from where the rover stands (`_guard`, `_recover`);
* a waypoint passed wide of PX4's acceptance radius: move PX4 on, or turn the rover onto
  the next leg itself when PX4's own way back would touch keep-out ground (`_move_on`);
* the end of a part: wait out its stop (refill or spray) with the rover held still, then
  upload and start the next part, or finish (`_advance`).

The geometry lives in `app.rover.guard`; docs/rover.md has what was measured on PX4.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Coroutine
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from app.errors import Conflict, RoverUnavailable
from app.rover.builder import set_off_from
from app.rover.guard import (
    KeepOut,
    clearance_onto_next_leg,
    distance_to_route,
    past_waypoint,
    rest_of_part,
)
from app.rover.protocol import (
    DO_SET_ACTUATOR,
    NAV_WAYPOINT,
    MissionItemSpec,
    distance_m,
    to_autopilot,
)
from app.rover.state import ActiveMission, Recording
from planner.vehicle import Vehicle

if TYPE_CHECKING:
    from app.rover.link import UploadReport

log = logging.getLogger("fieldant.rover")

# Metres beyond a waypoint, along the leg into it, at which the link takes it as passed.
PASSED_M = 0.3
# Metres from a stop within which a rover beyond it is taken to have reached it.
STOP_PASSED_M = 1.5
# Metres deeper than where it was held that a recovery may take the rover on its way out.
ESCAPE_SLACK_M = 0.2
# Past the field's edge, as much as a turn back takes: held there facing out, a forward-only
# rover with 1.5 m turns goes that much further before it heads back in.
EDGE_ESCAPE_M = 1.5
# Metres beyond the routes' headland (FIELDANT_ROVER_EDGE_M) at which the guard holds: PX4
# strays up to 0.9 m from the curves routes keep 0.75 m inside that line (a SITL campaign
# turning out of a corner was held at 1.5 m four times).
EDGE_SLACK_M = 1.0
# Turns back onto a leg after a waypoint passed wide, per part (`MissionPilot._move_on`);
# each moves the rover on by at least one waypoint, and a turn's own corners can be missed.
MAX_REJOINS = 3
# Metres a rover in a stop may coast from PX4's hold point before the point is moved to it.
RECENTRE_M = 0.25


class MissionPilot:
    """The guard and the stops of a running mission; mixed into `RoverLink`, whose
    settings, state and commands it uses (declared here for the type checker)."""

    active: ActiveMission | None
    vehicle: Vehicle
    off_route_m: float
    keep_out_m: float
    rejoin_clearance_m: float
    edge_m: float
    hold_drift_m: float
    mission: Any
    action: Any
    direct: Any
    _system: Any
    _loop: asyncio.AbstractEventLoop
    _current: dict[str, int]
    _finishing: bool
    _on_vehicle: list[MissionItemSpec]
    _uploads: int
    _altitude: float
    _hold_task: asyncio.Task[None] | None

    if TYPE_CHECKING:

        def _get(self, name: str) -> Any: ...
        def _set(self, **values: Any) -> None: ...
        def _send(self, coro: Coroutine[Any, Any, None]) -> None: ...
        async def _commands_done(self, timeout: float = 3.0) -> None: ...
        async def _hold_vehicle(self) -> bool: ...
        async def _arm(self) -> None: ...
        async def _set_pump(self, value: float) -> None: ...
        async def _transfer(self, items: list[MissionItemSpec]) -> UploadReport: ...
        async def _finish(
            self, status: str, reason: str | None, *, disarm: bool = True
        ) -> None: ...

    @property
    def _keep_out(self) -> KeepOut | None:
        """The loaded mission's non-drivable ground (None before one is loaded)."""
        return self.active.keep_out if self.active is not None else None

    def _guard(self, rec: Recording, lat: float, lon: float) -> None:
        """Put a rover that left the part it drives back on it (see `app.rover.guard`)."""
        if rec.recovering or rec.advancing or self._finishing or not self._on_vehicle:
            return
        if self._current.get("state") != 3 or self._get("mode") != "MISSION":
            return
        off = distance_to_route(lat, lon, self._on_vehicle)
        keep_out = self._keep_out
        deep = keep_out.depth(lat, lon) if keep_out is not None else 0.0
        out = keep_out.beyond(lat, lon) if keep_out is not None else 0.0
        # A part that set off from inside may drive out, not deeper (`_escape_from_here`).
        rec.escape = (min(rec.escape[0], deep), min(rec.escape[1], out))
        deep_ok = max(self.keep_out_m, rec.escape[0] + ESCAPE_SLACK_M)
        out_ok = max(self.edge_m + EDGE_SLACK_M, rec.escape[1] + EDGE_ESCAPE_M)
        if off > self.off_route_m or deep > deep_ok or out > out_ok:
            rec.recovering = True
            self._hold_task = self._loop.create_task(self._recover(rec, off, deep, out))

    def _move_on(self, rec: Recording, lat: float, lon: float) -> None:
        """Take a waypoint the rover passed wide of as reached: PX4 is told to go on to
        the item after it (`app.rover.guard.past_waypoint` says why)."""
        if rec.recovering or rec.advancing or self._finishing or not self._on_vehicle:
            return
        if self._current.get("state") != 3 or self._get("mode") != "MISSION":
            return
        seq = self._current.get("seq", 0)
        if rec.moved_on is not None and rec.moved_on >= (self._uploads, seq):
            return  # once, and never back: PX4 may be past the item it last reported
        beyond = past_waypoint(self._on_vehicle, seq, lat, lon)
        if beyond is None or beyond < PASSED_M:
            return
        rec.moved_on = (self._uploads, seq)
        active = self.active
        if all(it.command != NAV_WAYPOINT for it in self._on_vehicle[seq + 1 :]):
            stop = self._on_vehicle[seq]
            if active is None or distance_m((lat, lon), stop.latlon) > STOP_PASSED_M:
                return  # far off to the side: the guard brings it back
            log.info(
                "rover passed the stop at item %d of part %d outside PX4's acceptance "
                "radius: held where it is",
                seq,
                rec.part + 1,
            )
            rec.advancing = True
            self._hold_task = self._loop.create_task(self._stop_past_end(rec, active))
            return
        heading = self._get("heading")
        keep_out = self._keep_out
        if keep_out is not None and heading is not None and rec.rejoins < MAX_REJOINS:
            clear = clearance_onto_next_leg(
                self._on_vehicle, seq, lat, lon, heading, keep_out, self.vehicle
            )
            if clear < self.rejoin_clearance_m:
                log.info(
                    "rover passed item %d of part %d outside PX4's acceptance radius, and "
                    "PX4's way back onto the next leg comes %.2f m from water, obstacles or "
                    "the field's edge: holding it and turning it onto that leg",
                    seq,
                    rec.part + 1,
                    clear,
                )
                rec.rejoins += 1
                rec.recovering = True
                self._hold_task = self._loop.create_task(self._resend_from_here(rec, seq + 1))
                return
        log.info(
            "rover passed item %d of part %d outside PX4's acceptance radius: going on",
            seq,
            rec.part + 1,
        )
        self._send(self._set_current(rec, seq + 1, self._uploads))

    async def _stop_past_end(self, rec: Recording, active: ActiveMission) -> None:
        """End a part whose last waypoint the rover passed wide of, as PX4 would have on
        reaching it: HOLD, the pump as the part's closing item sets it, then its stop.
        PX4 itself drives straight on for good (SITL: a 45-degree turn 0.95 m before a
        spray stop, missed; 3.8 m on, spraying, then the guard's 12 m loop back)."""
        try:
            await self._hold_vehicle()
            closing = self._on_vehicle[-1] if self._on_vehicle else None
            if closing is not None and closing.command == DO_SET_ACTUATOR:
                with contextlib.suppress(Exception):
                    await self._set_pump(closing.param1)
        except BaseException:
            rec.advancing = False
            raise
        await self._advance(rec, active)

    async def _set_current(self, rec: Recording, seq: int, upload: int) -> None:
        """Send one MISSION_SET_CURRENT for ``seq``, and nothing after it.

        Not MAVSDK's ``set_current_mission_item``: it sends MISSION_SET_CURRENT again for
        every MISSION_CURRENT that names another item, and PX4 answers only in its 1 Hz
        MISSION_CURRENT stream (0.5 s in SITL), so a rover that reached ``seq`` meanwhile
        was sent back to it, and then through the rest of its part inside a 3 m
        acceptance radius. DO_SET_MISSION_CURRENT, which has an ACK, is UNSUPPORTED on
        this PX4 (docs/rover.md)."""
        from mavsdk.plugins.mavlink_direct import MavlinkDirectError

        # PX4 may have reached it after all, or the part been replaced or be being
        # replaced (a recovery, the next part) meanwhile.
        if self._uploads != upload or self._current.get("seq") != seq - 1:
            return
        if rec.recovering or rec.advancing or self._finishing:
            return
        sysid = await self._system.get_system_id()
        try:
            await self.direct.send_message(to_autopilot("MISSION_SET_CURRENT", sysid, seq=seq))
        except MavlinkDirectError as exc:
            log.warning("could not move the rover on to item %d: %s", seq, exc)

    async def _recover(self, rec: Recording, off: float, deep: float, out: float) -> None:
        seq = self._current.get("seq", 0)
        rec.recoveries += 1
        if rec.recoveries > 3:
            try:
                await self._hold_vehicle()
                log.warning("rover off its route a 4th time in part %d: stopping", rec.part + 1)
                await self._finish(
                    "interrupted",
                    f"the rover left its route {rec.recoveries} times in part {rec.part + 1} "
                    f"({off:.0f} m off, {deep:.1f} m into water or obstacles, {out:.1f} m "
                    "beyond the field's edge)",
                )
            finally:
                rec.recovering = False
            return
        log.warning(
            "rover %.1f m off its route, %.1f m into water or obstacles and %.1f m beyond "
            "the field's edge, heading for item %d of part %d: holding it and sending the "
            "rest of the part from where it stands",
            off,
            deep,
            out,
            seq,
            rec.part + 1,
        )
        await self._resend_from_here(rec, seq)

    async def _resend_from_here(self, rec: Recording, seq: int) -> None:
        """Hold the rover, then send the part from item ``seq`` on, setting off from where
        it stands with a turn onto the leg into that item (`app.rover.guard.rest_of_part`)."""
        from mavsdk.plugins.mission_raw import MissionRawError

        try:
            await self._hold_vehicle()
            lat, lon = self._get("lat"), self._get("lon")
            self._escape_from_here(rec)
            part = rest_of_part(
                self._on_vehicle, seq, lat, lon, self._get("heading"), keep_out=self._keep_out
            )
            await self._commands_done()
            await self._transfer(part)
            rec.total = len(part)
            await self.mission.start_mission()
        except (Conflict, RoverUnavailable, MissionRawError) as exc:
            await self._finish("interrupted", f"could not put the rover back on its route: {exc}")
        finally:
            rec.recovering = False

    async def _advance(self, rec: Recording, active: ActiveMission) -> None:
        """A part has ended: wait out its stop, then upload and start the next part."""
        from mavsdk.plugins.action import ActionError
        from mavsdk.plugins.mission_raw import MissionRawError

        stop = active.stop_after(rec.part)
        watch = _HoldWatch(self._get("lat"), self._get("lon"))
        try:
            if stop is not None:
                kind = "refill" if stop.refill else "spray"
                end = time.monotonic() + stop.seconds
                while (left := end - time.monotonic()) > 0:
                    self._set(holding=kind, hold_left_s=round(left, 1))
                    await asyncio.sleep(min(left, 0.1))
                    await self._stop_creeping(watch, active)
                self._set(holding=None, hold_left_s=None)
            if rec.part == len(active.parts) - 1:
                await self._finish("complete", None)
                return
            part = self._from_here(active.parts[rec.part + 1])
            for attempt in range(4):
                try:
                    await self._commands_done()
                    await self._transfer(part)
                    rec.total = len(part)
                    # Disarmed to stop a creep (below): telemetry may not say so yet.
                    if watch.disarmed or not self._get("armed"):
                        await self._arm()  # asks again while PX4 denies it for a moment
                    await self.mission.start_mission()
                    break
                except (Conflict, RoverUnavailable, MissionRawError, ActionError) as exc:
                    log.warning("part %d of mission %s: %s", rec.part + 2, rec.mission_id, exc)
                    if attempt == 3:
                        await self._finish("interrupted", f"part {rec.part + 2} failed: {exc}")
                        return
                    await asyncio.sleep(1.0)
            rec.part += 1
            rec.recoveries = rec.rejoins = 0  # the limits are per part
            self._escape_from_here(rec)
            self._set(part=rec.part + 1)
        finally:
            rec.advancing = False

    def _escape_from_here(self, rec: Recording) -> None:
        """A part that sets off where the rover stands: if that is inside water or
        obstacles, or past the field's edge, the rover can only drive out from there, so
        the guard lets it go no deeper than that (plus slack) for the rest of the part.
        Held 0.7 m past the edge, a farm run's every recovery set it off again at once."""
        lat, lon, keep_out = self._get("lat"), self._get("lon"), self._keep_out
        if keep_out is None or lat is None or lon is None:
            rec.escape = (0.0, 0.0)
            return
        rec.escape = (keep_out.depth(lat, lon), keep_out.beyond(lat, lon))

    async def _stop_creeping(self, watch: _HoldWatch, active: ActiveMission) -> None:
        """Keep a rover still during a stop. PX4's rover in HOLD drives back to its hold
        point when it coasted past it, in a loop (once 5 m into the pond from a refill
        point): the hold point follows a coasting rover (`_hold_here`), and a rover that
        moves anyway is disarmed, motors and pump off at once; the next part arms it."""
        lat, lon = self._get("lat"), self._get("lon")
        if watch.disarmed or lat is None or lon is None or not self._get("armed"):
            return
        if watch.off_hold_m(lat, lon) > RECENTRE_M and time.monotonic() - watch.moved_at > 0.2:
            watch.held_at, watch.moved_at = (lat, lon), time.monotonic()
            self._send(self._hold_here(lat, lon))
        drift = watch.drift_m(lat, lon)
        deep = active.keep_out.depth(lat, lon) if active.keep_out is not None else 0.0
        if drift <= self.hold_drift_m and deep <= self.keep_out_m:
            return
        from mavsdk.plugins.action import ActionError

        watch.disarmed = True
        log.warning(
            "rover moving during a stop (%.1f m from where it stopped, %.1f m into water or "
            "obstacles): disarming it until the next part",
            drift,
            deep,
        )
        try:
            await self.action.disarm()
        except ActionError as exc:
            log.warning("could not disarm the creeping rover: %s", exc)

    async def _hold_here(self, lat: float, lon: float) -> None:
        """Move PX4's hold point to where the rover coasted: held more than NAV_ACC_RAD
        (0.5 m) from it, PX4's rover drives back, which an Ackermann rover does in a loop
        at cruise speed (SITL: coasting 0.5 m at 0.6 m/s with the throttle at 0, then a
        circle at 1.4 m/s). DO_REPOSITION to where it stands keeps it within the radius."""
        from mavsdk.plugins.action import ActionError

        log.info("rover coasting at a stop: its hold point moved to where it stands")
        try:
            await self.action.goto_location(lat, lon, self._altitude, math.nan)
        except ActionError as exc:
            log.warning("could not move the hold point to the coasting rover: %s", exc)

    def _from_here(self, part: list[MissionItemSpec]) -> list[MissionItemSpec]:
        """The part setting off from where the rover stands (`set_off_from`).

        A rover that braked a little past the stop would otherwise turn round to reach
        the planned point first: a PX4 rover circles back to a waypoint it overshot.
        """
        lat, lon = self._get("lat"), self._get("lon")
        if lat is None or lon is None:
            return part
        return set_off_from(part, lat, lon)


@dataclass
class _HoldWatch:
    """Where the rover stood when a stop began, where PX4 holds it now, and whether it
    was disarmed since."""

    lat: float | None
    lon: float | None
    disarmed: bool = False
    held_at: tuple[float, float] | None = None
    moved_at: float = 0.0

    def __post_init__(self) -> None:
        if self.lat is not None and self.lon is not None:
            self.held_at = (self.lat, self.lon)

    def drift_m(self, lat: float, lon: float) -> float:
        if self.lat is None or self.lon is None:
            return 0.0
        return distance_m((self.lat, self.lon), (lat, lon))

    def off_hold_m(self, lat: float, lon: float) -> float:
        return distance_m(self.held_at, (lat, lon)) if self.held_at is not None else 0.0
