"""PX4 SITL for tests: a real PX4 rover (SIH Ackermann) started from ``$PX4_SITL_BUILD``.

The build folder is laid out like ``../shared/px4-sitl`` (``start.sh``, ``bin/px4``,
``etc/``). Copies of it that lost their symlinks (``bin/px4-param`` holding the text
``px4``, without an execute bit) are made runnable in a scratch folder: ``etc`` and the
binary are linked, the module commands become symlinks to ``px4`` again. Each PX4 gets an
instance number, so several can run side by side: its API link sends to UDP 14540 + N,
its payload link (the companion computer's) to 14030 + N.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from planner import GeoReference

if TYPE_CHECKING:
    from tests.server import Server

PUMP_PARAMS = "PWM_MAIN_FUNC3=301"  # servo 3 follows DO_SET_ACTUATOR (actuator set 1)


def build_dir() -> Path:
    """The SITL build to use; skips the test when ``PX4_SITL_BUILD`` is not set."""
    value = os.environ.get("PX4_SITL_BUILD")
    if not value:
        pytest.skip("PX4_SITL_BUILD is not set: no PX4 SITL build to start")
    path = Path(value).resolve()
    if not (path / "start.sh").exists() or not (path / "bin" / "px4").exists():
        pytest.fail(f"PX4_SITL_BUILD={value} has no start.sh and bin/px4")
    return _runnable(path)


def _runnable(build: Path) -> Path:
    probe = build / "bin" / "px4-param"
    if not probe.exists() or probe.is_symlink() or os.access(probe, os.X_OK):
        return build
    digest = hashlib.sha1(str(build).encode()).hexdigest()[:10]
    scratch = Path(tempfile.gettempdir()) / f"fieldant-px4-{digest}"
    if (scratch / "bin" / "px4").exists():
        return scratch
    tmp = Path(tempfile.mkdtemp(prefix="fieldant-px4-"))
    (tmp / "bin").mkdir()
    (tmp / "etc").symlink_to(build / "etc")
    shutil.copy2(build / "start.sh", tmp / "start.sh")
    (tmp / "start.sh").chmod(0o755)
    (tmp / "bin" / "px4").symlink_to(build / "bin" / "px4")
    for entry in (build / "bin").iterdir():
        if entry.name == "px4":
            continue
        target = tmp / "bin" / entry.name
        text = entry.read_bytes()[:64].strip()
        if entry.stat().st_size < 64 and (build / "bin" / text.decode(errors="replace")).exists():
            target.symlink_to(text.decode())
        else:
            shutil.copy2(entry, target)
            target.chmod(0o755)
    try:
        tmp.rename(scratch)
    except OSError:  # another test got there first
        shutil.rmtree(tmp, ignore_errors=True)
    return scratch


@dataclass(frozen=True)
class Px4:
    pid: int
    instance: int
    workdir: Path

    @property
    def api_port(self) -> int:
        return 14540 + self.instance

    @property
    def payload_port(self) -> int:
        return 14030 + self.instance

    def log(self) -> str:
        return (self.workdir / "px4.log").read_text(errors="replace")


@contextmanager
def px4(
    lat: float, lon: float, instance: int, workdir: Path, params: str = PUMP_PARAMS
) -> Iterator[Px4]:
    """A PX4 SITL rover with home at ``lat, lon``; killed on exit."""
    build = build_dir()
    env = {**os.environ, "PX4_PARAMS": params}
    out = subprocess.run(
        [str(build / "start.sh"), repr(lat), repr(lon), str(instance), str(workdir)],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    found = re.search(r"pid (\d+)", out.stdout)
    if out.returncode != 0 or not found:
        pytest.fail(f"PX4 SITL did not start: {out.stdout} {out.stderr}")
    vehicle = Px4(int(found.group(1)), instance, workdir)
    try:
        yield vehicle
    finally:
        subprocess.run(["kill", str(vehicle.pid)], check=False)


@contextmanager
def stack(
    rows: list[str], start: tuple[int, int], georef: GeoReference, instance: int, data: Path
) -> Iterator[tuple[Px4, Server]]:
    """PX4 with home on ``start``, ``fieldant sim-sensor`` reading ``rows`` as the truth,
    and ``fieldant serve`` linked to it (default settings), all stopped on exit."""
    from tests.server import ROOT, Server, free_port

    (data / "field.txt").write_text("\n".join(rows) + "\n")
    lat, lon = georef.cell_to_latlon([start[0]], [start[1]])
    truth = f"{georef.lat},{georef.lon},{georef.cell_size:g},{georef.rotation:g}"
    with (
        px4(float(lat[0]), float(lon[0]), instance, data / "px4") as vehicle,
        (data / "sensor.log").open("wb") as sensor_log,
    ):
        sensor = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "app.cli",
                "sim-sensor",
                "--url",
                f"udpin://127.0.0.1:{vehicle.payload_port}",
                "--truth-map",
                str(data / "field.txt"),
                "--truth-georef",
                truth,
            ],
            cwd=ROOT,
            stdout=sensor_log,
            stderr=subprocess.STDOUT,
        )
        server = Server(
            data,
            free_port(),
            FIELDANT_ROVER_URL=f"udpin://127.0.0.1:{vehicle.api_port}",
            FIELDANT_ROVER_TIMEOUT_S="30",
            FIELDANT_DEMO_FIELD="false",
            FIELDANT_LOG_LEVEL="info",
        )
        server.start()
        try:
            yield vehicle, server
        finally:
            server.stop()
            sensor.terminate()
            sensor.wait(timeout=10)
