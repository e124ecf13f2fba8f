"""Server-sent events of a stored thing that changes until it ends (jobs, campaigns)."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator, Callable

from fastapi import Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse


def snapshot_events(
    request: Request,
    snapshot: Callable[[], dict[str, object]],
    final: Callable[[dict[str, object]], bool],
    interval: float,
) -> StreamingResponse:
    """``progress`` whenever ``snapshot()`` (read in a thread every ``interval`` s) differs
    from the last one sent, then one ``end`` once ``final`` holds; a comment line every
    15 s keeps an idle connection open."""

    async def stream() -> AsyncIterator[str]:
        last: dict[str, object] | None = None
        idle = 0.0
        while True:
            if await request.is_disconnected():
                return
            now = await run_in_threadpool(snapshot)
            if now != last:
                last, idle = now, 0.0
                yield f"event: progress\ndata: {json.dumps(now)}\n\n"
            elif idle >= 15:
                idle = 0.0
                yield ": keep-alive\n\n"
            if final(now):
                yield f"event: end\ndata: {json.dumps(now)}\n\n"
                return
            await asyncio.sleep(interval)
            idle += interval

    return StreamingResponse(
        stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"}
    )
