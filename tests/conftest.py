"""Settings for the whole test run."""

from __future__ import annotations

import faulthandler
import sys
from collections import Counter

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
    if hasattr(config, "workerinput"):
        return  # an xdist worker idles until the controller ends it: the controller's
    faulthandler.dump_traceback_later(EXIT_GRACE_S, exit=True, file=sys.__stderr__)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Modules with the most slow tests (PX4's weighing most) first, each module's tests
    kept together and in order: the workers (`make test` runs two, a module in one, in
    this order) take the long ones on while the quick ones fill the gaps, rather than
    one worker finishing a long module alone at the end."""
    slow = Counter(item.path for item in items if item.get_closest_marker("slow"))
    # A PX4 test drives a real-time rover for a minute or more: it weighs as much as
    # eight of the others (the two PX4 modules took 3 min each, started last when
    # counted as one each, and the run 12.5 min).
    for item in items:
        if item.get_closest_marker("sitl"):
            slow[item.path] += 8
    items.sort(key=lambda item: -slow[item.path])
