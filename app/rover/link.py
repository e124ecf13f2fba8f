"""The MAVLink link to the rover: I/O only, in a thread and event loop of its own.

Nothing the web server does can delay it: HTTP handlers hand their requests over with
`RoverLink.call` and await the answer. The link subscribes to what FieldAnt reads, by
name (a PX4 link carries about 380 messages a second), asks PX4 to slow the streams
nobody reads, keeps what it learns in one `RoverState`, and tells its observer (the
mission control, `app.rover.control`) of positions, mission progress, sensor readings
and a tick every half second. Its commands (arm, HOLD, the pump, transfers read back and
checked, ...) carry no mission logic: what a mission does with them is the pilot's
(`app.rover.pilot`).

Every blocking MAVSDK call runs in the loop's own executor, which counts the calls in
flight: `quiet` waits until none is, so that a Stop's disarm is the last word the vehicle
hears (a cancelled task's MAVSDK call still runs to its end in its thread).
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
from typing import Any, Protocol, TypeVar

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.action import ActionError, ActionResult
from mavsdk.plugins.mavlink_direct import MavlinkDirectError
from mavsdk.plugins.mission_raw import MissionRawError
from tenacity import (
    AsyncRetrying,
    retry_if_exception,
    stop_after_delay,
    wait_fixed,
)

from app.errors import RoverUnavailable
from app.rover.protocol import MissionItemSpec
from app.rover.protocol import to_autopilot as _to_autopilot
from app.rover.state import MISSION_STATES, RoverState, real_position
from app.rover.transfer import MissionTransfers, UploadReport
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
# Streams PX4 sends on its API link that FieldAnt does not read: (message id, Hz).
SLOWER_STREAMS = ((30, 2), (31, 1), (32, 1), (83, 1), (85, 1), (105, 1), (331, 1), (132, 1))
MESSAGES = (
    "MISSION_ACK",
    "MISSION_REQUEST_INT",
    "MISSION_CURRENT",
    "SERVO_OUTPUT_RAW",
    "NAMED_VALUE_FLOAT",
    "SYSTEM_TIME",
)
# PX4's custom main modes (DO_SET_MODE param2); MANUAL drives backwards on the sticks.
PX4_MANUAL = 1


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


class LinkObserver(Protocol):
    """What the link tells as it happens (in the link's loop; must not block)."""

    def on_position(self, lat: float, lon: float) -> None: ...
    def on_current(self, seq: int, total: int, state: int) -> None: ...
    def on_reading(self, value: float, lat: float, lon: float) -> None: ...
    def on_tick(self) -> None: ...


class _CountingExecutor(concurrent.futures.ThreadPoolExecutor):
    """The loop's executor for MAVSDK's blocking calls, counting those in flight."""

    def __init__(self, workers: int) -> None:
        super().__init__(workers, thread_name_prefix="fieldant-rover-io")
        self._busy = 0
        self._guard = threading.Lock()

    @property
    def busy(self) -> int:
        with self._guard:
            return self._busy

    def submit(
        self, fn: Callable[..., T], /, *args: Any, **kwargs: Any
    ) -> concurrent.futures.Future[T]:
        with self._guard:
            self._busy += 1

        def counted() -> T:
            try:
                return fn(*args, **kwargs)
            finally:
                with self._guard:
                    self._busy -= 1

        return super().submit(counted)


def _denied(exc: BaseException) -> bool:
    return isinstance(exc, ActionError) and exc.result == ActionResult.COMMAND_DENIED


class RoverLink:
    """The link to one vehicle at ``url``; see the module docstring."""

    def __init__(
        self,
        url: str,
        *,
        connect_timeout_s: float = 5.0,
        arm_wait_s: float = 10.0,
        pump: PumpWiring | None = None,
    ) -> None:
        self.url = url
        self.connect_timeout_s = connect_timeout_s
        #: how long an arming asks again while the vehicle denies it (`arm`)
        self.arm_wait_s = arm_wait_s
        self.pump = pump or PumpWiring()
        self.vehicle = Vehicle()
        self.observer: LinkObserver | None = None
        self.version = 0
        #: when the vehicle last stopped answering (monotonic s), None while it answers
        self.lost_at: float | None = None
        self._state = RoverState(url=url)
        self._state_lock = threading.Lock()
        self._loop = asyncio.new_event_loop()
        self._executor = _CountingExecutor(8)
        self._thread = threading.Thread(target=self._run, name="fieldant-rover", daemon=True)
        self._ready = threading.Event()
        self._tasks: list[asyncio.Task[None]] = []
        self._commands: set[asyncio.Task[Any]] = set()  # fire-and-forget commands in flight
        self._mavsdk: Any = None
        self._system: Any = None
        self._found: asyncio.Event | None = None
        self.transfers: MissionTransfers | None = None
        self._texts: list[tuple[float, str]] = []
        self.current: dict[str, int] = {}  # the vehicle's last MISSION_CURRENT
        self.altitude = 0.0  # metres above sea level, for commands that need one
        self.velocity = (0.0, 0.0)  # north, east m/s
        self._clock: tuple[float, float] | None = None  # first (our s, vehicle s)
        self._clock_last: tuple[float, float] | None = None
        self._manual: ManualControlAsync | None = None

    # -- thread and loop ------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()
        self._ready.wait(10)

    def stop(self) -> None:
        """Close the link; a mission on the vehicle keeps running (see the control)."""
        if not self._thread.is_alive():
            return
        fut = asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop)
        with contextlib.suppress(Exception):
            fut.result(timeout=15)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=15)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.set_default_executor(self._executor)
        self._loop.run_until_complete(self._boot())
        self._ready.set()
        self._loop.run_forever()
        self._loop.close()

    @property
    def loop(self) -> asyncio.AbstractEventLoop:
        return self._loop

    async def call(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run ``coro`` in the link's loop and await its result from any other loop."""
        return await asyncio.wrap_future(asyncio.run_coroutine_threadsafe(coro, self._loop))

    def spawn(self, coro: Coroutine[Any, Any, None]) -> asyncio.Task[None]:
        """A task in the link's loop that lives as long as the link."""
        task = self._loop.create_task(coro)
        self._tasks.append(task)
        return task

    # -- state ----------------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        with self._state_lock:
            return self._state.as_dict()

    def set(self, **values: Any) -> None:
        with self._state_lock:
            if any(getattr(self._state, k) != v for k, v in values.items()):
                for k, v in values.items():
                    setattr(self._state, k, v)
                self.version += 1

    def get(self, name: str) -> Any:
        with self._state_lock:
            return getattr(self._state, name)

    async def changed(self, seen: int, timeout: float) -> int:
        """Wait (from any loop) until the state's version differs from ``seen``."""
        deadline = time.monotonic() + timeout
        while self.version == seen and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        return self.version

    @property
    def position(self) -> tuple[float, float] | None:
        lat, lon = self.get("lat"), self.get("lon")
        return None if lat is None or lon is None else (lat, lon)

    @property
    def lost_for(self) -> float:
        """Seconds since the vehicle last answered (0 while it answers)."""
        return 0.0 if self.lost_at is None else time.monotonic() - self.lost_at

    @property
    def found(self) -> bool:
        return self._system is not None

    def clock_rate(self) -> float:
        """Vehicle seconds per second of ours, from its SYSTEM_TIME (1 until known): a
        simulator on a fast clock runs its stops as fast as its driving."""
        if self._clock is None or self._clock_last is None:
            return 1.0
        ours = self._clock_last[0] - self._clock[0]
        if ours < 2.0:
            return 1.0
        return min(max((self._clock_last[1] - self._clock[1]) / ours, 0.1), 100.0)

    def texts_since(self, began: float) -> str:
        """What the vehicle said (STATUSTEXT) since ``began`` (monotonic s), once each."""
        return "; ".join(dict.fromkeys(text for t, text in self._texts if t >= began))

    # -- lifecycle (in the link's loop) ---------------------------------------------
    async def _boot(self) -> None:
        self._found = asyncio.Event()
        self._mavsdk = Mavsdk(
            Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        )
        try:
            await self._mavsdk.add_any_connection(self.url)
        except Exception as exc:  # a bad URL or a port in use: report it, keep serving
            self.set(error=f"cannot open {self.url}: {exc}")
            log.error("rover link: cannot open %s: %s", self.url, exc)
            return
        self.spawn(self._discover())
        self.spawn(self._ticker())

    async def _shutdown(self) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        self._tasks.clear()
        await self.quiet(5.0)
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None

    async def _discover(self) -> None:
        while self._system is None:
            system = await self._mavsdk.first_autopilot(timeout_s=1.0)
            if system is not None:
                self._attach(system)

    def _attach(self, system: Any) -> None:
        self._system = system
        self.mission = MissionRawAsync(system)
        self.transfers = MissionTransfers(
            self.mission, lambda: self.current, self.texts_since, self.url
        )
        self.action = ActionAsync(system)
        self.telemetry = TelemetryAsync(system)
        self.direct = MavlinkDirectAsync(system)
        self.params = ParamAsync(system)
        assert self._found is not None
        self._found.set()
        self.set(connected=True)
        for watcher in (
            self._watch_connection,
            self._watch_position,
            self._watch_velocity,
            self._watch_heading,
            self._watch_armed,
            self._watch_mode,
            self._watch_battery,
            self._watch_home,
            self._watch_text,
            self._tune_streams,
            self._read_vehicle,
        ):
            self.spawn(watcher())
        for name in MESSAGES:
            self.spawn(self._watch_message(name))

    async def _ticker(self) -> None:
        while True:
            await asyncio.sleep(0.5)
            if self.lost_at is not None:
                self.set(lost_for_s=round(self.lost_for, 1))
            if self.observer is not None:
                self.observer.on_tick()

    # -- telemetry ------------------------------------------------------------------
    async def _watch_connection(self) -> None:
        async for connected in self._system.is_connected_state():
            if connected:
                if self.lost_at is not None:
                    log.warning("rover link: vehicle found again after %.1f s", self.lost_for)
                self.lost_at = None
                self.set(connected=True, lost_for_s=None)
            else:  # what we knew of the vehicle is stale now
                if self.lost_at is None and self.get("connected"):
                    log.warning("rover link: vehicle lost (no heartbeat)")
                self.lost_at = self.lost_at or time.monotonic()
                self.set(connected=False, lat=None, lon=None, home=None, heading=None, speed=None)

    async def _watch_position(self) -> None:
        with contextlib.suppress(Exception):
            await self.telemetry.set_rate_position(10.0)
        async for pos in self.telemetry.subscribe_position():
            lat, lon = pos.latitude_deg, pos.longitude_deg
            if not real_position(lat, lon):
                continue
            self.set(lat=lat, lon=lon)
            if math.isfinite(pos.absolute_altitude_m):
                self.altitude = pos.absolute_altitude_m
            if self.observer is not None:
                self.observer.on_position(lat, lon)

    async def _watch_velocity(self) -> None:
        async for v in self.telemetry.subscribe_velocity_ned():
            if math.isfinite(v.north_m_s) and math.isfinite(v.east_m_s):
                self.velocity = (v.north_m_s, v.east_m_s)
                self.set(speed=round(math.hypot(v.north_m_s, v.east_m_s), 2))

    def forward_speed(self) -> float:
        """Ground speed along the heading, m/s (negative: backwards)."""
        heading = self.get("heading")
        if heading is None:
            return 0.0
        h = math.radians(heading)
        return self.velocity[0] * math.cos(h) + self.velocity[1] * math.sin(h)

    async def _watch_heading(self) -> None:
        async for heading in self.telemetry.subscribe_heading():
            if math.isfinite(heading.heading_deg):
                self.set(heading=round(heading.heading_deg, 1))

    async def _watch_armed(self) -> None:
        async for armed in self.telemetry.subscribe_armed():
            self.set(armed=armed)

    async def _watch_mode(self) -> None:
        async for mode in self.telemetry.subscribe_flight_mode():
            self.set(mode=mode.name)

    async def _watch_battery(self) -> None:
        async for battery in self.telemetry.subscribe_battery():
            pct = battery.remaining_percent  # MAVSDK 4: percent, 0..100
            self.set(battery=None if math.isnan(pct) else round(min(max(pct, 0.0), 100.0) / 100, 3))

    async def _watch_home(self) -> None:
        async for home in self.telemetry.subscribe_home():
            if real_position(home.latitude_deg, home.longitude_deg):
                self.set(home=[home.latitude_deg, home.longitude_deg])

    async def _watch_text(self) -> None:
        async for text in self.telemetry.subscribe_status_text():
            words = text.text.strip()
            self._texts = [*self._texts[-30:], (time.monotonic(), words)]
            self.set(status_text=words)
            log.info("rover says: %s", words)

    async def _watch_message(self, name: str) -> None:
        async for msg in self.direct.subscribe_message(name):
            f = json.loads(msg.fields_json)
            if name == "MISSION_REQUEST_INT" and self.transfers is not None:
                self.transfers.last_requested = int(f["seq"])
            elif name == "MISSION_ACK" and self.transfers is not None:
                self.transfers.last_ack = int(f["type"])
            elif name == "MISSION_CURRENT":
                self._on_current(f)
            elif name == "SERVO_OUTPUT_RAW":
                pwm = f.get(f"servo{self.pump.servo}_raw")
                if pwm is not None:
                    self.set(pump=round(self.pump.flow(int(pwm)), 3))
            elif name == "SYSTEM_TIME":
                stamp = (time.monotonic(), float(f.get("time_boot_ms", 0)) / 1000)
                restarted = self._clock_last is not None and stamp[1] < self._clock_last[1]
                self._clock = stamp if self._clock is None or restarted else self._clock
                self._clock_last = stamp
            elif name == "NAMED_VALUE_FLOAT" and msg.component_id != 1:
                # The sensor is its own component; PX4 echoes what it forwards as itself.
                if str(f.get("name", "")).strip("\x00") == "drought":
                    self._on_reading(float(f["value"]))

    def _on_current(self, f: dict[str, Any]) -> None:
        seq, total, state = int(f["seq"]), int(f.get("total", 0)), int(f.get("mission_state", 0))
        self.current = {"seq": seq, "total": total, "state": state}
        self.set(
            mission_current=seq,
            mission_total=total,
            mission_state=MISSION_STATES.get(state, "unknown"),
            vehicle_mission=int(f.get("mission_id", 0)) or None,
        )
        if self.observer is not None:
            self.observer.on_current(seq, total, state)

    def _on_reading(self, value: float) -> None:
        if not math.isfinite(value):
            return
        self.set(drought=round(value, 4))
        where = self.position
        if self.observer is not None and where is not None:
            self.observer.on_reading(value, *where)

    async def _tune_streams(self) -> None:
        """Ask the autopilot to slow streams nobody here reads (best effort)."""
        for message_id, hz in SLOWER_STREAMS:
            with contextlib.suppress(Exception):
                await self.command(511, float(message_id), 1e6 / hz)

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

    # -- the vehicle ----------------------------------------------------------------
    async def require_vehicle(self) -> None:
        """Return once the vehicle is there; RoverUnavailable if it is not."""
        assert self._found is not None
        try:
            await asyncio.wait_for(self._found.wait(), self.connect_timeout_s)
        except TimeoutError:
            error = self.get("error")
            raise RoverUnavailable(
                error or f"no rover answered on {self.url} within {self.connect_timeout_s:g} s"
            ) from None
        if not self.get("connected"):
            raise RoverUnavailable(f"the rover on {self.url} stopped answering (link lost)")

    async def require_home(self) -> tuple[float, float]:
        deadline = time.monotonic() + self.connect_timeout_s
        while self.get("home") is None or self.get("lat") is None:
            if time.monotonic() > deadline:
                raise RoverUnavailable(
                    f"the rover on {self.url} reports no home position (no GPS fix yet)"
                )
            await asyncio.sleep(0.05)
        home = self.get("home")
        return float(home[0]), float(home[1])

    async def quiet(self, timeout: float) -> bool:
        """Wait until no MAVSDK call is in flight (True), or ``timeout`` s (False)."""
        deadline = time.monotonic() + timeout
        while self._executor.busy or self._commands:
            if time.monotonic() > deadline:
                return False
            await asyncio.sleep(0.02)
        return True

    # -- commands -------------------------------------------------------------------
    async def command(self, command: int, *params: float) -> int:
        """COMMAND_LONG to the autopilot; returns its MAV_RESULT (NaN params as null)."""
        sysid = await self._system.get_system_id()
        values = list(params) + [0.0] * (7 - len(params))
        params_json = {f"param{k + 1}": None if math.isnan(v) else v for k, v in enumerate(values)}
        ack = await self.direct.send_command(
            _to_autopilot("COMMAND_LONG", sysid, command=command, confirmation=0, **params_json)
        )
        return int(json.loads(ack.fields_json or "{}").get("result", -1))

    def send(self, coro: Coroutine[Any, Any, None]) -> asyncio.Task[None]:
        """Run a one-off command beside the watchers; transfers wait for it (MAVSDK's
        mission protocol takes one exchange at a time: a farm run's recovery hung after
        a MISSION_SET_CURRENT). The loop keeps only weak references to tasks: the set
        holds each until it is done."""
        task = self._loop.create_task(coro)
        self._commands.add(task)
        task.add_done_callback(self._commands.discard)
        return task

    async def set_pump(self, value: float) -> None:
        nan = math.nan
        result = await self.command(
            187, value, nan, nan, nan, nan, nan, float(self.pump.actuator_index)
        )
        if result != 0:
            log.warning("pump command %.2f answered %s", value, result)

    async def pump_off(self) -> None:
        """The pump off, whatever else fails (a stuck rover must not flood where it stands)."""
        try:
            await self.set_pump(self.pump.off_value)
        except Exception as exc:
            log.warning("could not switch the pump off: %s", exc)

    async def arm(self) -> None:
        """Arm, asking again every second for ``arm_wait_s`` while the vehicle denies it.

        PX4 denies arming while one of its health checks fails, and on a busy machine a
        check can fail for a moment: a full test run's PX4 campaign ended "the rover
        refused to start: COMMAND_DENIED (Arming denied: Resolve system health failures
        first)" while the other test worker kept both cores busy (1 run in 8). A lasting
        denial (a safety switch, a kill switch) still ends the arming, in the vehicle's
        own words; any other refusal ends it at once.
        """
        async for attempt in AsyncRetrying(
            retry=retry_if_exception(_denied),
            wait=wait_fixed(1.0),
            stop=stop_after_delay(self.arm_wait_s),
            reraise=True,
            before_sleep=lambda s: log.info(
                "arming denied (%s): asking again",
                self.texts_since(time.monotonic() - 1.5) or "no words",
            ),
        ):
            with attempt:
                await self.action.arm()

    async def disarm(self) -> bool:
        """Disarm; True once telemetry says disarmed (asked again up to three times)."""
        for _ in range(3):
            with contextlib.suppress(ActionError):
                await self.action.disarm()
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                if self.get("armed") is False:
                    return True
                await asyncio.sleep(0.05)
        log.warning("the rover still reports armed after three disarms")
        return False

    async def hold(self) -> bool:
        """HOLD mode; True once the vehicle reports it (an answer can be lost or denied
        while the vehicle holds anyway)."""
        with contextlib.suppress(MissionRawError):
            await self.mission.pause_mission()
        deadline = time.monotonic() + 1.5
        while self.get("mode") != "HOLD":
            if time.monotonic() > deadline:
                return False
            await asyncio.sleep(0.05)
        return True

    async def start_mission(self) -> None:
        await self.mission.start_mission()

    async def clear_mission(self) -> None:
        await self.mission.clear_mission()

    async def hold_at(self, lat: float, lon: float) -> None:
        """Move PX4's hold point to ``lat, lon`` (DO_REPOSITION)."""
        try:
            await self.action.goto_location(lat, lon, self.altitude, math.nan)
        except ActionError as exc:
            log.warning("could not move the hold point: %s", exc)

    async def set_current(self, seq: int) -> None:
        """Send one MISSION_SET_CURRENT for ``seq``, and nothing after it.

        Not MAVSDK's ``set_current_mission_item``: it sends MISSION_SET_CURRENT again for
        every MISSION_CURRENT that names another item, and PX4 answers only in its 1 Hz
        MISSION_CURRENT stream (0.5 s in SITL), so a rover that reached ``seq`` meanwhile
        was sent back to it, and then through the rest of its part inside a 3 m
        acceptance radius. DO_SET_MISSION_CURRENT, which has an ACK, is UNSUPPORTED on
        this PX4 (docs/rover.md)."""
        sysid = await self._system.get_system_id()
        try:
            await self.direct.send_message(_to_autopilot("MISSION_SET_CURRENT", sysid, seq=seq))
        except MavlinkDirectError as exc:
            log.warning("could not move the rover on to item %d: %s", seq, exc)

    async def manual_mode(self) -> bool:
        """PX4's MANUAL mode (the sticks drive it, backwards too); True once reported."""
        if self._manual is None:
            self._manual = ManualControlAsync(self._system)
        await self.sticks(0.0, 0.0)  # PX4 takes MANUAL only with a stick signal
        await self.command(176, 1.0, float(PX4_MANUAL))
        deadline = time.monotonic() + 1.5
        while self.get("mode") != "MANUAL":
            if time.monotonic() > deadline:
                return False
            await self.sticks(0.0, 0.0)
            await asyncio.sleep(0.05)
        return True

    async def sticks(self, throttle: float, steering: float) -> None:
        """One MANUAL_CONTROL: ``throttle`` -1 (full backwards) .. 1, ``steering`` -1 .. 1
        (PX4 reads z 0..1000 as throttle -1..1, y as steering)."""
        if self._manual is None:
            self._manual = ManualControlAsync(self._system)
        await self._manual.set_manual_control_input(0.0, steering, (throttle + 1) / 2, 0.0)

    # -- transfers (app.rover.transfer) ---------------------------------------------
    async def cancel_transfer(self) -> bool:
        """Cancel an upload under way (`MissionTransfers.cancel`)."""
        return self.transfers is not None and await self.transfers.cancel()

    async def download(self) -> list[MissionItemSpec]:
        assert self.transfers is not None
        return await self.transfers.download()

    async def transfer(self, items: list[MissionItemSpec]) -> UploadReport:
        """Upload ``items``, read them back, compare them item by item and wait for the
        vehicle to accept them, one transfer at a time (`MissionTransfers.transfer`),
        after any one-off command in flight (see `send`)."""
        assert self.transfers is not None
        return await self.transfers.transfer(items, after=set(self._commands))
