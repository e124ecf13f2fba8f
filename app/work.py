"""CPU-heavy request work in worker processes, so that it never holds the server's GIL.

The rover link lives in a thread of the server process: Python work that a request does
in the server's thread pool (routing a mission with the vehicle model, say) would take
the interpreter lock from it and make MAVSDK drop the link's callbacks. Such work goes
to this pool of processes instead (forked from the same fork server as the planning
jobs), a few at a time.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from app.jobs.runner import _context

T = TypeVar("T")


def _exit_with(server: int) -> None:
    """In each worker: exit once the server process is gone. A server killed with SIGKILL
    shuts no pool down, and its workers waited on their queue for good, keeping the fork
    server alive with them."""

    def watch() -> None:
        while True:
            time.sleep(1.0)
            try:
                os.kill(server, 0)
            except ProcessLookupError:
                os._exit(0)

    threading.Thread(target=watch, name="fieldant-server-watch", daemon=True).start()


class CpuPool:
    def __init__(self, workers: int = 2) -> None:
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=_context(),
            initializer=_exit_with,
            initargs=(os.getpid(),),
        )

    def run(self, fn: Callable[..., T], *args: Any) -> T:
        """Run ``fn(*args)`` in a worker process and wait for it (call from a thread)."""
        return self._pool.submit(fn, *args).result()

    def stop(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
