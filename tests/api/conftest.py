"""API tests: the real app with its lifespan, on a temporary SQLite file (or, with
``FIELDANT_TEST_DATABASE=postgres``, a fresh PostgreSQL database: see `tests.pg`)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from tests import pg

from .helpers import TOKEN, client_for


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
    with client_for(settings) as c:
        yield c


@pytest.fixture(scope="module")
def module_settings(
    tmp_path_factory: pytest.TempPathFactory, database_server: str | None
) -> Settings:
    """Settings for the tests of one module that share one app (they need no isolation
    from each other: each starting its own app and workers cost a second a test)."""
    data = tmp_path_factory.mktemp("module")
    return Settings(
        data_dir=data,
        database_url=(
            pg.fresh_database(database_server)
            if database_server
            else f"sqlite:///{data / 'fieldant.db'}"
        ),
        workers=1,
        demo_field=False,
        api_token=TOKEN,
        rover_url=None,
    )
