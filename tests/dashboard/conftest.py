"""Browser tests: a real uvicorn server on 127.0.0.1, a simulated rover, headless Chromium.

Chromium comes from Debian (`make test` installs it when missing); Playwright drives it
through ``executable_path``, so nothing is downloaded at test time.
"""

from __future__ import annotations

import shutil
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn

from app.config import Settings
from app.main import create_app
from planner import GeoReference
from tests.data import FARM_START
from tests.rovers import sim_rover
from tests.server import ROOT, free_udp_port

TOKEN = "browser-token"
ARTIFACTS = ROOT / "artifacts" / "screenshots"
FIELD_LAT, FIELD_LON = 20.0586, 110.3238  # the upload form's defaults
START = FARM_START


def chromium() -> str:
    for name in ("chromium-headless-shell", "chromium"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail("no Chromium found: `make test` installs chromium-headless-shell with apt-get")


class ThreadedServer:
    def __init__(self, settings: Settings) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}"
        config = uvicorn.Config(create_app(settings), log_level="warning", lifespan="on")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )

    def __enter__(self) -> ThreadedServer:
        self.thread.start()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/api/fields", timeout=1).status_code == 200:
                    return self
            except httpx.TransportError:
                time.sleep(0.05)
        raise AssertionError("uvicorn did not start")

    def __exit__(self, *_: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)
        self.sock.close()


class TileServer:
    """Basemap tiles on 127.0.0.1: one plain PNG for every path, and the paths asked for."""

    def __init__(self) -> None:
        import io
        from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

        from PIL import Image

        png = io.BytesIO()
        Image.new("RGB", (256, 256), (222, 214, 190)).save(png, format="PNG")
        body, asked = png.getvalue(), []
        self.asked: list[str] = asked

        class Tiles(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (http.server's name)
                asked.append(self.path)
                self.send_response(200)
                self.send_header("Content-Type", "image/png")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *_: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Tiles)
        self.url = f"http://127.0.0.1:{self.server.server_port}/{{z}}/{{x}}/{{y}}.png"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> TileServer:
        self.thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    data = tmp_path_factory.mktemp("dashboard")
    port = free_udp_port()
    settings = Settings(
        data_dir=data,
        workers=1,
        demo_field=False,
        api_token=TOKEN,
        rover_url=f"udpin://127.0.0.1:{port}",
        refill_seconds=2,
        pump_l_per_s=1.5,  # stops (on the wall clock) of a second or two
        progress_interval_s=0.1,
    )
    lat, lon = GeoReference(FIELD_LAT, FIELD_LON, 1.0).cell_to_latlon([START[0]], [START[1]])
    with (
        TileServer() as tiles,
        sim_rover("--home", f"{lat[0]},{lon[0]}", "--heading", "135", speedup=25, port=port),
        ThreadedServer(settings.model_copy(update={"tile_url": tiles.url})) as server,
        httpx.Client(base_url=server.url) as http,
    ):
        yield {"url": server.url, "data": data, "tiles": tiles, "http": http}


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=["--disable-gpu"])
        yield b
        b.close()


class PageWatch:
    """Collects JavaScript errors and failed requests; tests assert there are none."""

    def __init__(self, page: Any, allowed_status: set[int]) -> None:
        self.errors: list[str] = []
        self.allowed = allowed_status
        page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        page.on(
            "console",
            lambda m: (
                self.errors.append(f"console: {m.text}")
                if m.type == "error" and not self._expected(m.text)
                else None
            ),
        )
        page.on(
            "requestfailed",
            lambda r: (
                self.errors.append(f"request failed: {r.url} {r.failure}")
                if not r.url.endswith("/events")
                else None
            ),
        )
        page.on(
            "response",
            lambda r: (
                self.errors.append(f"HTTP {r.status} {r.url}")
                if r.status >= 400 and r.status not in self.allowed
                else None
            ),
        )

    def _expected(self, text: str) -> bool:
        # Chromium logs every 4xx as a console error; those we expect are checked as responses.
        return "Failed to load resource" in text and any(
            f" {s} " in text or f"{s} (" in text for s in self.allowed
        )


#: The two screens the dashboard is built for: an office screen and a tablet.
SIZES = {"desktop": {"width": 1400, "height": 900}, "tablet": {"width": 820, "height": 1180}}


@pytest.fixture
def page(browser: Any, stack: dict[str, Any], request: pytest.FixtureRequest) -> Iterator[Any]:
    """A fresh page at 1400x900, or at ``request.param`` of `SIZES` (parametrize the test
    with ``indirect=True`` to run it on both screens)."""
    size = SIZES[getattr(request, "param", "desktop")]
    context = browser.new_context(
        base_url=stack["url"], viewport=size, has_touch=size["width"] < 1100
    )
    context.add_init_script(f"localStorage.setItem('fieldant-token', '{TOKEN}')")
    page = context.new_page()
    allowed = set(getattr(request.node.get_closest_marker("allow_status"), "args", ()))
    watch = PageWatch(page, allowed)
    page.watch = watch
    yield page
    context.close()
    assert watch.errors == [], watch.errors


def shot(page: Any, name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    if page.viewport_size["width"] < 1100:
        name += "-tablet"
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path
