"""The rover's live state, read and streamed, and its Stop."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse

from app.api.contract import errors, event_stream
from app.deps import WriteAccess
from app.rover.control import RoverControl
from app.rover.state import RoverState
from app.schemas.rover import RoverHalted, RoverStateRead
from app.services.driving import require_link

router = APIRouter(tags=["rover"])


@router.get("/rover", response_model=RoverStateRead)
async def rover_state(request: Request) -> dict[str, Any]:
    """Link, position, heading, mode, battery, pump, sensor, mission progress and stops."""
    link: RoverControl | None = request.app.state.rover
    if link is None:
        return {**RoverState().as_dict(), "error": "no rover link is configured"}
    return link.snapshot()


@router.post(
    "/rover/stop", response_model=RoverHalted, dependencies=[WriteAccess], responses=errors(503)
)
async def stop_rover(request: Request) -> dict[str, Any]:
    """Stop the rover whatever it does: the mission on it, in any phase, or with none,
    pump off, HOLD, braked to a standstill and disarmed."""
    link = require_link(request.app.state.rover)
    how = await link.call(link.halt())
    return {**link.snapshot(), "stopped": how}


@router.get(
    "/rover/events",
    response_class=StreamingResponse,
    responses={
        **event_stream(
            "`state` whenever the rover's state changes (at most 5 a second); a comment "
            "line every 15 s keeps an idle connection open.",
            state=RoverStateRead,
        ),
        **errors(503),
    },
)
async def rover_events(request: Request) -> StreamingResponse:
    """Server-sent ``state`` events whenever the rover's state changes."""
    link = require_link(request.app.state.rover)

    async def stream() -> AsyncIterator[str]:
        seen = -1
        while not await request.is_disconnected():
            if link.version != seen:
                seen = link.version
                yield f"event: state\ndata: {json.dumps(link.snapshot())}\n\n"
                await asyncio.sleep(0.2)
                continue
            if await link.changed(seen, timeout=15) == seen:
                yield ": keep-alive\n\n"

    return StreamingResponse(
        stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"}
    )
