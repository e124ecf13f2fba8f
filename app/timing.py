"""``Server-Timing: app;dur=<ms>`` on every response: the server's own share of a
request's time (from its arrival to the response's first byte), so a client or a load
test can tell the server's time from the network's and its own."""

from __future__ import annotations

import time
from typing import Any


class ServerTiming:
    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        began = time.perf_counter()

        async def timed(message: Any) -> None:
            if message["type"] == "http.response.start":
                ms = (time.perf_counter() - began) * 1000
                headers = [*message.get("headers", []), (b"server-timing", b"app;dur=%.1f" % ms)]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, timed)
