"""API tests: the real app with its lifespan, on a temporary SQLite file (or, with
``FIELDANT_TEST_DATABASE=postgres``, a fresh PostgreSQL database: see `tests.pg`)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app
from tests import pg

from .helpers import TOKEN


@pytest.fixture(scope="session")
def database_server() -> Iterator[str | None]:
    if pg.WANTED != "postgres":
        yield None
        return
    with pg.server() as base:
        yield base


@pytest.fixture
def database_url(database_server: str | None, tmp_path: Path) -> str:
    """The database of one test: a SQLite file in its folder, or a new PostgreSQL one."""
    if database_server is None:
        return f"sqlite:///{tmp_path / 'fieldant.db'}"
    return pg.fresh_database(database_server)


@pytest.fixture
def settings(tmp_path: Path, database_url: str) -> Settings:
    return Settings(
        data_dir=tmp_path,
        database_url=database_url,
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
