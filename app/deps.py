"""Dependencies injected into routes: settings, database session, auth, job backend.

Those that do no I/O are ``async def``: FastAPI runs a plain ``def`` dependency in its
thread pool, a hop to another thread and back for nothing."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from app.config import Settings
from app.db import session_scope
from app.errors import Unauthorized
from app.jobs import JobBackend
from app.work import CpuPool


async def get_settings_dep(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def get_session(request: Request) -> Iterator[Session]:
    """A session per request: committed when the route returns, rolled back on error.

    Function scope (below): the commit happens before the response is sent, so a client
    that reads right after a write sees it."""
    with session_scope(request.app.state.session_factory) as session:
        yield session


async def get_jobs(request: Request) -> JobBackend:
    backend: JobBackend = request.app.state.jobs
    return backend


async def get_cpu(request: Request) -> CpuPool:
    pool: CpuPool = request.app.state.cpu
    return pool


async def get_rover_position(request: Request) -> tuple[float, float] | None:
    """Where the rover reports it stands (latitude, longitude), or None: no rover link,
    or no position yet."""
    link = getattr(request.app.state, "rover", None)
    rover = link.snapshot() if link is not None else {}
    if rover.get("lat") is None or rover.get("lon") is None:
        return None
    return float(rover["lat"]), float(rover["lon"])


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
RoverPositionDep = Annotated[tuple[float, float] | None, Depends(get_rover_position)]
CpuDep = Annotated[CpuPool, Depends(get_cpu)]
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
JobsDep = Annotated[JobBackend, Depends(get_jobs)]


#: The OpenAPI security scheme of write endpoints; checking stays in `require_token`, so
#: a missing header is our 401 body rather than the scheme's own.
bearer = HTTPBearer(
    auto_error=False,
    scheme_name="token",
    description="The server's API token (`fieldant serve` prints where it is kept).",
)


async def require_token(
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)] = None,
) -> None:
    """Write endpoints need ``Authorization: Bearer <token>`` when a token is configured."""
    if not settings.auth:
        return
    token = (settings.api_token or "").strip()
    given = credentials.credentials.strip() if credentials is not None else ""
    # Bytes: compare_digest refuses non-ASCII text. No token configured never means open.
    if not token or not given or not secrets.compare_digest(given.encode(), token.encode()):
        raise Unauthorized(
            "this endpoint needs the API token: send 'Authorization: Bearer <token>' "
            f"(the server keeps it in {settings.token_file})"
        )


WriteAccess = Depends(require_token)
