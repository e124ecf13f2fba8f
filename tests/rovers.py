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

from tests.server import ROOT, free_udp_port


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
