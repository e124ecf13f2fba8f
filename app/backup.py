"""``fieldant backup`` and ``fieldant restore``: consistent copies of the SQLite database.

A plain ``cp`` of a running database can miss committed data still in its write-ahead
log (``fieldant.db-wal``). SQLite's online backup API copies a consistent snapshot of
the database, WAL included, while the server keeps running; restoring uses the same API
into the live file, after checking the copy (integrity, and a schema this version
knows), then migrates it to the current schema.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from alembic.script import ScriptDirectory

from app.migrate import alembic_config, upgrade_to_head


class BackupError(Exception):
    """A backup or restore that cannot be done; nothing was changed."""


def database_file(url: str) -> Path:
    prefix = "sqlite:///"
    if not url.startswith(prefix) or url == prefix or ":memory:" in url:
        raise BackupError(f"backup and restore work on SQLite files; the database is {url}")
    return Path(url[len(prefix) :])


def backup(url: str, target: Path) -> int:
    """Copy the database at ``url`` to ``target`` (a new file); returns its size in bytes."""
    source = database_file(url)
    if not source.exists():
        raise BackupError(f"there is no database at {source}")
    if target.exists():
        raise BackupError(f"{target} exists: choose a new file for the backup")
    partial = target.with_name(target.name + ".partial")
    try:
        with sqlite3.connect(source) as src, sqlite3.connect(partial) as dst:
            src.backup(dst)
        partial.replace(target)  # the backup appears whole or not at all
    except (sqlite3.Error, OSError) as exc:
        partial.unlink(missing_ok=True)
        raise BackupError(f"backup to {target} failed: {exc}") from None
    return target.stat().st_size


def check(path: Path) -> str:
    """The Alembic revision of a backup file, once it passes SQLite's integrity check."""
    if not path.is_file():
        raise BackupError(f"{path} is not a file")
    known = {s.revision for s in ScriptDirectory.from_config(alembic_config("")).walk_revisions()}
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as db:
            verdict = db.execute("PRAGMA integrity_check").fetchone()[0]
            if verdict != "ok":
                raise BackupError(f"{path} fails SQLite's integrity check: {verdict}")
            row = db.execute("SELECT version_num FROM alembic_version").fetchone()
    except sqlite3.DatabaseError as exc:
        raise BackupError(f"{path} is not a FieldAnt database: {exc}") from None
    if row is None or row[0] not in known:
        raise BackupError(
            f"{path} has schema revision {row[0] if row else 'none'}, which this version "
            "of FieldAnt does not know"
        )
    return str(row[0])


def restore(url: str, source: Path) -> str:
    """Replace the database at ``url`` with the backup ``source`` (stop the server
    first) and migrate it to the current schema; returns the backup's revision."""
    revision = check(source)
    target = database_file(url)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        with sqlite3.connect(f"file:{source}?mode=ro", uri=True) as src:
            with sqlite3.connect(target) as dst:
                src.backup(dst)
    except sqlite3.Error as exc:
        raise BackupError(f"restore into {target} failed: {exc}") from None
    upgrade_to_head(url)
    return revision
