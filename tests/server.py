"""`fieldant serve` as a subprocess on a free loopback port, and free ports (every test
that needs a real server: end-to-end, rover, dashboard, SITL, load)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_udp_port() -> int:
    return free_port(socket.SOCK_DGRAM)


class Server:
    def __init__(self, data_dir: Path, port: int, **env: str) -> None:
        self.data_dir, self.port = data_dir, port
        self.url = f"http://127.0.0.1:{port}"
        self.env = {
            **os.environ,
            "FIELDANT_DATA_DIR": str(data_dir),
            "FIELDANT_WORKERS": "1",
            "FIELDANT_LOG_LEVEL": "warning",
            "FIELDANT_ROVER_URL": f"udpin://127.0.0.1:{free_udp_port()}",
            **env,
        }
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout: float = 60.0) -> None:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self.log = self.data_dir / "server.log"
        with self.log.open("ab") as log:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "app.cli",
                    "serve",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(self.port),
                ],
                cwd=ROOT,
                env=self.env,
                stdout=log,
                stderr=log,
            )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"server exited: {self.log.read_text()[-2000:]}")
            try:
                if httpx.get(self.url + "/api/fields", timeout=1).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.1)
        raise AssertionError("server did not answer in time")

    def kill(self) -> None:
        assert self.proc is not None
        self.proc.kill()
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        """SIGTERM, as a service manager stops it; the lifespan's shutdown must succeed
        (uvicorn exits with the signal either way, so its log says whether it did)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                raise AssertionError("the server did not shut down within 15 s") from None
            text = self.log.read_text(errors="replace")
            if "Application shutdown failed" in text:
                raise AssertionError(f"the server's shutdown failed: {text[-2000:]}")

    def client(self) -> httpx.Client:
        token = (self.data_dir / "api-token").read_text().strip()
        return httpx.Client(
            base_url=self.url, headers={"Authorization": f"Bearer {token}"}, timeout=30
        )


@contextmanager
def running_server(data_dir: Path, **env: str) -> Iterator[Server]:
    server = Server(data_dir, free_port(), **env)
    server.start()
    try:
        yield server
    finally:
        server.stop()
