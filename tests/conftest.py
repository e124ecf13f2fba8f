"""Settings for the whole test run."""

from __future__ import annotations

import faulthandler
import sys

import pytest

# Seconds the process may take to exit once pytest is done (threads, child processes).
EXIT_GRACE_S = 120


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """A run that hangs after its last test fails with every thread's stack.

    A CI run once printed its summary and then sat until the job's 90-minute limit: some
    thread or child process never ended. Past the grace, faulthandler prints each
    thread's traceback and exits with status 1, whatever the tests said.
    """
    faulthandler.dump_traceback_later(EXIT_GRACE_S, exit=True, file=sys.__stderr__)
