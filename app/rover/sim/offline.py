"""The simulated rover driving a mission with no MAVLink in between, on a simulated clock.

For the season simulator (`app.season`), which drives a day's cruise in well under a
second: the same `Executor` that ``fieldant sim-rover`` runs (PX4's auto mode as
measured, `planner.vehicle`), and between parts what `app.rover.pilot.MissionPilot` does:
wait out the stop with the pump as the part left it, then send the next part setting
off from where the rover stands.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from app.rover.builder import BuiltMission, MissionSettings, set_off_from
from app.rover.geo import LocalFrame
from app.rover.protocol import NAV_WAYPOINT
from app.rover.sim.executor import Executor
from planner.vehicle import State, Vehicle


def drive_mission(
    mission: BuiltMission,
    settings: MissionSettings,
    *,
    vehicle: Vehicle,
    sample_s: float = 0.5,
    dt: float = 0.05,
) -> NDArray[np.float64]:
    """Drive ``mission`` from its first waypoint, facing its first leg.

    Returns the track as the link records it: ``(k, 5)`` rows of seconds, latitude,
    longitude, pump flow (0..1 of full flow) and NaN (no sensor value), a row every
    ``sample_s`` seconds. A part the rover does not finish in four times its length at
    cruise speed plus a minute ends the drive there (as the link's stall rule would)."""
    points = [(it.x / 1e7, it.y / 1e7) for it in mission.items if it.command == NAV_WAYPOINT]
    frame = LocalFrame(*points[0])
    to_local = frame.point

    ahead = next((to_local(*p) for p in points[1:] if to_local(*p) != (0.0, 0.0)), (1.0, 0.0))
    ex = Executor(vehicle, to_local, State(0.0, 0.0, math.atan2(ahead[1], ahead[0])))
    span = settings.pump_on - settings.pump_off
    rows: list[tuple[float, float, float, float, float]] = []
    t, next_sample = 0.0, 0.0

    def run(seconds: float, until_finished: bool) -> None:
        nonlocal t, next_sample
        end = t + seconds
        while t < end and not (until_finished and ex.finished):
            ex.step(dt, True)
            t += dt
            if t >= next_sample:
                s = ex.state
                flow = 0.0 if ex.pump is None else (ex.pump - settings.pump_off) / span
                lat, lon = frame.geo(s.north, s.east)
                rows.append((t, lat, lon, min(max(flow, 0.0), 1.0), math.nan))
                next_sample = t + sample_s

    stops = {stop.part: stop for stop in mission.stops}
    for k, part in enumerate(mission.parts):
        if k:
            part = set_off_from(part, *frame.geo(ex.state.north, ex.state.east))
        ex.load([it.as_dict() for it in part])
        if not ex.start():
            break
        legs = [to_local(it.x / 1e7, it.y / 1e7) for it in part if it.command == NAV_WAYPOINT]
        metres = float(np.hypot(*np.diff(np.array(legs), axis=0).T).sum()) if legs else 0.0
        run(4 * metres / vehicle.speed + 60.0, until_finished=True)
        if not ex.finished:
            break
        for _kind, seconds, pump in stops[k].segments if k in stops else []:
            if pump is not None:
                ex.pump = pump
            run(seconds, until_finished=False)
    return np.array(rows, dtype=np.float64).reshape(-1, 5)
