"""A throwaway PostgreSQL server for the tests, on loopback (``FIELDANT_TEST_DATABASE``).

``make test`` runs the API tests a second time with ``FIELDANT_TEST_DATABASE=postgres``:
each test then gets a fresh database of one PostgreSQL server started for the session
from the machine's own binaries (``initdb``, ``postgres``; run as the ``postgres`` user
when the tests run as root, which initdb refuses), data on a temporary folder, fsync off.
"""

from __future__ import annotations

import glob
import itertools
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tests.server import free_port

WANTED = os.environ.get("FIELDANT_TEST_DATABASE", "sqlite")
_names = itertools.count(1)


def binary(name: str) -> str | None:
    found = shutil.which(name)
    if found:
        return found
    versions = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return versions[-1] if versions else None


def _as_owner(argv: list[str]) -> list[str]:
    return ["runuser", "-u", "postgres", "--", *argv] if os.geteuid() == 0 else argv


@contextmanager
def server() -> Iterator[str]:
    """A PostgreSQL server with a ``fieldant`` superuser; yields its base URL.

    Its folder is a fresh one in the system's temporary directory (pytest's are private
    to root, where the ``postgres`` user cannot write), removed afterwards."""
    initdb, postgres = binary("initdb"), binary("postgres")
    if initdb is None or postgres is None:
        raise RuntimeError("FIELDANT_TEST_DATABASE=postgres needs PostgreSQL's initdb")
    folder = Path(tempfile.mkdtemp(prefix="fieldant-pg-"))
    if os.geteuid() == 0:
        shutil.chown(folder, "postgres", "postgres")
    data = folder / "data"
    subprocess.run(
        _as_owner([initdb, "-D", str(data), "-A", "trust", "-U", "fieldant", "--no-sync"]),
        check=True,
        capture_output=True,
    )
    port = free_port()
    options = ["-p", str(port), "-k", str(folder), "-c", "listen_addresses=127.0.0.1"]
    options += ["-c", "fsync=off", "-c", "max_connections=300"]
    log = (folder / "postgres.log").open("ab")
    proc = subprocess.Popen(
        _as_owner([postgres, "-D", str(data), *options]), stdout=log, stderr=log
    )
    url = f"postgresql+psycopg://fieldant@127.0.0.1:{port}"
    try:
        _wait(url, proc)
        yield url
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        log.close()
        shutil.rmtree(folder, ignore_errors=True)


def _wait(url: str, proc: subprocess.Popen[bytes], timeout: float = 30.0) -> None:
    import psycopg

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError("PostgreSQL exited at start")
        try:
            psycopg.connect(url.replace("+psycopg", "") + "/postgres", connect_timeout=1).close()
            return
        except psycopg.OperationalError:
            time.sleep(0.1)
    raise RuntimeError("PostgreSQL did not answer in time")


def fresh_database(base: str) -> str:
    """The URL of a new, empty database on the server at ``base``."""
    import psycopg

    name = f"fieldant_{os.getpid()}_{next(_names)}"
    with psycopg.connect(base.replace("+psycopg", "") + "/postgres", autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    return f"{base}/{name}"
