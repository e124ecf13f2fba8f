"""The MAVLink link to the rover, in a thread and event loop of its own (MAVSDK asyncio).

Nothing the web server does can delay it: HTTP handlers hand their requests over with
`RoverLink.call` and await the answer, and the link writes to the database only through
the hooks it was given, in its own executor. It subscribes to what it uses, by name (a
PX4 link carries about 380 messages a second), and asks PX4 to slow the streams it does
not need.

While a mission runs it records the track (position, pump flow read back from the
vehicle's servo output, the drought sensor's readings from its own MAVLink component),
holds the rover at the route's stops (HOLD mode, pump as the stop says, then back to
MISSION: PX4's rover does not stand still on NAV_DELAY), and decides the end from the
vehicle: complete (PX4's mission state), stopped (by us) or interrupted (the vehicle gone
for longer than ``lost_timeout_s``; a vehicle that comes back sooner resumes the same
recording). After the end it switches the pump off and disarms.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import json
import logging
import math
import threading
import time
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, replace
from typing import Any, TypeVar

from app.errors import Conflict, RoverUnavailable
from app.rover.pilot import MissionPilot
from app.rover.protocol import (
    MISSION_RESULTS,
    NAV_WAYPOINT,
    MissionItemSpec,
    distance_m,
    first_difference,
    to_autopilot,
)
from app.rover.state import (
    MISSION_STATES,
    ActiveMission,
    Recording,
    RoverState,
    Sample,
    real_position,
)
from planner.vehicle import Vehicle

log = logging.getLogger("fieldant.rover")
T = TypeVar("T")

# PX4 parameters the route model reads (Vehicle field -> parameter).
VEHICLE_PARAMS = {
    "wheel_base": "RA_WHEEL_BASE",
    "max_steer": "RA_MAX_STR_ANG",
    "nav_acc_rad": "NAV_ACC_RAD",
    "acc_rad_gain": "RA_ACC_RAD_GAIN",
    "acc_rad_max": "RA_ACC_RAD_MAX",
    "lookahead_gain": "PP_LOOKAHD_GAIN",
    "lookahead_min": "PP_LOOKAHD_MIN",
    "lookahead_max": "PP_LOOKAHD_MAX",
    "yaw_p": "RO_YAW_P",
}
# Metres a rover must move to count as moving (`RoverLink._stalled`): more than a creep.
MOVED_M = 0.5
# Streams PX4 sends on its API link that FieldAnt does not read: (message id, Hz).
SLOWER_STREAMS = ((30, 2), (31, 1), (32, 1), (83, 1), (85, 1), (105, 1), (331, 1), (132, 1))


@dataclass(frozen=True)
class PumpWiring:
    """Which servo output carries the pump and the pulse widths of off and full flow."""

    servo: int = 3
    pwm_off: int = 1000
    pwm_full: int = 2000
    actuator_index: int = 0
    off_value: float = -1.0

    def flow(self, pwm: int) -> float:
        return min(max((pwm - self.pwm_off) / (self.pwm_full - self.pwm_off), 0.0), 1.0)


@dataclass(frozen=True)
class LinkHooks:
    """How the link stores what it records; called in the link's executor threads."""

    save_samples: Callable[[int, list[Sample]], None]
    finish: Callable[[int, str, str | None], None]


@dataclass(frozen=True)
class UploadReport:
    count: int
    seconds: float


class RoverLink(MissionPilot):
    """The link to one vehicle at ``url``; see the module docstring (and `MissionPilot`
    for what it does while a part runs)."""

    def __init__(
        self,
        url: str,
        hooks: LinkHooks,
        *,
        connect_timeout_s: float = 5.0,
        lost_timeout_s: float = 30.0,
        confirm_timeout_s: float = 8.0,
        off_route_m: float = 3.0,
        keep_out_m: float = 0.3,
        rejoin_clearance_m: float = 0.1,
        edge_m: float = 1.5,
        stall_timeout_s: float = 60.0,
        hold_drift_m: float = 1.5,
        arm_wait_s: float = 10.0,
        pump: PumpWiring | None = None,
        resume: ActiveMission | None = None,
    ) -> None:
        self.url = url
        self.hooks = hooks
        self.connect_timeout_s = connect_timeout_s
        self.lost_timeout_s = lost_timeout_s
        self.confirm_timeout_s = confirm_timeout_s
        self.off_route_m = off_route_m
        self.keep_out_m = keep_out_m
        #: the least clearance PX4's way back onto a leg may have after a waypoint passed
        #: wide (less, and the link turns the rover onto it itself)
        self.rejoin_clearance_m = rejoin_clearance_m
        self.stall_timeout_s = stall_timeout_s
        #: how far beyond the field's edge the rover may go (`app.rover.guard.KeepOut`)
        self.edge_m = edge_m
        #: how far the rover may move during a stop before it is disarmed
        self.hold_drift_m = hold_drift_m
        #: how long a start tries again while the vehicle denies arming (`_arm`)
        self.arm_wait_s = arm_wait_s
        self.pump = pump or PumpWiring()
        self._resume = resume
        self._state = RoverState(url=url)
        self._state_lock = threading.Lock()
        self.version = 0
        self.active: ActiveMission | None = None
        self.recording: Recording | None = None
        self.vehicle = Vehicle()
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._run, name="fieldant-rover", daemon=True)
        self._ready = threading.Event()
        self._tasks: list[asyncio.Task[None]] = []
        self._mavsdk: Any = None
        self._system: Any = None
        self._found: asyncio.Event | None = None
        self._lock: asyncio.Lock | None = None
        self._texts: list[tuple[float, str]] = []
        self._last_requested: int | None = None
        self._last_ack: int | None = None
        self._current: dict[str, int] = {}
        self._lost_at: float | None = None
        self._hold_task: asyncio.Task[None] | None = None
        self._finishing = False
        self._on_vehicle: list[MissionItemSpec] = []  # the part the vehicle holds
        self._uploads = 0  # parts transferred so far: which one the vehicle holds
        self._altitude = 0.0  # metres above sea level, for commands that need one
        self._commands: set[asyncio.Task[None]] = set()  # one-off commands in flight

    # -- thread and loop ------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()
        self._ready.wait(10)

    def stop(self) -> None:
        """Stop the link; a running mission keeps running on the vehicle (see reconcile)."""
        if not self._thread.is_alive():
            return
        fut = asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop)
        with contextlib.suppress(Exception):
            fut.result(timeout=15)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=15)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.set_default_executor(
            concurrent.futures.ThreadPoolExecutor(8, thread_name_prefix="fieldant-rover-io")
        )
        self._loop.run_until_complete(self._boot())
        self._ready.set()
        self._loop.run_forever()
        self._loop.close()

    async def call(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run ``coro`` in the link's loop and await its result from any other loop."""
        return await asyncio.wrap_future(asyncio.run_coroutine_threadsafe(coro, self._loop))

    # -- state ----------------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        with self._state_lock:
            return self._state.as_dict()

    def _set(self, **values: Any) -> None:
        with self._state_lock:
            changed = any(getattr(self._state, k) != v for k, v in values.items())
            if changed:
                for k, v in values.items():
                    setattr(self._state, k, v)
                self.version += 1

    def _get(self, name: str) -> Any:
        with self._state_lock:
            return getattr(self._state, name)

    async def changed(self, seen: int, timeout: float) -> int:
        """Wait (from any loop) until the state's version differs from ``seen``."""
        deadline = time.monotonic() + timeout
        while self.version == seen and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        return self.version

    # -- lifecycle (in the link's loop) ---------------------------------------------
    async def _boot(self) -> None:
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

        self._found = asyncio.Event()
        self._lock = asyncio.Lock()
        self._mavsdk = Mavsdk(
            Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        )
        try:
            await self._mavsdk.add_any_connection(self.url)
        except Exception as exc:  # a bad URL or a port in use: report it, keep serving
            self._set(error=f"cannot open {self.url}: {exc}")
            log.error("rover link: cannot open %s: %s", self.url, exc)
            return
        self._spawn(self._discover())
        self._spawn(self._watchdog())

    async def _shutdown(self) -> None:
        if self._hold_task is not None:
            self._hold_task.cancel()
        await self._flush()
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        self._tasks.clear()
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None

    def _spawn(self, coro: Coroutine[Any, Any, None]) -> None:
        self._tasks.append(self._loop.create_task(coro))

    async def _commands_done(self, timeout: float = 3.0) -> None:
        """Wait for one-off commands in flight before a mission transfer: MAVSDK's mission
        protocol takes one exchange at a time (a farm run's recovery hung after a
        MISSION_SET_CURRENT, the suspected cause)."""
        if self._commands:
            await asyncio.wait(set(self._commands), timeout=timeout)

    def _send(self, coro: Coroutine[Any, Any, None]) -> None:
        """Run a one-off command beside the watchers (the loop keeps only weak references
        to tasks: the set holds each until it is done)."""
        task = self._loop.create_task(coro)
        self._commands.add(task)
        task.add_done_callback(self._commands.discard)

    async def _discover(self) -> None:
        while self._system is None:
            system = await self._mavsdk.first_autopilot(timeout_s=1.0)
            if system is not None:
                self._attach(system)

    def _attach(self, system: Any) -> None:
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
        from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
        from mavsdk.asyncio.plugins.param import ParamAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

        self._system = system
        self.mission = MissionRawAsync(system)
        self.action = ActionAsync(system)
        self.telemetry = TelemetryAsync(system)
        self.direct = MavlinkDirectAsync(system)
        self.params = ParamAsync(system)
        assert self._found is not None
        self._found.set()
        self._set(connected=True)
        for watcher in (
            self._watch_connection,
            self._watch_position,
            self._watch_heading,
            self._watch_armed,
            self._watch_mode,
            self._watch_battery,
            self._watch_home,
            self._watch_text,
            self._tune_streams,
            self._read_vehicle,
            self._flusher,
        ):
            self._spawn(watcher())
        for name in (
            "MISSION_ACK",
            "MISSION_REQUEST_INT",
            "MISSION_CURRENT",
            "SERVO_OUTPUT_RAW",
            "NAMED_VALUE_FLOAT",
        ):
            self._spawn(self._watch_message(name))
        if self._resume is not None:
            self._spawn(self._reconcile(self._resume))
            self._resume = None

    # -- telemetry ------------------------------------------------------------------
    async def _watch_connection(self) -> None:
        async for connected in self._system.is_connected_state():
            if connected:
                if self._lost_at is not None:
                    gone = time.monotonic() - self._lost_at
                    log.warning("rover link: vehicle found again after %.1f s", gone)
                self._lost_at = None
                self._set(connected=True, lost_for_s=None)
            else:  # what we knew of the vehicle is stale now
                if self._lost_at is None and self._get("connected"):
                    log.warning("rover link: vehicle lost (no heartbeat)")
                self._lost_at = self._lost_at or time.monotonic()
                self._set(connected=False, lat=None, lon=None, home=None, heading=None)

    async def _watchdog(self) -> None:
        """Close a recording as interrupted once the vehicle has been gone too long, or
        has stood still too long while it should drive (`_stalled`)."""
        while True:
            await asyncio.sleep(0.5)
            if self._lost_at is None:
                await self._stalled()
                continue
            if self.recording is not None:  # standing still is not known while it is gone
                self.recording.moved_at = time.monotonic()
            gone = time.monotonic() - self._lost_at
            self._set(lost_for_s=round(gone, 1))
            if gone > self.lost_timeout_s and self.recording is not None:
                await self._finish("interrupted", f"no message from the rover for {gone:.0f} s")

    async def _stalled(self) -> None:
        """End a mission whose rover stands still while it should drive. Its mission
        would wait for ever: a disarmed PX4 rover in MISSION mode said "active" for 240 s
        (a campaign's second cruise), and a stuck one, or one PX4 put in HOLD itself, would
        too. Stops and the link's own holds and uploads are not standing still."""
        rec = self.recording
        if rec is None or self._finishing:
            return
        now = time.monotonic()
        if rec.advancing or rec.recovering or not rec.started:
            rec.moved_at = now
            return
        still = now - rec.moved_at
        if still <= self.stall_timeout_s:
            return
        mode, armed = self._get("mode"), self._get("armed")
        log.warning("rover has not moved for %.0f s in part %d: stopping", still, rec.part + 1)
        with contextlib.suppress(Exception):  # a stuck rover must not flood where it stands
            await self._hold_vehicle()
            await self._set_pump(self.pump.off_value)
            await self.action.disarm()
        await self._finish(
            "interrupted",
            f"the rover has not moved for {still:.0f} s in part {rec.part + 1} "
            f"({mode or 'no mode'}, {'armed' if armed else 'disarmed'})",
        )

    async def _watch_position(self) -> None:
        with contextlib.suppress(Exception):
            await self.telemetry.set_rate_position(10.0)
        async for pos in self.telemetry.subscribe_position():
            lat, lon = pos.latitude_deg, pos.longitude_deg
            if not real_position(lat, lon):
                continue
            self._set(lat=lat, lon=lon)
            if math.isfinite(pos.absolute_altitude_m):
                self._altitude = pos.absolute_altitude_m
            rec = self.recording
            if rec is not None:
                rec.pending.append(Sample(time.time(), lat, lon, self._get("pump") or 0.0))
                if rec.moved_from is None or distance_m(rec.moved_from, (lat, lon)) > MOVED_M:
                    rec.moved_from, rec.moved_at = (lat, lon), time.monotonic()
                self._guard(rec, lat, lon)
                self._move_on(rec, lat, lon)

    async def _watch_heading(self) -> None:
        async for heading in self.telemetry.subscribe_heading():
            if math.isfinite(heading.heading_deg):
                self._set(heading=round(heading.heading_deg, 1))

    async def _watch_armed(self) -> None:
        async for armed in self.telemetry.subscribe_armed():
            self._set(armed=armed)

    async def _watch_mode(self) -> None:
        async for mode in self.telemetry.subscribe_flight_mode():
            self._set(mode=mode.name)

    async def _watch_battery(self) -> None:
        async for battery in self.telemetry.subscribe_battery():
            pct = battery.remaining_percent
            self._set(battery=None if math.isnan(pct) else round(pct, 1))

    async def _watch_home(self) -> None:
        async for home in self.telemetry.subscribe_home():
            if real_position(home.latitude_deg, home.longitude_deg):
                self._set(home=[home.latitude_deg, home.longitude_deg])

    async def _watch_text(self) -> None:
        async for text in self.telemetry.subscribe_status_text():
            words = text.text.strip()
            self._texts = [*self._texts[-30:], (time.monotonic(), words)]
            self._set(status_text=words)
            log.info("rover says: %s", words)

    async def _watch_message(self, name: str) -> None:
        async for msg in self.direct.subscribe_message(name):
            f = json.loads(msg.fields_json)
            if name == "MISSION_REQUEST_INT":
                self._last_requested = int(f["seq"])
            elif name == "MISSION_ACK":
                self._last_ack = int(f["type"])
            elif name == "MISSION_CURRENT":
                self._on_current(f)
            elif name == "SERVO_OUTPUT_RAW":
                pwm = f.get(f"servo{self.pump.servo}_raw")
                if pwm is not None:
                    self._set(pump=round(self.pump.flow(int(pwm)), 3))
            elif name == "NAMED_VALUE_FLOAT" and msg.component_id != 1:
                # The sensor is its own component; PX4 echoes what it forwards as itself.
                if str(f.get("name", "")).strip("\x00") == "drought":
                    self._on_reading(float(f["value"]))

    def _on_current(self, f: dict[str, Any]) -> None:
        state = MISSION_STATES.get(int(f.get("mission_state", 0)), "unknown")
        self._current = {
            "seq": int(f["seq"]),
            "total": int(f.get("total", 0)),
            "state": int(f.get("mission_state", 0)),
        }
        self._set(
            mission_current=int(f["seq"]), mission_total=int(f.get("total", 0)), mission_state=state
        )
        rec, active = self.recording, self.active
        if rec is not None and not rec.started:
            now = self._current["state"]
            rec.started = now in (3, 4) or (now == 5 and rec.last_state in (2, 3, 4))
            rec.last_state = now
        if state == "complete" and rec is not None and active is not None and not rec.advancing:
            if self._current["total"] == rec.total and not self._finishing:
                rec.advancing = True
                self._hold_task = self._loop.create_task(self._advance(rec, active))

    def _on_reading(self, value: float) -> None:
        if not math.isfinite(value):
            return
        self._set(drought=round(value, 4))
        rec, lat, lon = self.recording, self._get("lat"), self._get("lon")
        if rec is not None and lat is not None:
            rec.pending.append(Sample(time.time(), lat, lon, self._get("pump") or 0.0, value))

    async def _tune_streams(self) -> None:
        """Ask the autopilot to slow streams nobody here reads (best effort)."""
        for message_id, hz in SLOWER_STREAMS:
            with contextlib.suppress(Exception):
                await self._command(511, float(message_id), 1e6 / hz)

    async def _read_vehicle(self) -> None:
        """The route model's parameters from the vehicle (PX4 names); defaults otherwise."""
        values: dict[str, float] = {}
        for name, param in VEHICLE_PARAMS.items():
            try:
                values[name] = float(await asyncio.wait_for(self.params.get_param_float(param), 3))
            except Exception:
                continue
        try:
            self.vehicle = replace(Vehicle(), **values)
        except Exception as exc:
            log.warning("vehicle parameters %s not usable (%s): using defaults", values, exc)
        log.info("vehicle parameters read: %s", values or "none (defaults)")

    async def _flusher(self) -> None:
        while True:
            await asyncio.sleep(1.0)
            await self._flush()

    async def _flush(self) -> None:
        rec = self.recording
        if rec is None or not rec.pending:
            return
        rows, rec.pending = rec.pending, []
        try:
            await self._loop.run_in_executor(None, self.hooks.save_samples, rec.mission_id, rows)
        except Exception:
            log.exception(
                "could not store %d track samples of mission %s", len(rows), rec.mission_id
            )
            rec.pending = rows + rec.pending

    # -- commands -------------------------------------------------------------------
    async def _command(self, command: int, *params: float) -> int:
        """COMMAND_LONG to the autopilot; returns its MAV_RESULT (NaN params as null)."""

        sysid = await self._system.get_system_id()
        values = list(params) + [0.0] * (7 - len(params))
        params_json = {f"param{k + 1}": None if math.isnan(v) else v for k, v in enumerate(values)}
        ack = await self.direct.send_command(
            to_autopilot("COMMAND_LONG", sysid, command=command, confirmation=0, **params_json)
        )
        return int(json.loads(ack.fields_json or "{}").get("result", -1))

    async def _set_pump(self, value: float) -> None:
        nan = math.nan
        result = await self._command(
            187, value, nan, nan, nan, nan, nan, float(self.pump.actuator_index)
        )
        if result != 0:
            log.warning("pump command %.2f answered %s", value, result)

    async def _vehicle(self) -> None:
        assert self._found is not None
        try:
            await asyncio.wait_for(self._found.wait(), self.connect_timeout_s)
        except TimeoutError:
            error = self._get("error")
            raise RoverUnavailable(
                error or f"no rover answered on {self.url} within {self.connect_timeout_s:g} s"
            ) from None
        if not self._get("connected"):
            raise RoverUnavailable(f"the rover on {self.url} stopped answering (link lost)")

    async def _home(self) -> tuple[float, float]:
        deadline = time.monotonic() + self.connect_timeout_s
        while self._get("home") is None or self._get("lat") is None:
            if time.monotonic() > deadline:
                raise RoverUnavailable(
                    f"the rover on {self.url} reports no home position (no GPS fix yet)"
                )
            await asyncio.sleep(0.05)
        home = self._get("home")
        return float(home[0]), float(home[1])

    def _texts_since(self, began: float) -> str:
        return "; ".join(dict.fromkeys(text for t, text in self._texts if t >= began))

    async def upload(self, items: list[MissionItemSpec]) -> UploadReport:
        """Upload, read back and compare item by item, and wait for the vehicle to accept it.

        PX4 acknowledges some missions that its feasibility check then rejects: that shows
        only in MISSION_CURRENT (no mission) and STATUSTEXT, so both are awaited.
        """
        assert self._lock is not None
        async with self._lock:
            await self._vehicle()
            await self._home()
            # Just after a mission's end (the link disarmed it) telemetry may still say
            # armed in MISSION mode for a moment: an upload right then was refused.
            deadline = time.monotonic() + 3.0
            while (
                self.recording is None
                and self._get("armed")
                and self._get("mode") == "MISSION"
                and time.monotonic() < deadline
            ):
                await asyncio.sleep(0.1)
            if self.recording is not None or (
                self._get("armed") and self._get("mode") == "MISSION"
            ):
                running = self.active.id if self.active else "a mission"
                raise Conflict(f"the rover is driving mission {running}: stop it first")
            self.active = None  # whatever the vehicle held is being replaced
            self._set(mission_id=None)
            return await self._transfer(items)

    async def _transfer(self, items: list[MissionItemSpec]) -> UploadReport:
        """Upload ``items``, read them back and check the vehicle will run them."""
        from mavsdk.plugins.mission_raw import MissionItem, MissionRawError

        raw = [MissionItem(**it.as_dict()) for it in items]
        self._last_requested = self._last_ack = None
        began = time.monotonic()
        try:
            for attempt in range(50):
                try:
                    await self.mission.upload_mission(raw)
                    break
                except MissionRawError as exc:
                    # MAVSDK learns that the vehicle speaks MISSION_INT from its
                    # AUTOPILOT_VERSION, a moment after it first appears.
                    if exc.result.name != "INT_MESSAGES_NOT_SUPPORTED" or attempt == 49:
                        raise
                    await asyncio.sleep(0.1)
        except MissionRawError as exc:
            if exc.result.name == "TIMEOUT":
                raise RoverUnavailable(
                    f"the upload to {self.url} timed out: the rover did not answer in time"
                ) from None
            for _ in range(20):  # the ACK reaches our subscription on its own path
                if self._last_ack is not None:
                    break
                await asyncio.sleep(0.01)
            seq = self._last_requested
            item = items[seq] if seq is not None and seq < len(items) else None
            where = f" at item {seq} ({item.name})" if item is not None else ""
            why = MISSION_RESULTS.get(self._last_ack or -1, exc.result.name)
            raise Conflict(f"the vehicle refused the mission{where}: {why}") from None
        seconds = time.monotonic() - began
        try:
            back = await self.mission.download_mission()
        except MissionRawError as exc:
            raise Conflict(f"read-back failed: {exc.result.name}") from None
        got = [
            MissionItemSpec(**{k: getattr(b, k) for k in MissionItemSpec.__dataclass_fields__})
            for b in back
        ]
        difference = first_difference(items, got)
        if difference is not None:
            raise Conflict(f"read-back mismatch: {difference}")
        await self._await_accepted(len(items), began)
        self._on_vehicle = items
        self._uploads += 1
        return UploadReport(len(items), seconds)

    async def _await_accepted(self, count: int, began: float) -> None:
        """Wait for PX4 to report the mission it checked: NO_MISSION with a reason (its
        feasibility check refused it) is a refusal at once; a silent NO_MISSION can be a
        MISSION_CURRENT sent before the check ran (seen once in CI), so only one that
        lasts the whole wait is."""
        deadline = time.monotonic() + 3.0
        refused = False
        while time.monotonic() < deadline:
            cur = self._current
            if cur.get("total") == count and cur.get("state", 0) != 0:
                refused = cur["state"] == 1
                if not refused:
                    return
                words = self._texts_since(began)
                if words:
                    raise Conflict(f"the vehicle stored the mission but will not run it: {words}")
            await asyncio.sleep(0.05)
        if refused:
            raise Conflict("the vehicle stored the mission but will not run it: no reason given")

    def load(self, mission: ActiveMission) -> None:
        """The uploaded mission FieldAnt recorded; from the app, after `upload`. The state
        names it at once (the upload's answer must not race the rover's state), the
        loop takes it up in turn."""
        self._set(mission_id=mission.id)
        self._loop.call_soon_threadsafe(self._load, mission)

    def _load(self, mission: ActiveMission) -> None:
        if mission.keep_out is not None:
            mission = replace(mission, keep_out=replace(mission.keep_out, edge_m=self.edge_m))
        self.active = mission

    async def start_mission(self, mission_id: int) -> None:
        """Arm, switch to mission mode and confirm the vehicle is really driving it."""
        from mavsdk.plugins.action import ActionError
        from mavsdk.plugins.mission_raw import MissionRawError

        assert self._lock is not None
        async with self._lock:
            await self._vehicle()
            if self.active is None or self.active.id != mission_id:
                held = self.active.id if self.active else "none"
                raise Conflict(
                    f"mission {mission_id} is not the one on the rover ({held}): upload it again"
                )
            began = time.monotonic()
            # Record from the first moment: the start waypoint is reached at once.
            self.recording = Recording(
                mission_id,
                last_state=self._current.get("state", 0),
                total=len(self.active.parts[0]),
            )
            self._escape_from_here(self.recording)
            self._finishing = False
            self._set(part=1, parts=len(self.active.parts))
            try:
                # The pump off before the motors arm: an output never set reads mid-scale
                # once armed (the simulator's 1500 us: half flow) until the mission's first
                # item sets it, and a transit was recorded with 0.04 L.
                with contextlib.suppress(Exception):
                    await self._set_pump(self.pump.off_value)
                # Always: the armed flag may still say armed just after a disarm (a
                # campaign's next cruise started within a second of the last one's end,
                # and the rover sat disarmed in MISSION mode for good).
                await self._arm()
                await self.mission.start_mission()
                deadline = time.monotonic() + self.confirm_timeout_s
                while time.monotonic() < deadline:
                    if self.recording is not None and self.recording.started:
                        break
                    await asyncio.sleep(0.05)
                else:
                    words = self._texts_since(began) or f"it stayed in {self._get('mode')}"
                    raise Conflict(f"the rover did not start the mission: {words}")
            except (ActionError, MissionRawError) as exc:
                self.recording = None
                words = self._texts_since(began)
                raise Conflict(
                    f"the rover refused to start: {exc.result.name}"
                    + (f" ({words})" if words else "")
                ) from None
            except Conflict:
                self.recording = None
                raise
            self._set(recording=True)

    async def _arm(self) -> None:
        """Arm, asking again every second for ``arm_wait_s`` while the vehicle denies it
        (a start, and the next part after a rover was disarmed in a stop).

        PX4 denies arming while one of its health checks fails, and on a busy machine a
        check can fail for a moment: a full test run's PX4 campaign ended "the rover
        refused to start: COMMAND_DENIED (Arming denied: Resolve system health failures
        first)" while the other test worker kept both cores busy (1 run in 8). A lasting
        denial (a safety switch, a kill switch) still ends the start, in the vehicle's
        own words.
        """
        from mavsdk.plugins.action import ActionError, ActionResult

        deadline = time.monotonic() + self.arm_wait_s
        while True:
            asked = time.monotonic()
            try:
                await self.action.arm()
                return
            except ActionError as exc:
                if exc.result != ActionResult.COMMAND_DENIED or time.monotonic() >= deadline:
                    raise
            await asyncio.sleep(1.0)
            log.info("arming denied (%s): asking again", self._texts_since(asked) or "no words")

    async def stop_mission(self, mission_id: int) -> str:
        """Hold the rover, switch the pump off, close the recording as stopped, disarm."""
        from mavsdk.plugins.mission_raw import MissionRawError

        assert self._lock is not None
        async with self._lock:
            await self._vehicle()
            if self._hold_task is not None:
                self._hold_task.cancel()
            how = "hold"
            if not await self._hold_vehicle():
                try:
                    await self.mission.clear_mission()
                except MissionRawError as exc:
                    raise Conflict(f"the rover refused to stop: {exc.result.name}") from None
                how = "clear"
            with contextlib.suppress(Exception):
                await self._set_pump(self.pump.off_value)
            if self.recording is not None and self.recording.mission_id == mission_id:
                await self._finish("stopped", None, disarm=False)
            with contextlib.suppress(Exception):
                await self.action.disarm()
            return how

    # -- stops and the end ----------------------------------------------------------
    async def _hold_vehicle(self) -> bool:
        """HOLD mode; True once the vehicle reports it (an answer can be lost or denied
        while the vehicle holds anyway)."""
        from mavsdk.plugins.mission_raw import MissionRawError

        with contextlib.suppress(MissionRawError):
            await self.mission.pause_mission()
        deadline = time.monotonic() + 1.5
        while self._get("mode") != "HOLD":
            if time.monotonic() > deadline:
                return False
            await asyncio.sleep(0.05)
        return True

    async def _finish(self, status: str, reason: str | None, *, disarm: bool = True) -> None:
        """Close the recording: pump off and disarm, store the cruise, then say so.

        The state shows the mission ended only once its cruise is stored, so a page that
        sees it can load the cruise at once."""
        rec = self.recording
        if rec is None or self._finishing:
            return
        self._finishing = True
        try:
            if status != "interrupted":
                with contextlib.suppress(Exception):
                    await self._set_pump(self.pump.off_value)
                if disarm:
                    with contextlib.suppress(Exception):
                        await self.action.disarm()
            await self._flush()
            self.recording = None
            try:
                await self._loop.run_in_executor(
                    None, self.hooks.finish, rec.mission_id, status, reason
                )
            except Exception:
                log.exception("could not store the cruise of mission %s", rec.mission_id)
            self.active = None
            self._set(
                recording=False,
                holding=None,
                hold_left_s=None,
                part=None,
                parts=None,
                mission_id=None,
            )
        finally:
            self._finishing = False

    async def _reconcile(self, mission: ActiveMission) -> None:
        """After a restart: take up the mission the database says is on the vehicle."""
        from mavsdk.plugins.mission_raw import MissionRawError

        deadline = time.monotonic() + self.lost_timeout_s
        # Both the mission state and whether the vehicle is armed must be known: the
        # first telemetry after a restart arrives in any order.
        while (not self._current or self._get("armed") is None) and time.monotonic() < deadline:
            await asyncio.sleep(0.2)
        part = None
        try:
            back = await self.mission.download_mission()
            got = [
                MissionItemSpec(**{k: getattr(b, k) for k in MissionItemSpec.__dataclass_fields__})
                for b in back
            ]
            part = next(
                (k for k, items in enumerate(mission.parts) if _same_part(items, got)), None
            )
        except MissionRawError:
            pass
        state = self._current.get("state", 0)
        if part is None:
            log.warning("mission %s is no longer on the rover", mission.id)
            if mission.running:
                self.recording = Recording(mission.id)
                await self._finish("interrupted", "the rover holds another mission after a restart")
            return
        self.active = mission
        self._set(mission_id=mission.id)
        if not mission.running:
            return
        rec = self.recording = Recording(
            mission.id, part=part, started=True, total=len(mission.parts[part])
        )
        self._escape_from_here(rec)
        self._on_vehicle = mission.parts[part]
        self._set(recording=True, part=part + 1, parts=len(mission.parts))
        if state == 5:  # the part ended while no one was watching: carry on from its stop
            rec.advancing = True
            self._hold_task = self._loop.create_task(self._advance(rec, mission))
        elif state in (3, 4) and self._get("armed"):
            log.info("resumed recording mission %s (part %d) after a restart", mission.id, part + 1)
        else:
            await self._finish("interrupted", "the rover was not driving it after a restart")


def _same_part(planned: list[MissionItemSpec], got: list[MissionItemSpec]) -> bool:
    """Whether the vehicle holds this part (its first waypoint may have been moved to
    set off from where the rover stood, see `MissionPilot._from_here`)."""
    if len(planned) != len(got):
        return False
    k = next((i for i, it in enumerate(planned) if it.command == NAV_WAYPOINT), None)
    if k is not None:
        got = [*got[:k], replace(got[k], x=planned[k].x, y=planned[k].y), *got[k + 1 :]]
    return first_difference(planned, got) is None
