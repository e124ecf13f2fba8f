"""`fieldant sim-rover` as a subprocess and a MAVSDK ground station: real MAVLink over
UDP loopback (the rover and dashboard tests)."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

from planner import GeoReference
from tests.data import FARM_START, FARM_TARGET
from tests.server import ROOT, free_udp_port

# The rover tests' field: the test farm at this corner, a server tuned for quick runs
# (a vehicle lost after 3 s, 1 s refills, a 1.5 L/s pump so that stops last a second).
LAT0, LON0 = 20.0, 110.0
START, TARGET = FARM_START, FARM_TARGET
ENV = {
    "FIELDANT_ROVER_TIMEOUT_S": "3",
    "FIELDANT_ROVER_LOST_TIMEOUT_S": "6",
    "FIELDANT_REFILL_SECONDS": "1",
    "FIELDANT_PUMP_L_PER_S": "1.5",
    "FIELDANT_DEMO_FIELD": "false",
    "FIELDANT_LOG_LEVEL": "info",
}


def start_cell_home() -> str:
    lat, lon = GeoReference(LAT0, LON0, 1.0).cell_to_latlon([START[0]], [START[1]])
    return f"{lat[0]},{lon[0]}"


def rover_args(data: Path, *extra: str, home: str | None = None) -> list[str]:
    return [
        "--home",
        home or start_cell_home(),
        "--heading",
        "135",
        "--truth-map",
        str(data / "farm.txt"),
        "--truth-georef",
        f"{LAT0},{LON0},1,0",
        *extra,
    ]


def connected(api: httpx.Client, near: tuple[float, float] | None = None) -> dict[str, Any] | None:
    """The rover's state once it is linked, homed, and (a fresh simulator) near ``near``."""
    state = api.get("/api/rover").json()
    known = ("home", "lat", "heading", "mode", "armed", "pump")
    if not (state["connected"] and all(state[k] is not None for k in known)):
        return None
    if near is None:
        lat, lon = (float(x) for x in start_cell_home().split(","))
        near = (lat, lon)
    close = abs(state["lat"] - near[0]) < 1e-4 and abs(state["lon"] - near[1]) < 1e-4
    return state if close else None


@contextmanager
def sim_rover(
    *args: str, speedup: float = 20.0, port: int | None = None, log: Path | None = None
) -> Iterator[tuple[int, subprocess.Popen[bytes]]]:
    """A simulated rover sending to loopback ``port`` (a fresh one by default)."""
    port = port or free_udp_port()
    out = open(log, "ab") if log else subprocess.DEVNULL  # noqa: SIM115
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "app.cli",
            "sim-rover",
            "--url",
            f"udpout://127.0.0.1:{port}",
            "--speedup",
            str(speedup),
            *args,
        ],
        cwd=ROOT,
        stdout=out,
        stderr=out,
    )
    try:
        yield port, proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        if log:
            out.close()  # type: ignore[union-attr]


@contextmanager
def ground_station(port: int, timeout: float = 15.0) -> Iterator[Any]:
    """A MAVSDK ground station (sync API) listening on 127.0.0.1:port, with its System."""
    from mavsdk import ComponentType, Configuration, Mavsdk

    gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    assert int(gcs.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
    system = gcs.first_autopilot(timeout)
    assert system is not None, "the simulated rover did not appear"
    # Uploads need the vehicle's capabilities (MISSION_INT), which MAVSDK learns from
    # AUTOPILOT_VERSION a moment after discovery; before that it refuses them.
    from mavsdk.plugins.info import Info, InfoError

    info, deadline = Info(system), time.monotonic() + timeout
    while True:
        try:
            info.get_version()
            break
        except InfoError:
            assert time.monotonic() < deadline, "the simulated rover sent no AUTOPILOT_VERSION"
            time.sleep(0.05)
    try:
        yield system
    finally:
        gcs.destroy()
