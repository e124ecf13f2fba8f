"""Alembic is the only way the schema changes: head must equal the models."""

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import create_engine, inspect

from app.db import Base
from app.migrate import downgrade_to_base, upgrade_to_head
from tests import pg


def test_upgrade_head_matches_the_models_and_downgrade_empties(database_url: str) -> None:
    url = database_url
    upgrade_to_head(url)
    engine = create_engine(url)
    assert engine.dialect.name == ("postgresql" if pg.WANTED == "postgres" else "sqlite")
    with engine.connect() as conn:
        diff = compare_metadata(
            MigrationContext.configure(conn, opts={"compare_type": True}), Base.metadata
        )
        tables = set(inspect(conn).get_table_names())
    assert diff == []
    assert {"field", "reading", "plan", "job", "cruise", "alembic_version"} <= tables
    downgrade_to_base(url)
    with engine.connect() as conn:
        assert set(inspect(conn).get_table_names()) == {"alembic_version"}
    engine.dispose()
