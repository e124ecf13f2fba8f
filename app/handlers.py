"""HTTP for the error family of `app.errors`: one body shape, ``{"type", "detail"}``.

Also the request-size guard, which runs before routing and authentication.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match, Mount

from app.errors import AppError, MethodNotAllowed, NotFound, TooLarge
from planner import CellError, NoPathError, PlannerError, SearchError

_HTTP_TYPES = {400: "bad_request", 404: "not_found", 405: "method_not_allowed"}


def error_body(type_: str, detail: str, **extra: Any) -> dict[str, Any]:
    return {"type": type_, "detail": detail, **extra}


class BodyLimit:
    """Refuse request bodies over ``limit_bytes`` with a 413 before the app sees them.

    A declared Content-Length is checked at once; a body sent without one (chunked) is
    read here up to the limit and replayed, so no route or auth work happens for an
    oversized body and no more than the limit is ever held.
    """

    def __init__(self, app: Any, limit_bytes: int) -> None:
        self.app, self.limit = app, limit_bytes

    async def _refuse(self, scope: Any, receive: Any, send: Any, size: str) -> None:
        detail = f"the request body is {size} bytes, over the {self.limit} byte limit"
        await JSONResponse(error_body(TooLarge.type, detail), status_code=413)(scope, receive, send)

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None:
            if length.isdigit() and int(length) > self.limit:
                await self._refuse(scope, receive, send, str(int(length)))
                return
            await self.app(scope, receive, send)
            return
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                break
            size += len(message.get("body", b""))
            if size > self.limit:
                await self._refuse(scope, receive, send, f"more than {self.limit}")
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        replay = [{"type": "http.request", "body": b"".join(chunks), "more_body": False}]

        async def replayed() -> Any:
            return replay.pop() if replay else await receive()

        await self.app(scope, replayed, send)


def _planner_type(exc: PlannerError) -> str:
    if isinstance(exc, NoPathError):
        return "no_path"
    if isinstance(exc, CellError):
        return "bad_cell"
    if isinstance(exc, SearchError):
        return "search_failed"
    return "invalid_input"


def _location(loc: tuple[Any, ...]) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path")]
    return ".".join(parts) or "request"


def install_handlers(app: FastAPI) -> None:
    @app.exception_handler(AppError)
    async def _app_error(_request: Request, exc: AppError) -> JSONResponse:
        return JSONResponse(
            error_body(exc.type, exc.detail), status_code=exc.status_code, headers=exc.headers
        )

    @app.exception_handler(PlannerError)
    async def _planner_error(_request: Request, exc: PlannerError) -> JSONResponse:
        return JSONResponse(error_body(_planner_type(exc), str(exc)), status_code=422)

    @app.exception_handler(RequestValidationError)
    async def _validation(_request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = exc.errors()
        detail = "; ".join(f"{_location(tuple(e['loc']))}: {e['msg']}" for e in errors)
        return JSONResponse(
            error_body("invalid_input", detail, errors=_jsonable(errors)), status_code=422
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        # Routing (404, 405) and body parsing (400, e.g. JSON nested too deep).
        kind = _HTTP_TYPES.get(exc.status_code, "error")
        headers = exc.headers
        detail = str(exc.detail)
        if exc.status_code == 405:  # the dashboard's static files: API paths never get here
            headers = {**(headers or {}), "Allow": "GET, HEAD"}
            detail = f"{request.method} is not allowed on {request.url.path}: use GET"
        return JSONResponse(error_body(kind, detail), status_code=exc.status_code, headers=headers)


def allowed_methods(request: Request) -> list[str]:
    """Every method some API route of this path takes (Starlette names only the first
    route's: FastAPI makes one route per method)."""
    api = [
        r
        for r in request.app.router.routes
        if not isinstance(r, Mount) and getattr(r, "name", None) != "no_such_endpoint"
    ]
    return [
        method
        for method in ("DELETE", "GET", "HEAD", "PATCH", "POST", "PUT")
        if any(r.matches({**request.scope, "method": method})[0] == Match.FULL for r in api)
    ]


def install_fallback(app: FastAPI) -> None:
    """Below every API route: an ``/api`` path no route takes is a 404, or a 405 naming the
    methods its routes do take, in the one error body (never the dashboard's files)."""

    async def no_such_endpoint(request: Request) -> None:
        allowed = allowed_methods(request)
        if allowed:
            raise MethodNotAllowed(
                f"{request.method} is not allowed on {request.url.path}: use {', '.join(allowed)}",
                allowed,
            )
        raise NotFound(f"no API endpoint {request.url.path}")

    app.add_api_route(
        "/api/{rest:path}",
        no_such_endpoint,
        methods=["DELETE", "GET", "HEAD", "OPTIONS", "PATCH", "POST", "PUT"],
        include_in_schema=False,
    )


def _jsonable(errors: Any) -> list[dict[str, Any]]:
    return [{"loc": list(e["loc"]), "msg": e["msg"], "type": e["type"]} for e in errors]
