"""One error family for the service, plain Python: services raise these, and
`app.handlers` turns them into ``{"type", "detail"}`` responses (so services and the
planning workers need no web framework).
"""

from __future__ import annotations


class AppError(Exception):
    status_code = 400
    type = "error"

    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.detail = detail
        #: HTTP headers the response must carry (``Allow``, ``WWW-Authenticate``)
        self.headers: dict[str, str] = {}


class NotFound(AppError):
    status_code = 404
    type = "not_found"


class Conflict(AppError):
    status_code = 409
    type = "conflict"


class InvalidInput(AppError):
    status_code = 422
    type = "invalid_input"


class TooLarge(AppError):
    status_code = 413
    type = "too_large"


class Unauthorized(AppError):
    status_code = 401
    type = "unauthorized"

    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.headers = {"WWW-Authenticate": "Bearer"}


class MethodNotAllowed(AppError):
    status_code = 405
    type = "method_not_allowed"

    def __init__(self, detail: str, allowed: list[str]) -> None:
        super().__init__(detail)
        self.headers = {"Allow": ", ".join(allowed)}


class RoverUnavailable(AppError):
    status_code = 503
    type = "rover_unavailable"
