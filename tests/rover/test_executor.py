"""The simulator's mission executor behaves as PX4's rover was measured to (docs/rover.md)."""

import math

import numpy as np

from app.rover import protocol as p
from app.rover.builder import set_off_from
from app.rover.sim.executor import Executor
from planner.vehicle import State, Vehicle

M_PER_DEG = 111_320.0


def local(lat: float, lon: float) -> tuple[float, float]:
    return lat * M_PER_DEG, lon * M_PER_DEG


def item(seq: int, command: int, *params: float, north: float = 0.0, east: float = 0.0) -> dict:
    values = list(params) + [math.nan] * (4 - len(params))
    return {
        "seq": seq,
        "frame": 6 if command == p.NAV_WAYPOINT else 2,
        "command": command,
        "current": int(seq == 0),
        "autocontinue": 1,
        "param1": values[0],
        "param2": values[1],
        "param3": values[2],
        "param4": values[3],
        "x": round(north / M_PER_DEG * 1e7),
        "y": round(east / M_PER_DEG * 1e7),
        "z": 0.0,
        "mission_type": 0,
    }


def wp(seq: int, north: float, east: float = 0.0) -> dict:
    return item(seq, p.NAV_WAYPOINT, 0.0, 0.5, north=north, east=east)


def run(ex: Executor, seconds: float, dt: float = 0.02) -> list[tuple[str, int, float, float]]:
    log = []
    for _ in range(int(seconds / dt)):
        for kind, seq in ex.step(dt, armed=True):
            log.append((kind, seq, ex.state.north, ex.state.east))
    return log


def executor(items: list[dict]) -> Executor:
    ex = Executor(Vehicle(), local, State(0.0, 0.0, 0.0))
    ex.load(items)
    assert ex.start()
    return ex


def test_a_mission_is_driven_to_its_last_waypoint_and_ends() -> None:
    ex = executor([item(0, p.DO_CHANGE_SPEED, 1, 1.0), wp(1, 0.0), wp(2, 8.0)])
    events = run(ex, 20)
    reached = [e for e in events if e[0] == "reached"]
    assert [e[1] for e in reached] == [1, 2]
    assert events[-1][0] == "finished" and ex.finished and not ex.running
    assert abs(ex.state.north - 8.0) < 0.55 and ex.state.speed < 1e-3


def test_below_its_start_speed_the_rover_does_not_move() -> None:
    ex = executor([item(0, p.DO_CHANGE_SPEED, 1, 0.5), wp(1, 0.0), wp(2, 8.0)])
    run(ex, 20)
    assert ex.state.north == 0.0 and not ex.finished


def test_nav_delay_does_not_stop_it_it_orbits_the_waypoint() -> None:
    ex = executor(
        [
            item(0, p.DO_CHANGE_SPEED, 1, 1.0),
            wp(1, 0.0),
            wp(2, 6.0),
            item(3, p.DO_CHANGE_SPEED, 1, 0.0),
            item(4, p.NAV_DELAY, 8.0),
            wp(5, 12.0),
        ]
    )
    north, east, speed = [], [], []
    for _ in range(int(30 / 0.02)):
        ex.step(0.02, armed=True)
        north.append(ex.state.north)
        east.append(ex.state.east)
        speed.append(ex.state.speed)
        if ex.current == 5:
            break
    after_reach = np.array(speed[int(6 / 0.02) :])
    assert after_reach.min() > 0.5  # never stood still
    assert max(abs(np.array(east))) > 0.5  # it circled round the waypoint


def test_hold_at_speed_circles_back_when_braking_overshoots() -> None:
    # A rover that brakes gently (1 m/s2) overshoots its acceptance radius and returns.
    ex = Executor(Vehicle(decel=0.8), local, State(0.0, 0.0, 0.0))
    ex.load([item(0, p.DO_CHANGE_SPEED, 1, 1.0), wp(1, 0.0), wp(2, 30.0)])
    assert ex.start()
    run(ex, 8)
    ex.hold()
    engaged = ex.state.north
    north = []
    for _ in range(int(20 / 0.02)):
        ex.step(0.02, armed=True)
        north.append(ex.state.north)
    assert max(north) > engaged + 0.5  # it braked past the hold point...
    assert abs(north[-1] - engaged) <= 0.5 and ex.state.speed < 1e-3  # ...and came back


def test_hold_brakes_to_a_standstill_and_mission_drives_on() -> None:
    ex = executor([item(0, p.DO_CHANGE_SPEED, 1, 1.0), wp(1, 0.0), wp(2, 12.0)])
    run(ex, 5)
    ex.hold()
    run(ex, 3)
    held = ex.state.north
    assert ex.state.speed == 0.0
    run(ex, 3)
    assert ex.state.north == held
    assert ex.start()
    run(ex, 15)
    assert ex.finished


def test_a_mission_px4_would_reject_is_stored_but_cannot_start() -> None:
    ex = Executor(Vehicle(), local, State(0.0, 0.0, 0.0))
    ex.load([item(0, p.NAV_TAKEOFF, north=0.0), wp(1, 5.0)])
    assert not ex.valid and not ex.start()
    ex.load([])
    assert not ex.start()


def test_do_set_actuator_sets_the_pump_between_legs() -> None:
    ex = executor(
        [
            item(0, p.DO_CHANGE_SPEED, 1, 1.0),
            wp(1, 0.0),
            item(2, p.DO_SET_ACTUATOR, 0.5),
            wp(3, 4.0),
            item(4, p.DO_SET_ACTUATOR, -1.0),
            wp(5, 8.0),
        ]
    )
    seen = set()
    for _ in range(int(20 / 0.02)):
        ex.step(0.02, armed=True)
        seen.add((round(ex.state.north), ex.pump))
    assert (2, 0.5) in seen and (6, -1.0) in seen and ex.pump == -1.0


LOOP = [(0.6, 0.0), (1.5, 0.9), (1.5, 2.1), (0.6, 3.0), (-2.0, 3.0)]  # north, east


def test_a_first_waypoint_on_the_rover_can_cut_the_waypoints_around_it() -> None:
    # SITL, the test field: the start waypoint 7 cm from the rover was accepted 2.8 m wide
    # and every waypoint of the start loop within 2.8 m with it. Here it lies 5 cm behind
    # the rover: the turn it starts looks like a reversal (3 m).
    items = [item(0, p.DO_CHANGE_SPEED, 1, 1.0), wp(1, -0.05)]
    items += [wp(2 + k, n, e) for k, (n, e) in enumerate(LOOP)]
    events = run(executor(items), 2.0)
    cut = [seq for kind, seq, north, _ in events if kind == "reached" and north < 0.3]
    assert cut == [1, 2, 3, 4]


def test_set_off_from_the_rover_the_loop_is_driven_corner_by_corner() -> None:
    items = [item(0, p.DO_CHANGE_SPEED, 1, 1.0), wp(1, 0.0)]
    items += [wp(2 + k, n, e) for k, (n, e) in enumerate(LOOP)]
    specs = set_off_from([p.MissionItemSpec(**it) for it in items], 0.0, 0.0)
    ex = executor([it.as_dict() for it in specs])
    events = run(ex, 20.0)
    reached = [(seq, north, east) for kind, seq, north, east in events if kind == "reached"]
    assert [seq for seq, _, _ in reached] == [1, 2, 3, 4, 5, 6]
    for (seq, north, east), (n, e) in zip(reached[1:], LOOP, strict=True):
        radius = 1.3 if seq < 6 else 0.55  # the loop's corners, then its last waypoint
        assert math.hypot(north - n, east - e) < radius, (seq, north, east)
    assert ex.finished


def test_a_missed_stop_is_passed_and_driven_on_from_until_hold() -> None:
    # The fault PX4 showed once: the last waypoint is passed without being taken.
    ex = Executor(Vehicle(), local, State(0.0, 0.0, 0.0), miss_stop=True)
    ex.load([item(0, p.DO_CHANGE_SPEED, 1, 1.0), wp(1, 0.0), wp(2, 6.0)])
    assert ex.start()
    run(ex, 15)
    assert not ex.finished and ex.state.north > 9.0  # on along the leg, never stopping
    ex.hold()
    run(ex, 5)
    assert ex.state.speed < 1e-3
    ex.load([item(0, p.DO_CHANGE_SPEED, 1, 1.0), wp(1, ex.state.north), wp(2, 20.0)])
    assert ex.start()
    run(ex, 20)
    assert ex.finished and abs(ex.state.north - 20.0) < 0.55  # once: the next stop is taken


def test_manual_mode_drives_backwards_on_the_sticks_and_hold_brakes_it() -> None:
    ex = Executor(Vehicle(), lambda lat, lon: (0.0, 0.0), State(0.0, 0.0, 0.0))
    ex.manual()
    ex.sticks = (-0.25, 0.0)  # a quarter throttle back, wheels straight
    for _ in range(60):  # 3 s
        ex.step(0.05, armed=True)
    assert ex.state.north < -1.5 and abs(ex.state.east) < 1e-6 and ex.state.speed < -0.5
    assert ex.state.heading == 0.0
    ex.hold()
    for _ in range(100):
        ex.step(0.05, armed=True)
    assert abs(ex.state.speed) < 1e-3  # braked in HOLD
    ex.manual()
    ex.sticks = (0.25, 0.0)
    for _ in range(20):
        ex.step(0.05, armed=False)  # disarmed: the sticks do nothing
    assert abs(ex.state.speed) < 1e-3
