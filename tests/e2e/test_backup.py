"""``fieldant backup`` while the server runs, ``fieldant restore`` into a fresh data dir."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
from pathlib import Path

from tests.api.helpers import FARM
from tests.server import ROOT, running_server


def fieldant(data: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "FIELDANT_DATA_DIR": str(data)}
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args], cwd=ROOT, env=env, text=True, capture_output=True
    )


def test_backup_of_a_running_server_has_every_committed_field(tmp_path: Path) -> None:
    live, fresh = tmp_path / "live", tmp_path / "fresh"
    copy = tmp_path / "copy.db"
    with running_server(live, FIELDANT_DEMO_FIELD="false") as server, server.client() as api:
        for k in range(3):
            assert api.post("/api/fields", json={"name": f"plot {k}", "grid": FARM}).is_success
        # The last field is committed but still in the write-ahead log: a plain copy of
        # fieldant.db would miss it.
        assert (live / "fieldant.db-wal").stat().st_size > 0
        done = fieldant(live, "backup", str(copy))
        assert done.returncode == 0, done.stderr
        with sqlite3.connect(copy) as db:
            names = [r[0] for r in db.execute("SELECT name FROM field ORDER BY id")]
        assert names == ["plot 0", "plot 1", "plot 2"]
        again = fieldant(live, "backup", str(copy))  # never over an existing file
        assert again.returncode == 2 and again.stderr.count("\n") == 1
        assert "exists" in again.stderr
    restored = fieldant(fresh, "restore", str(copy))
    assert restored.returncode == 0, restored.stderr
    with running_server(fresh, FIELDANT_DEMO_FIELD="false") as server, server.client() as api:
        assert [f["name"] for f in api.get("/api/fields").json()["items"]] == names


def test_restore_refuses_a_file_that_is_not_a_fieldant_database(tmp_path: Path) -> None:
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not a database" * 100)
    done = fieldant(tmp_path / "data", "restore", str(junk))
    assert done.returncode == 2 and "is not a FieldAnt database" in done.stderr
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as db:
        db.execute("CREATE TABLE t (x)")
    done = fieldant(tmp_path / "data", "restore", str(other))
    assert done.returncode == 2 and "not a FieldAnt database" in done.stderr
    assert not (tmp_path / "data" / "fieldant.db").exists()
