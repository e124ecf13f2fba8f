"""API tests: the real app with its lifespan, on a temporary SQLite file."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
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


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(
        data_dir=tmp_path,
        workers=2,
        demo_field=False,
        api_token=TOKEN,
        progress_interval_s=0.05,
        rover_url=None,
        max_plan_work=1e15,  # the job tests need plans that run until cancelled
    )


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as c:
        c.headers["Authorization"] = f"Bearer {TOKEN}"
        yield c


def make_field(client: TestClient, grid: list[str] | None = None, **extra: Any) -> dict[str, Any]:
    body = {"name": "North plot", "grid": grid or FARM, "cell_size": 1.0, **extra}
    response = client.post("/api/fields", json=body)
    assert response.status_code == 201, response.text
    return response.json()


def small_plan(**extra: Any) -> dict[str, Any]:
    return {"start": [0, 2], "target": [6, 11], "colony": {"ants": 20, "iterations": 15}, **extra}
