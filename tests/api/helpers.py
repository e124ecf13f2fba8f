"""What the API tests share besides fixtures: the token, a small farm, a client of an app
with its own settings, making a field, a small plan."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app

TOKEN = "test-token"

FARM = [
    "~.cccccccccc",
    "~.cccccccccc",
    "~.cc####cccc",
    "~.cccccccccc",
    "~.====c=====",
    "~.cccccccccc",
    "~.cccccccccc",
]


def make_field(client: TestClient, grid: list[str] | None = None, **extra: Any) -> dict[str, Any]:
    body = {"name": "North plot", "grid": grid or FARM, "cell_size": 1.0, **extra}
    response = client.post("/api/fields", json=body)
    assert response.status_code == 201, response.text
    return response.json()


def small_plan(**extra: Any) -> dict[str, Any]:
    return {"start": [0, 2], "target": [6, 11], "colony": {"ants": 20, "iterations": 15}, **extra}


@contextmanager
def client_for(settings: Settings, **changes: Any) -> Iterator[TestClient]:
    """A client (with the token) of the app, its lifespan running, on ``settings`` with
    ``changes``."""
    with TestClient(create_app(settings.model_copy(update=changes))) as c:
        c.headers["Authorization"] = f"Bearer {TOKEN}"
        yield c
