"""How soon a plan starts: seconds from ``POST .../plans`` to the job's first iteration.

Not a test: the measurement behind issue 13's "first iteration within 1 s". It starts a
real ``fieldant serve`` on loopback, creates the bundled farm, waits ``--settle`` seconds
(an operator does not plan in the first second after start-up), then posts ``--plans``
default plans of 2 rounds one after another (start 0,2, target 39,38) and prints, for
each, when the job first reported progress and when it ended::

    python -m tests.load.first_iteration
    python -m tests.load.first_iteration --settle 0    # a plan posted as the server starts
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from tests.server import running_server

FARM = Path(__file__).parents[2] / "planner" / "maps" / "farm.txt"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=3)
    parser.add_argument("--settle", type=float, default=3.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data, running_server(Path(data)) as server:
        client = server.client()
        field = client.post("/api/fields", json={"name": "farm", "grid": FARM.read_text().split()})
        field.raise_for_status()
        time.sleep(args.settle)
        print("| plan | first iteration (s) | ended (s) | state |\n|---|---|---|---|")
        for k in range(args.plans):
            began = time.monotonic()
            body = {"start": [0, 2], "target": [39, 38], "rounds": 2, "seed": k}
            posted = client.post(f"/api/fields/{field.json()['id']}/plans", json=body)
            posted.raise_for_status()
            first = None
            while True:
                job = client.get(f"/api/jobs/{posted.json()['job']['id']}").json()
                if first is None and job["done"] > 0:
                    first = time.monotonic() - began
                if job["state"] not in ("queued", "running"):
                    break
                time.sleep(0.02)
            ended = time.monotonic() - began
            started = "never" if first is None else f"{first:.2f}"
            print(f"| {k + 1} | {started} | {ended:.2f} | {job['state']} |")


if __name__ == "__main__":
    main()
