"""The MAVLink side of ``fieldant sim-rover``: MAVSDK's server plugins plus our own.

An AUTOPILOT `Mavsdk` whose telemetry_server publishes position, heading, home, battery,
GPS and status text, and whose action_server arms and switches modes (PX4's modes:
MISSION, HOLD). MAVSDK's mission_raw_server accepts every upload and cannot refuse an
item, so the vehicle side of the mission protocol (upload, download, clear, MISSION_CURRENT
with its mission state) is ours, spoken through mavlink_direct_server with PX4's checks.
Creating and destroying a mission_raw_server first leaves the MISSION_INT capability
advertised without its handlers.

As on PX4 (see docs/rover.md for what was measured): the pump is an actuator whose value
shows in SERVO_OUTPUT_RAW (``1500 + 500 * value`` µs armed, 900 disarmed) and can be set
by DO_SET_ACTUATOR in the mission or as a command; the drought sensor is a separate
component (id 158, a peripheral, with a MAVLink connection of its own) that sends
NAMED_VALUE_FLOAT ``drought``; a mission that
ends leaves the rover armed in HOLD ("Mission finished, loitering"); starting without a
valid mission is answered "Switching to Mission is currently not available". All MAVSDK
callbacks only enqueue; one thread does the work.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any

from pyproj import Transformer

from app.rover import protocol as p
from app.rover.sim.executor import Executor
from app.rover.sim.sensor import SENSOR_COMPONENT, Truth, default_truth
from planner.vehicle import State, Vehicle

log = logging.getLogger("fieldant.sim")

SUBSTEP_S = 0.02
DO_COMMANDS = frozenset(
    {p.DO_CHANGE_SPEED, p.DO_SET_ACTUATOR, p.NAV_DELAY, p.DO_JUMP, p.DO_SET_HOME, p.CONDITION_DELAY}
)
SUPPORTED = frozenset({p.NAV_WAYPOINT, p.NAV_RTL, p.NAV_TAKEOFF, p.NAV_LAND}) | DO_COMMANDS
REFUSED = frozenset({p.DO_SET_SERVO, p.DO_SET_RELAY})


@dataclass(frozen=True)
class Faults:
    """Ways to make the simulator a faulty vehicle, for tests."""

    refuse_seq: int | None = None
    corrupt_seq: int | None = None
    capacity: int = 2000
    glitch_every: int = 0
    runaway_after: int = 0
    hold_creep: float = 0.0
    miss_after: int = 0
    hold_coast: float = 0.0
    miss_stop: bool = False
    stall_after: int = 0
    #: arm requests refused at every arming (the first, and each after a disarm), as
    #: PX4 refuses them while a health check fails
    deny_arming: int = 0
    #: seconds before each item of an upload is asked for (a slow radio link)
    slow_upload: float = 0.0


ARMING_DENIED = "Arming denied: Resolve system health failures first"  # PX4's words


class SimRover:
    def __init__(
        self,
        url: str,
        home: tuple[float, float],
        *,
        speedup: float = 1.0,
        faults: Faults | None = None,
        truth: Truth = default_truth,
        sensor: bool = True,
        heading_deg: float = 0.0,
        record: str | None = None,
    ) -> None:
        """``record``: a file the vehicle's truth is appended to as JSON lines at every
        tick (its clock, position, speed, pump, armed, mode, missions stored, arm requests
        denied): what a
        flow meter and a surveyor beside the rover would note, for tests."""
        self.url, self.home, self.speedup = url, home, speedup
        self.faults = faults or Faults()
        self.truth, self.sensor = truth, sensor
        self.inbox: queue.Queue[tuple[str, Any]] = queue.Queue()
        self.stop_event = threading.Event()
        proj = f"+proj=aeqd +lat_0={home[0]!r} +lon_0={home[1]!r} +ellps=WGS84 +units=m"
        self._to_geo = Transformer.from_crs(proj, "EPSG:4326", always_xy=True)
        self._to_local = Transformer.from_crs("EPSG:4326", proj, always_xy=True)
        self.ex = Executor(
            Vehicle(),
            self._local,
            State(0.0, 0.0, math.radians(heading_deg)),
            runaway_after=self.faults.runaway_after,
            miss_after=self.faults.miss_after,
            hold_coast=self.faults.hold_coast,
            hold_creep=self.faults.hold_creep,
            miss_stop=self.faults.miss_stop,
            stall_after=self.faults.stall_after,
        )
        self.armed = False
        self.battery = 100.0
        self.clock_s = 0.0  # the simulator's own clock (its SYSTEM_TIME), `speedup` x ours
        self.mode = "HOLD"
        self.uploads = 0  # missions stored (a test's witness that nothing more reached it)
        self.denials = 0  # arm requests refused (`Faults.deny_arming`)
        self._later: list[tuple[float, tuple[int, int], int]] = []  # slow item requests
        self._record = open(record, "a", buffering=1) if record else None  # noqa: SIM115
        self._upload: list[dict[str, Any]] | None = None
        self._upload_count = 0
        self._published = 0
        self._denials_left = self.faults.deny_arming

    def _local(self, lat: float, lon: float) -> tuple[float, float]:
        east, north = self._to_local.transform(lon, lat)
        return float(north), float(east)

    # -- MAVSDK wiring --------------------------------------------------------------
    def _connect(self) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.action_server.action_server import ActionServer
        from mavsdk.plugins.mavlink_direct_server.mavlink_direct_server import (
            MavlinkDirectServer,
        )
        from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer
        from mavsdk.plugins.telemetry_server.telemetry_server import TelemetryServer

        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        result = self.mavsdk.add_any_connection(self.url)
        if int(result) != 0:
            raise SystemExit(f"fieldant sim-rover: cannot use {self.url}: {result!r}")
        component = self.mavsdk.server_component()
        MissionRawServer(component).destroy()  # advertises MISSION_INT, see the docstring
        self.telemetry = TelemetryServer(component)
        self.action = ActionServer(component)
        self.direct = MavlinkDirectServer(component)
        self._set_armable()
        self.action.set_disarmable(True, True)
        self._allow_modes()
        self._set_mode_hold()
        self.action.subscribe_arm_disarm(
            lambda r, d, _u: self.inbox.put(("arm", (int(r) == 1, d.arm)))
        )
        # MAVSDK's action_server answers every mode command and denies HOLD (PX4 does not);
        # the request still reaches this callback, which holds the rover as PX4 would.
        self.action.subscribe_flight_mode_change(
            lambda r, m, _u: self.inbox.put(("mode", (int(r) == 1, m)))
        )
        self.direct.subscribe_message("", lambda m, _u: self.inbox.put(("mavlink", m)))
        for command in (p.DO_SET_ACTUATOR, p.DO_SET_MISSION_CURRENT, p.DO_REPOSITION, 511):
            self.direct.subscribe_command(command, lambda m, _u: self.inbox.put(("command", m)))
        if self.sensor:  # the drought sensor: a companion computer on the rover
            self.sensor_mavsdk = Mavsdk(Configuration.create_manual(1, SENSOR_COMPONENT, True))
            self.sensor_mavsdk.add_any_connection(self.url)
            self.sensor_out = MavlinkDirectServer(
                self.sensor_mavsdk.server_component_by_id(SENSOR_COMPONENT)
            )

    def _allow_modes(self) -> None:
        """Mission mode only with a valid mission. PX4 acknowledges the mode command and
        then refuses in a STATUSTEXT; MAVSDK's action_server can only deny the command, so
        the simulator denies it and says PX4's words (see _on_mode)."""
        from mavsdk.plugins.action_server.action_server import AllowableFlightModes

        self.action.set_allowable_flight_modes(
            AllowableFlightModes(
                can_auto_mode=self.ex.valid,
                can_guided_mode=True,
                can_stabilize_mode=True,
                can_auto_loiter_mode=True,
            )
        )

    def _send(self, message: str, target: tuple[int, int] | None = None, **fields: Any) -> None:
        self._send_from(self.direct, message, target, **fields)

    @staticmethod
    def _send_from(
        server: Any, message: str, target: tuple[int, int] | None = None, **fields: Any
    ) -> None:
        from mavsdk.plugins.mavlink_direct_server.mavlink_direct_server import MavlinkMessage

        sysid, compid = target or (0, 0)
        server.send_message(
            MavlinkMessage(
                message_name=message,
                system_id=0,
                component_id=0,
                target_system_id=sysid,
                target_component_id=compid,
                fields_json=json.dumps(fields),
            )
        )

    def _say(self, text: str, critical: bool = False) -> None:
        from mavsdk.plugins.telemetry_server.telemetry_server import StatusText, StatusTextType

        kind = StatusTextType.CRITICAL if critical else StatusTextType.INFO
        self.telemetry.publish_status_text(StatusText(type=kind, text=text))

    # -- mission protocol (vehicle side) --------------------------------------------
    def _on_mavlink(self, msg: Any) -> None:
        f = json.loads(msg.fields_json)
        name, src = msg.message_name, (msg.system_id, msg.component_id)
        if f.get("mission_type", 0) != 0 and name.startswith("MISSION_"):
            self._ack(src, 3)  # geofence and rally points: not supported here
            return
        if name == "MISSION_COUNT":
            self._upload, self._upload_count = [], int(f["count"])
            if self._upload_count == 0:
                self._clear()
                self._ack(src, 0)
            elif self._upload_count > self.faults.capacity:
                self._upload = None
                self._ack(src, 4)
            else:
                self._request(src, 0)
        elif name == "MISSION_ITEM_INT" and self._upload is not None:
            self._on_item(src, f)
        elif name == "MISSION_ACK" and self._upload is not None:
            # The ground station cancelled its upload: PX4 keeps the mission it held.
            log.info("upload cancelled by the ground station (%s)", f.get("type"))
            self._upload = None
        elif name == "MISSION_REQUEST_LIST":
            self._send(
                "MISSION_COUNT",
                src,
                target_system=src[0],
                target_component=src[1],
                count=len(self.ex.items),
                mission_type=0,
                opaque_id=0,
            )
        elif name == "MISSION_REQUEST_INT":
            seq = int(f["seq"])
            if 0 <= seq < len(self.ex.items):
                item = dict(self.ex.items[seq], current=int(seq == self.ex.current))
                self._send(
                    "MISSION_ITEM_INT", src, **item, target_system=src[0], target_component=src[1]
                )
        elif name == "MISSION_CLEAR_ALL":
            self._clear()
            self._ack(src, 0)
        elif name == "MANUAL_CONTROL":
            # PX4 reads z 0..1000 as throttle -1..1 and y as steering (MAVSDK's z 0..1).
            self.ex.sticks = (float(f["z"]) / 500.0 - 1.0, float(f["y"]) / 1000.0)
            self.ex.sticks_at = self.clock_s
        elif name == "MISSION_SET_CURRENT":
            # PX4 answers in its 1 Hz MISSION_CURRENT stream, not at once (SITL: 0.5 s).
            log.info("MISSION_SET_CURRENT %d (current item %d)", int(f["seq"]), self.ex.current)
            self.ex.set_current(int(f["seq"]))

    def _on_command(self, msg: Any) -> None:
        f = json.loads(msg.fields_json)
        command = int(f["command"])
        result = 0
        if command == p.DO_SET_ACTUATOR and f.get("param1") is not None:
            self.ex.pump = float(f["param1"])
        elif command == p.DO_SET_MISSION_CURRENT:
            result = 3  # UNSUPPORTED, as this PX4 answers: MISSION_SET_CURRENT moves it on
        elif command == p.DO_REPOSITION:  # as COMMAND_INT (MAVSDK) or COMMAND_LONG
            lat, lon = (f["x"] / 1e7, f["y"] / 1e7) if "x" in f else (f["param5"], f["param6"])
            self.ex.hold_point = self._local(float(lat), float(lon))
            log.info("hold point moved to %.7f, %.7f", lat, lon)
        self._send(
            "COMMAND_ACK",
            (msg.system_id, msg.component_id),
            command=command,
            result=result,
            progress=0,
            result_param2=0,
            target_system=msg.system_id,
            target_component=msg.component_id,
        )

    def _request(self, src: tuple[int, int], seq: int) -> None:
        if self.faults.slow_upload > 0:
            self._later.append((time.monotonic() + self.faults.slow_upload, src, seq))
            return
        self._ask(src, seq)

    def _ask(self, src: tuple[int, int], seq: int) -> None:
        if self._upload is None:
            return  # cancelled meanwhile
        self._send(
            "MISSION_REQUEST_INT",
            src,
            target_system=src[0],
            target_component=src[1],
            seq=seq,
            mission_type=0,
        )

    def _ack(self, src: tuple[int, int], result: int) -> None:
        self._send(
            "MISSION_ACK",
            src,
            target_system=src[0],
            target_component=src[1],
            type=result,
            mission_type=0,
            opaque_id=0,
        )

    def _check(self, item: dict[str, Any]) -> int:
        """PX4's verdict on one uploaded item: 0 accepted, else a MAV_MISSION_RESULT."""
        command, frame = int(item["command"]), int(item["frame"])
        if item["seq"] == self.faults.refuse_seq:
            return 14  # DENIED: a vehicle told to refuse this item
        if command in REFUSED or command not in SUPPORTED:
            return 3  # UNSUPPORTED (DO_SET_SERVO, DO_SET_RELAY, ...)
        if command in DO_COMMANDS:
            return 0 if frame == p.FRAME_MISSION else 3
        if frame not in p.GLOBAL_FRAMES:
            return 2  # UNSUPPORTED_FRAME
        if not -90e7 <= int(item["x"]) <= 90e7:
            return 10
        if not -180e7 <= int(item["y"]) <= 180e7:
            return 11
        return 0

    def _on_item(self, src: tuple[int, int], f: dict[str, Any]) -> None:
        assert self._upload is not None
        seq = int(f["seq"])
        if seq != len(self._upload):
            self._request(src, len(self._upload))
            return
        drop = ("message_id", "message_name", "target_system", "target_component")
        item = {k: v for k, v in f.items() if k not in drop}
        verdict = self._check(item)
        if verdict:
            log.info("refusing item %d (%s): %s", seq, item["command"], p.MISSION_RESULTS[verdict])
            self._upload = None
            self._ack(src, verdict)
            return
        if seq == self.faults.corrupt_seq:  # a faulty vehicle: stores something else, says nothing
            item = dict(item, param2=(item["param2"] or 0.0) + 1.0)
        self._upload.append(item)
        if len(self._upload) < self._upload_count:
            self._request(src, len(self._upload))
            return
        self.ex.load(self._upload)
        self.uploads += 1
        self._upload = None
        self._allow_modes()
        self._ack(src, 0)
        self._report_current()

    def _clear(self) -> None:
        self.ex.load([])
        self.ex.hold()
        self._allow_modes()
        self._set_mode_hold()

    def _set_mode_hold(self) -> None:
        from mavsdk.plugins.action_server.action_server import FlightMode

        self.mode = "HOLD"
        self.action.set_flight_mode_internal(FlightMode.HOLD)

    def _mission_state(self) -> int:
        ex = self.ex
        if not ex.valid:
            return 1  # no (valid) mission
        if ex.finished:
            return 5
        if ex.running:
            return 3
        return 4 if ex.current > 0 else 2

    def _report_current(self) -> None:
        total = len(self.ex.items)
        self._send(
            "MISSION_CURRENT",
            seq=min(self.ex.current, max(total - 1, 0)),
            total=total,
            mission_state=self._mission_state(),
            mission_mode=1 if self.ex.running else 2,
            mission_id=int(p.checksum([_spec(i) for i in self.ex.items]), 16)
            if self.ex.items
            else 0,
            fence_id=0,
            rally_points_id=0,
        )

    def _on_mode(self, accepted: bool, mode: Any) -> None:
        from mavsdk.plugins.action_server.action_server import FlightMode

        if mode == FlightMode.MISSION:
            if not accepted or not self.ex.start():
                self._say("Switching to Mission is currently not available", critical=True)
                return
            self._say("Executing Mission")
            self.mode = "MISSION"
            self.action.set_flight_mode_internal(FlightMode.MISSION)
        elif mode == FlightMode.HOLD:
            self.ex.hold()
            self._set_mode_hold()
        elif mode == FlightMode.MANUAL:
            self.ex.manual()
            self.mode = "MANUAL"
            self.action.set_flight_mode_internal(FlightMode.MANUAL)
        self._report_current()

    def _on_events(self, events: list[tuple[str, int]]) -> None:
        for kind, seq in events:
            if kind == "reached":
                self._send("MISSION_ITEM_REACHED", seq=seq)
            elif kind == "finished":
                self._say("Mission finished, loitering")
                self._set_mode_hold()
            self._report_current()

    # -- telemetry ------------------------------------------------------------------
    def _publish(self, slow: bool) -> None:
        from mavsdk.plugins.telemetry_server.telemetry_server import (
            Battery,
            FixType,
            GpsInfo,
            Heading,
            LandedState,
            Position,
            RawGps,
            VelocityNed,
            VtolState,
        )

        s = self.ex.state
        lon, lat = self._to_geo.transform(s.east, s.north)
        self._published += 1
        glitch = self.faults.glitch_every and self._published % self.faults.glitch_every == 0
        here = Position(
            latitude_deg=math.nan if glitch else float(lat),
            longitude_deg=math.nan if glitch else float(lon),
            absolute_altitude_m=10.0,
            relative_altitude_m=0.0,
        )
        vel = VelocityNed(
            north_m_s=s.speed * math.cos(s.heading),
            east_m_s=s.speed * math.sin(s.heading),
            down_m_s=0.0,
        )
        heading = math.degrees(s.heading) % 360.0
        self.telemetry.publish_position(here, vel, Heading(heading_deg=heading))
        pump = self.ex.pump
        pwm = 1500 + 500 * pump if self.armed and pump is not None else 900
        if self.armed and pump is None:
            pwm = 1500
        self._send(
            "SERVO_OUTPUT_RAW",
            time_usec=int(time.monotonic() * 1e6) % 2**32,
            port=0,
            servo1_raw=1500,
            servo2_raw=1500,
            servo3_raw=int(pwm),
            servo4_raw=0,
            servo5_raw=0,
            servo6_raw=0,
            servo7_raw=0,
            servo8_raw=0,
        )
        if self.sensor and self._published % 5 == 0:
            self._send_from(
                self.sensor_out,
                "NAMED_VALUE_FLOAT",
                time_boot_ms=int(time.monotonic() * 1000) % 2**32,
                name="drought",
                value=float(self.truth(float(lat), float(lon))),
            )
        if slow:
            # Its own clock, as PX4 sends it (1 Hz): the ground station times stops by it.
            self._send(
                "SYSTEM_TIME",
                time_unix_usec=int(time.time() * 1e6),
                time_boot_ms=int(self.clock_s * 1000) % 2**32,
            )
            home = Position(
                latitude_deg=self.home[0],
                longitude_deg=self.home[1],
                absolute_altitude_m=10.0,
                relative_altitude_m=0.0,
            )
            self.telemetry.publish_home(home)
            # MAVSDK's server scales remaining_percent by 100 into SYS_STATUS: give a fraction.
            battery = Battery(
                voltage_v=12.0 + 4.8 * self.battery / 100, remaining_percent=self.battery / 100
            )
            self.telemetry.publish_sys_status(battery, True, True, True, True, True)
            self.telemetry.publish_battery(battery)
            self.telemetry.publish_extended_sys_state(
                VtolState.UNDEFINED,
                LandedState.IN_AIR if self.ex.running else LandedState.ON_GROUND,
            )
            self.telemetry.publish_raw_gps(
                RawGps(
                    timestamp_us=int(time.time() * 1e6),
                    latitude_deg=float(lat),
                    longitude_deg=float(lon),
                    absolute_altitude_m=10.0,
                    hdop=0.8,
                    vdop=1.0,
                    velocity_m_s=s.speed,
                    cog_deg=heading,
                ),
                GpsInfo(num_satellites=14, fix_type=FixType.FIX_3D),
            )
            self._report_current()

    # -- main loop ------------------------------------------------------------------
    def _handle(self, kind: str, payload: Any) -> None:
        if kind == "mavlink":
            self._on_mavlink(payload)
        elif kind == "command":
            self._on_command(payload)
        elif kind == "mode":
            self._on_mode(*payload)
        elif kind == "arm":
            allowed, armed = payload
            if not allowed:  # MAVSDK's action_server denied it (not armable)
                self._say(ARMING_DENIED, critical=True)
                self._denials_left -= 1
                self.denials += 1
                self._set_armable()
                return
            if armed == self.armed:
                return  # set_armed_state below calls back: only act on a change
            self._say("Armed by external command" if armed else "Disarmed by external command")
            self.armed = armed
            self.action.set_armed_state(armed)
            if not armed:
                self.ex.hold()
                self._denials_left = self.faults.deny_arming  # the next arming's
                self._set_armable()

    def _set_armable(self) -> None:
        """Armable once this arming's denials (`Faults.deny_arming`) are used up."""
        armable = self._denials_left <= 0
        self.action.set_armable(armable, armable)

    def run(self, tick_s: float = 0.05) -> None:
        """Answer messages as they come; drive and publish every ``tick_s`` of wall time."""
        self._connect()
        last = next_tick = time.monotonic()
        last_slow = 0.0
        while not self.stop_event.is_set():
            try:
                self._handle(*self.inbox.get(timeout=max(next_tick - time.monotonic(), 0.0)))
            except queue.Empty:
                pass
            now = time.monotonic()
            due = [x for x in self._later if x[0] <= now]
            if due:
                self._later = [x for x in self._later if x[0] > now]
                for _, src, seq in due:
                    self._ask(src, seq)
            if now < next_tick:  # messages first, but never at the cost of the clock
                continue
            next_tick = now + tick_s
            sim_dt = (now - last) * self.speedup
            last = now
            self.clock_s += sim_dt
            steps = max(1, math.ceil(sim_dt / SUBSTEP_S))
            for _ in range(steps):
                self._on_events(self.ex.step(sim_dt / steps, self.armed))
            if self.ex.running:
                self.battery = max(self.battery - 0.002 * sim_dt, 0.0)
            if self._record is not None:
                self._write_record()
            slow = now - last_slow >= 1.0
            if slow:
                last_slow = now
            self._publish(slow)

    def _write_record(self) -> None:
        assert self._record is not None
        s, pump = self.ex.state, self.ex.pump
        line = {
            "t": round(self.clock_s, 3),
            "wall": round(time.time(), 3),
            "north": round(s.north, 3),
            "east": round(s.east, 3),
            "speed": round(s.speed, 3),
            "pump": 0.0 if not self.armed or pump is None else round((pump + 1) / 2, 3),
            "armed": self.armed,
            "mode": self.mode,
            "uploads": self.uploads,
            "items": len(self.ex.items),
            "denials": self.denials,
        }
        self._record.write(json.dumps(line) + "\n")


def _spec(item: dict[str, Any]) -> p.MissionItemSpec:
    """An item as received (NaN parameters arrive as JSON null)."""
    values = {k: item[k] for k in p.MissionItemSpec.__dataclass_fields__ if k in item}
    for k in ("param1", "param2", "param3", "param4", "z"):
        values[k] = math.nan if values.get(k) is None else float(values[k])
    return p.MissionItemSpec(**values)
