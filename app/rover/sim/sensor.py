"""The rover's drought sensor, simulated: a truth map read at the vehicle's position.

On a real rover the sensor sits on a companion computer, a MAVLink component of its own
whose NAMED_VALUE_FLOAT ``drought`` the autopilot forwards to the ground station.
``fieldant sim-rover`` carries one (component 158). For PX4 SITL, ``fieldant sim-sensor``
is that companion: it connects to PX4's onboard payload link (UDP 14030 + instance),
follows the vehicle's position and sends a reading twice a second; PX4 forwards it.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import signal
import threading
import time
from collections.abc import Callable, Sequence

log = logging.getLogger("fieldant.sensor")

Truth = Callable[[float, float], float]


def default_truth(lat: float, lon: float) -> float:
    """A smooth dryness field of position, for a rover that was given no field map."""
    return 0.5 + 0.35 * math.sin(lat * 2e4) * math.cos(lon * 2e4)


def truth_from_map(path: str, georef: str | None, home: tuple[float, float], seed: int) -> Truth:
    """The simulated drought truth of a field map (`planner.drought_truth`), by position.

    ``georef`` is ``LAT,LON,CELL_SIZE,ROTATION`` of the map's north-west corner (default:
    home, 1 m cells, no rotation).
    """
    from planner import GeoReference, drought_truth, load_map

    g = [float(x) for x in (georef or f"{home[0]},{home[1]},1,0").split(",")]
    field = load_map(path)
    grid = drought_truth(field, seed)
    ref = GeoReference(g[0], g[1], g[2], g[3])

    def truth(plat: float, plon: float) -> float:
        r, c = ref.latlon_to_cell([plat], [plon])
        rr = min(max(int(r[0]), 0), grid.shape[0] - 1)
        cc = min(max(int(c[0]), 0), grid.shape[1] - 1)
        return float(grid[rr, cc])

    return truth


SENSOR_COMPONENT = 158  # MAV_COMP_ID_PERIPHERAL


def _vehicle_system_id(url: str, stop: threading.Event) -> int | None:
    """The autopilot's system id: a sensor on the rover shares it."""
    from mavsdk import ComponentType, Configuration, Mavsdk

    probe = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        if int(probe.add_any_connection(url)) != 0:
            raise SystemExit(f"fieldant sim-sensor: cannot use {url}")
        while not stop.is_set():
            system = probe.first_autopilot(1.0)
            if system is not None:
                return int(system.get_system_id())
        return None
    finally:
        probe.destroy()


def run_sensor(url: str, truth: Truth, stop: threading.Event, rate_hz: float = 2.0) -> None:
    """Companion-computer loop: read the vehicle's position, send ``drought`` readings."""
    from mavsdk import Configuration, Mavsdk
    from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
    from mavsdk.plugins.telemetry import Telemetry

    sysid = _vehicle_system_id(url, stop)
    if sysid is None:
        return
    mavsdk = Mavsdk(Configuration.create_manual(sysid, SENSOR_COMPONENT, True))
    if int(mavsdk.add_any_connection(url)) != 0:
        raise SystemExit(f"fieldant sim-sensor: cannot use {url}")
    system = None
    while system is None and not stop.is_set():
        system = mavsdk.first_autopilot(1.0)
    if system is None:
        return
    telemetry, direct = Telemetry(system), MavlinkDirect(system)
    here: dict[str, float] = {}
    telemetry.subscribe_position(
        lambda pos, _u: here.update(lat=pos.latitude_deg, lon=pos.longitude_deg)
    )
    log.info("sim-sensor: component %d of system %d on %s", SENSOR_COMPONENT, sysid, url)
    while not stop.wait(1.0 / rate_hz):
        lat, lon = here.get("lat", math.nan), here.get("lon", math.nan)
        if not (math.isfinite(lat) and math.isfinite(lon)):
            continue
        direct.send_message(
            MavlinkMessage(
                message_name="NAMED_VALUE_FLOAT",
                system_id=0,
                component_id=0,
                target_system_id=0,
                target_component_id=0,
                fields_json=json.dumps(
                    {
                        "time_boot_ms": int(time.monotonic() * 1000) % 2**32,
                        "name": "drought",
                        "value": float(truth(lat, lon)),
                    }
                ),
            )
        )
    mavsdk.destroy()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="fieldant sim-sensor", description=__doc__.split("\n")[0])
    parser.add_argument("--url", default="udpin://0.0.0.0:14030", help="PX4's payload link")
    parser.add_argument("--truth-map", required=True, help="field map whose drought it reads")
    parser.add_argument("--truth-georef", help="LAT,LON,CELL_SIZE,ROTATION of the map")
    parser.add_argument("--truth-seed", type=int, default=0)
    parser.add_argument("--rate", type=float, default=2.0, help="readings a second")
    args = parser.parse_args(argv)
    if not args.truth_georef:
        parser.error("--truth-georef is needed: where the map lies")
    truth = truth_from_map(args.truth_map, args.truth_georef, (0.0, 0.0), args.truth_seed)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        run_sensor(args.url, truth, stop, args.rate)
    except KeyboardInterrupt:
        pass
    return 0
