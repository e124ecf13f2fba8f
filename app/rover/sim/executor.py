"""The vehicle side of a mission, as PX4's navigator and rover auto mode run it.

Pure Python over `planner.vehicle` (no MAVLink here), so it is testable on its own:

* DO items run at once when the mission reaches them; DO_CHANGE_SPEED sets the cruise
  speed (from a standstill nothing below the vehicle's start speed moves it, as on SIH);
  DO_SET_ACTUATOR sets the pump's actuator value.
* A NAV_WAYPOINT is reached inside PX4's acceptance radius for the turn it starts, and
  the next one is checked against that radius too, once (PX4's navigator reads the
  controller's radius before the controller has sent the new one); the last one is
  approached to a stop, and the mission then ends in HOLD.
* NAV_DELAY does not stop the rover: it keeps driving at the waypoint it was heading for
  and orbits it until the delay is over (what PX4's rover does).
* HOLD makes the rover drive back to where HOLD began and stand there (PX4's loiter):
  a rover that brakes further than its acceptance radius circles back. MISSION again
  drives on from the current item.
* A mission with TAKEOFF, LAND or CONDITION_DELAY is stored but not valid (PX4's
  feasibility check): it cannot be started.
* ``runaway_after`` (a fault, once): after that many waypoints reached, the rover misses
  the next one and drives straight on for good, as PX4's SIH rover did in SITL when it
  overshot a waypoint outside its acceptance radius (``docs/rover.md``). HOLD or a new
  upload ends it.
* ``miss_after`` (a fault, once): after that many waypoints reached, the rover passes
  the next one without taking it and follows the extension of its leg, as PX4's rover
  (PX4 main of August 2025) does once it is past a waypoint it never came close enough
  to; setting the current item (MISSION_SET_CURRENT) ends it.
* ``miss_stop`` (a fault, once): the rover passes the first stop (a mission's last
  waypoint, with a leg into it) without taking it and follows the leg's extension, as
  PX4's SIH rover did in SITL coming into a spray stop on a 45-degree turn 0.95 m before
  it. HOLD ends it.
* ``stall_after`` (a fault, for good): after that many waypoints reached, the wheels
  turn no more (stuck in mud, a motor gone) while the mission stays active, as the
  disarmed PX4 rover in MISSION mode sat in a campaign's second cruise.
* ``hold_coast`` (a fault, m/s): a mission ends with the rover rolling on at that speed,
  throttle 0, slowing by 0.2 m/s each second, from a hold point where it ended; past
  NAV_ACC_RAD from it, it drives back in a loop, as PX4's SIH rover did (SITL: 0.5 m
  coasting at 0.6 m/s, then a circle at 1.4 m/s). DO_REPOSITION moves the hold point.
* MANUAL mode drives on the sticks (MANUAL_CONTROL), backwards too: the only way PX4's
  rover reverses, which FieldAnt uses to back a rover out of a corner.
* ``hold_creep`` (a fault, m/s): after a mission ends, the armed rover does not stand
  but creeps on along its heading, as PX4's SIH rover loitering back to its hold point
  did at stops (once 5 m into the orchard's pond, `docs/rover.md`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from app.rover import protocol as p
from planner.vehicle import State, Vehicle, acceptance_radius, step

COAST_DECEL = 0.2  # m/s^2 of a coasting SIH rover, throttle 0
MANUAL_FULL_SPEED = 4.0  # m/s at full throttle in MANUAL (SITL: a quarter gave ~1 m/s)
INFEASIBLE = frozenset({p.NAV_TAKEOFF, p.NAV_LAND, p.CONDITION_DELAY})
POSITION = frozenset({p.NAV_WAYPOINT})

ToLocal = Callable[[float, float], tuple[float, float]]


@dataclass
class Executor:
    """One vehicle and the mission it holds; `step` advances both."""

    vehicle: Vehicle
    to_local: ToLocal
    state: State = field(default_factory=lambda: State(0.0, 0.0, 0.0))
    items: list[dict[str, Any]] = field(default_factory=list)
    current: int = 0
    running: bool = False
    finished: bool = False
    cruise: float | None = None
    pump: float | None = None
    delay_left: float = 0.0
    hold_point: tuple[float, float] | None = None
    _leg_start: tuple[float, float] | None = None
    _target: tuple[float, float] | None = None
    runaway_after: int = 0
    hold_creep: float = 0.0
    hold_coast: float = 0.0
    _coast: float = 0.0
    reached: int = 0
    running_away: bool = False
    miss_after: int = 0
    missing: bool = False
    _missed: bool = False
    miss_stop: bool = False
    _missed_stop: bool = False
    stall_after: int = 0
    _carried: float = 0.0
    #: MANUAL mode: the sticks drive it (throttle -1..1, backwards too; steering -1..1)
    manual_on: bool = False
    sticks: tuple[float, float] = (0.0, 0.0)
    sticks_at: float = -1e9  # the simulator's clock when the sticks last came

    @property
    def valid(self) -> bool:
        return bool(self.items) and not any(int(i["command"]) in INFEASIBLE for i in self.items)

    def load(self, items: list[dict[str, Any]]) -> None:
        self.running_away = self.missing = False
        self.items, self.current, self.finished = items, 0, False
        self._leg_start = self._target = None
        self.delay_left = 0.0

    def start(self) -> bool:
        """Mission mode: False (and nothing changes) when there is no valid mission."""
        if not self.valid:
            return False
        self.manual_on = False
        if self.finished or self.current >= len(self.items):
            self.current, self.finished = 0, False
            self._leg_start = self._target = None
        self.running = True
        return True

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: drive on to item ``seq`` (False if there is none)."""
        if not 0 <= seq < len(self.items):
            return False
        self.current, self.missing, self._carried = seq, False, 0.0
        return True

    def manual(self) -> None:
        """MANUAL mode: no mission runs, the sticks drive (`_drive_manually`)."""
        self.running, self.manual_on = False, True
        self.sticks = (0.0, 0.0)

    def hold(self) -> None:
        self.manual_on = False
        self.running_away = self.missing = False
        self._carried = 0.0  # loitering, the controller sends the hold point's radius
        self.running = False
        self.hold_point = (self.state.north, self.state.east)

    def _position(self, item: dict[str, Any]) -> tuple[float, float]:
        return self.to_local(item["x"] / 1e7, item["y"] / 1e7)

    def _next_position(self, after: int) -> tuple[float, float] | None:
        for item in self.items[after + 1 :]:
            if int(item["command"]) in POSITION:
                return self._position(item)
        return None

    def _run_do_items(self, events: list[tuple[str, int]]) -> None:
        """Execute DO items at the current index until a position or delay item."""
        while self.current < len(self.items):
            item = self.items[self.current]
            command = int(item["command"])
            if command == p.DO_CHANGE_SPEED:
                speed = item.get("param2")
                if speed is not None and speed > 0:
                    self.cruise = float(speed)
            elif command == p.DO_SET_ACTUATOR:
                value = item.get("param1")
                if value is not None and math.isfinite(value):
                    self.pump = float(value)
            elif command == p.NAV_DELAY:
                if self.delay_left <= 0:
                    self.delay_left = max(float(item.get("param1") or 0.0), 0.0)
                return
            elif command in POSITION:
                return
            self.current += 1
            events.append(("current", self.current))

    def step(self, dt: float, armed: bool) -> list[tuple[str, int]]:
        """Advance by ``dt`` seconds; returns events ("reached", seq), ("current", seq),
        ("finished", seq)."""
        events: list[tuple[str, int]] = []
        s, v = self.state, self.vehicle
        if self.manual_on:
            self._drive_manually(dt, armed)
            return events
        if self.running and armed:
            self._run_do_items(events)
        active = self.running and armed and self.current < len(self.items)
        if not active:
            self._loiter(dt, armed)
            return events
        item = self.items[self.current]
        speed = self.cruise if self.cruise is not None else v.speed
        if int(item["command"]) == p.NAV_DELAY:
            # PX4's rover keeps heading for its last waypoint and orbits it.
            self.delay_left -= dt
            if self._target is not None:
                step(
                    v,
                    s,
                    target=self._target,
                    leg_start=self._leg_start or self._target,
                    target_speed=speed,
                    dt=dt,
                )
            else:
                step(v, s, target=None, leg_start=(s.north, s.east), target_speed=0.0, dt=dt)
            if self.delay_left <= 0:
                self.current += 1
                events.append(("current", self.current))
            return events
        target = self._position(item)
        if self._leg_start is None or self._target != target:
            self._leg_start = self._target if self._target is not None else (s.north, s.east)
            self._target = target
        nxt = self._next_position(self.current)
        dist = math.hypot(target[0] - s.north, target[1] - s.east)
        if self.stall_after and self.reached >= self.stall_after:
            s.speed = 0.0
            return events
        if self.running_away:  # straight on along the rover's heading, never accepting
            ahead = (s.north + 1e3 * math.cos(s.heading), s.east + 1e3 * math.sin(s.heading))
            step(v, s, target=ahead, leg_start=(s.north, s.east), target_speed=speed, dt=dt)
            return events
        if self.missing:  # on along the leg's extension, never taking the waypoint
            n, e = target[0] - self._leg_start[0], target[1] - self._leg_start[1]
            far = 1e3 / max(math.hypot(n, e), 1e-9)
            ahead = (target[0] + n * far, target[1] + e * far)
            step(v, s, target=ahead, leg_start=target, target_speed=speed, dt=dt)
            return events
        radius = max(acceptance_radius(v, self._leg_start, target, nxt), self._carried)
        self._carried = 0.0
        if dist <= radius and self.miss_after and self.reached == self.miss_after:
            if not self._missed and nxt is not None:
                self.missing = self._missed = True
                return events
        if dist <= radius and nxt is None and self.miss_stop and not self._missed_stop:
            if any(int(it["command"]) in POSITION for it in self.items[: self.current]):
                self.missing = self._missed_stop = True  # a stop with a leg into it
                return events
        if dist <= radius:
            self._carried = radius
            self.reached += 1
            if self.runaway_after and self.reached == self.runaway_after and nxt is not None:
                self.running_away = True
            events.append(("reached", self.current))
            self.current += 1
            events.append(("current", self.current))
            self._run_do_items(events)
            if self._next_index() is None:
                self.running, self.finished = False, True
                self.hold_point = None  # "Mission finished, loitering" where it stops
                if self.hold_coast > 0:
                    self.hold_point, self._coast = (s.north, s.east), self.hold_coast
                events.append(("finished", self.current))
            return events
        if nxt is None:  # the last waypoint: brake to stop on it
            speed = min(speed, math.sqrt(2 * v.decel * dist))
        step(v, s, target=target, leg_start=self._leg_start, target_speed=speed, dt=dt)
        return events

    def _drive_manually(self, dt: float, armed: bool) -> None:
        """PX4's rover MANUAL mode: the throttle sets a speed, either way, open loop (no
        brakes: throttle 0 rolls on, slowing as a coasting SIH rover does); steering
        turns the wheels. A quarter throttle back was about 1 m/s in SITL."""
        s, v = self.state, self.vehicle
        throttle, steering = self.sticks if armed else (0.0, 0.0)
        target = throttle * MANUAL_FULL_SPEED
        if throttle == 0.0:
            step_v = COAST_DECEL * dt
        else:
            step_v = (v.accel if abs(target) > abs(s.speed) else v.decel) * dt
        s.speed = min(max(target, s.speed - step_v), s.speed + step_v)
        rate = s.speed * math.tan(steering * v.max_steer) / v.wheel_base
        s.heading = (s.heading + rate * dt + math.pi) % (2 * math.pi) - math.pi
        s.north += s.speed * math.cos(s.heading) * dt
        s.east += s.speed * math.sin(s.heading) * dt

    def _loiter(self, dt: float, armed: bool) -> None:
        """Stand at the hold point, driving back to it if braking carried the rover past."""
        s, v = self.state, self.vehicle
        if armed and self.finished and self.hold_creep > 0:
            s.north += self.hold_creep * math.cos(s.heading) * dt
            s.east += self.hold_creep * math.sin(s.heading) * dt
            return
        point = self.hold_point
        dist = math.hypot(point[0] - s.north, point[1] - s.east) if point else 0.0
        if armed and self._coast > 0 and dist <= v.nav_acc_rad:  # rolling on, throttle 0
            s.north += self._coast * math.cos(s.heading) * dt
            s.east += self._coast * math.sin(s.heading) * dt
            self._coast = max(self._coast - COAST_DECEL * dt, 0.0)
            return
        self._coast = 0.0
        if not armed or point is None or dist <= v.nav_acc_rad:
            step(v, s, target=None, leg_start=(s.north, s.east), target_speed=0.0, dt=dt)
            return
        speed = min(self.cruise or v.speed, math.sqrt(2 * v.decel * dist))
        step(v, s, target=point, leg_start=point, target_speed=speed, dt=dt)

    def _next_index(self) -> int | None:
        for k in range(self.current, len(self.items)):
            if int(self.items[k]["command"]) in POSITION | {p.NAV_DELAY}:
                return k
        return None
