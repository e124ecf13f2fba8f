"""``fieldant sim-rover``: a simulated PX4 rover on MAVLink over UDP.

It behaves as the PX4 SITL Ackermann rover was measured to (docs/rover.md): the same
kinematics and corner cutting (`planner.vehicle`), no start below 0.8 m/s, an orbit
instead of a stop on NAV_DELAY, HOLD and MISSION modes, the pump on a servo output, the
drought sensor as its own component, and PX4's refusals. It is fast (``--speedup``) and
can be made faulty for tests. Where it cannot be PX4: it reports no EKF, no RC and no
parameters, and its speed loop is a first-order ramp (PX4's overshoots by 15-30 %).
"""

from __future__ import annotations

import argparse
import logging
import signal
from collections.abc import Sequence

from app.rover.sim.autopilot import Faults, SimRover
from app.rover.sim.sensor import Truth, default_truth, truth_from_map

__all__ = ["Faults", "SimRover", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="fieldant sim-rover",
        description=__doc__.split("\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--url",
        default="udpout://127.0.0.1:14540",
        help="MAVLink connection",
    )
    parser.add_argument("--home", default="20.0586,110.3238", help="LAT,LON of home")
    parser.add_argument("--heading", type=float, default=0.0, help="degrees the rover faces")
    parser.add_argument("--speedup", type=float, default=1.0, help="sim clock / wall clock")
    parser.add_argument("--refuse-item", type=int, help="refuse this item seq (DENIED)")
    parser.add_argument(
        "--corrupt-item",
        type=int,
        help="silently store this item seq with param2 changed (a faulty vehicle)",
    )
    parser.add_argument("--capacity", type=int, default=2000, help="mission items it holds")
    parser.add_argument(
        "--glitch-every", type=int, default=0, help="report every Nth position as NaN"
    )
    parser.add_argument(
        "--runaway-after",
        type=int,
        default=0,
        help="after N waypoints, miss the next and drive straight on (PX4 did; once)",
    )
    parser.add_argument(
        "--miss-after",
        type=int,
        default=0,
        help="after N waypoints, pass the next without taking it, on along its leg (once)",
    )
    parser.add_argument(
        "--hold-coast",
        type=float,
        default=0.0,
        help="m/s the rover rolls on at when a mission ends, slowing by 0.2 m/s each second",
    )
    parser.add_argument(
        "--hold-creep",
        type=float,
        default=0.0,
        help="m/s the armed rover creeps on at after a mission ends, instead of standing",
    )
    parser.add_argument(
        "--miss-stop",
        action="store_true",
        help="pass the first stop (a last waypoint) without taking it, on along its leg",
    )
    parser.add_argument(
        "--stall-after",
        type=int,
        default=0,
        help="after N waypoints, the wheels turn no more while the mission stays active",
    )
    parser.add_argument(
        "--deny-arming",
        type=int,
        default=0,
        help="refuse N arm requests at every arming, as PX4 does while a health check fails",
    )
    parser.add_argument(
        "--slow-upload",
        type=float,
        default=0.0,
        help="seconds before each uploaded item is asked for (a slow link)",
    )
    parser.add_argument("--no-sensor", action="store_true", help="carry no drought sensor")
    parser.add_argument("--truth-map", help="field map whose drought truth the sensor reads")
    parser.add_argument(
        "--truth-georef",
        default=None,
        help="LAT,LON,CELL_SIZE,ROTATION of --truth-map (default: home, 1 m, 0)",
    )
    parser.add_argument("--truth-seed", type=int, default=0)
    parser.add_argument(
        "--record",
        help="append the vehicle's truth (clock, position, speed, pump, armed, mode, "
        "missions stored, arm requests denied) to this file as JSON lines, every tick",
    )
    args = parser.parse_args(argv)
    lat, lon = (float(x) for x in args.home.split(","))
    truth: Truth = default_truth
    if args.truth_map:
        truth = truth_from_map(args.truth_map, args.truth_georef, (lat, lon), args.truth_seed)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    rover = SimRover(
        args.url,
        (lat, lon),
        speedup=args.speedup,
        faults=Faults(
            args.refuse_item,
            args.corrupt_item,
            args.capacity,
            args.glitch_every,
            args.runaway_after,
            args.hold_creep,
            args.miss_after,
            args.hold_coast,
            args.miss_stop,
            args.stall_after,
            args.deny_arming,
            args.slow_upload,
        ),
        truth=truth,
        sensor=not args.no_sensor,
        heading_deg=args.heading,
        record=args.record,
    )
    signal.signal(signal.SIGTERM, lambda *_: rover.stop_event.set())
    try:
        rover.run()
    except KeyboardInterrupt:
        pass
    return 0
