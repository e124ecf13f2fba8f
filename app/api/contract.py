"""What every operation declares beyond its success: the error responses it can give.

Each operation's errors follow from what it takes, so they are derived from the OpenAPI
document rather than repeated on ~30 decorators: a path parameter can name nothing (404),
a body can be malformed (400) or too large (413), a write needs the token (401), and any
parameter can be invalid (422, which replaces FastAPI's default shape with ours). Routes
declare the errors only their service raises (409, 503) themselves, with `errors`.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from pydantic import BaseModel

from app.schemas.common import ErrorBody

_WHY = {
    400: "The body is not valid JSON or multipart.",
    401: "The API token is missing or wrong.",
    404: "Nothing has this id.",
    409: "The request conflicts with the current state (see `detail`).",
    413: "The request body is over the upload limit.",
    422: "A value is invalid; `detail` says which and where.",
    503: "The rover link is not configured or the rover does not answer.",
}
_ERROR_REF = {"$ref": "#/components/schemas/ErrorBody"}


PNG: dict[int | str, dict[str, Any]] = {
    200: {
        "content": {"image/png": {"schema": {"type": "string", "format": "binary"}}},
        "description": "A PNG picture",
    }
}


def event_stream(description: str, **events: type[BaseModel]) -> dict[int | str, dict[str, Any]]:
    """A ``text/event-stream`` 200: its events by name and the model of each one's JSON
    ``data``."""
    names = ", ".join(f"`{name}` ({model.__name__})" for name, model in events.items())
    one_event = [
        {
            "type": "object",
            "required": ["event", "data"],
            "properties": {
                "event": {"const": name},
                "data": {
                    "type": "string",
                    "contentMediaType": "application/json",
                    "contentSchema": {"$ref": f"#/components/schemas/{model.__name__}"},
                },
            },
        }
        for name, model in events.items()
    ]
    return {
        200: {
            "description": f"{description} Events: {names}.",
            # `itemSchema`: each event, as OpenAPI 3.2 describes event streams (3.1 has
            # no field for it; tools that know 3.2, Schemathesis among them, read it).
            "content": {"text/event-stream": {"itemSchema": {"oneOf": one_event}}},
        }
    }


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` for error statuses, each with the one error body."""
    return {code: {"model": ErrorBody, "description": _WHY[code]} for code in codes}


def location(description: str) -> dict[str, Any]:
    """A ``Location`` header declaration for a 201 or 202 response."""
    return {"Location": {"description": description, "schema": {"type": "string"}}}


def _derived_codes(operation: dict[str, Any]) -> set[int]:
    params = operation.get("parameters", [])
    body = "requestBody" in operation
    codes = set()
    if any(p["in"] == "path" for p in params):
        codes.add(404)
    if body:
        codes |= {400, 413}
    if operation.get("security"):
        codes.add(401)
    if params or body:
        codes.add(422)
    return codes


def openapi_with_errors(app: FastAPI) -> dict[str, Any]:
    """The app's OpenAPI document with every operation's error responses (cached)."""
    if app.openapi_schema is None:
        doc = get_openapi(
            title=app.title,
            version=app.version,
            summary=app.summary,
            description=app.description,
            routes=app.routes,
        )
        schemas = doc.setdefault("components", {}).setdefault("schemas", {})
        error = ErrorBody.model_json_schema(ref_template="#/components/schemas/{model}")
        schemas.update(error.pop("$defs", {}), ErrorBody=error)
        for methods in doc.get("paths", {}).values():
            for operation in methods.values():
                responses = operation.setdefault("responses", {})
                for code in _derived_codes(operation):
                    responses[str(code)] = {
                        "description": _WHY[code],
                        "content": {"application/json": {"schema": _ERROR_REF}},
                    }
                operation["responses"] = dict(sorted(responses.items()))
        for unused in ("HTTPValidationError", "ValidationError"):
            schemas.pop(unused, None)
        app.openapi_schema = doc
    return app.openapi_schema
