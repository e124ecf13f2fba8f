"""Farm-office traffic for locust: dashboards reading, sensors uploading (`tests.load.run`).

The run sets the environment: ``FIELDANT_LOAD_FIELD`` and ``_PLAN`` (a field and a
finished plan to read), ``_LAT`` and ``_LON`` (the field's corner), ``_TOKEN``, and how
many of each user (``_READERS``, ``_UPLOADERS``). Every read is named ``read`` and every
upload ``upload``, so that locust's percentiles are over all reads and all uploads.
"""

from __future__ import annotations

import itertools
import os
import random
from datetime import UTC, datetime, timedelta

import gevent
from locust import FastHttpUser, HttpUser, constant_pacing, task

FIELD = os.environ.get("FIELDANT_LOAD_FIELD", "1")
PLAN = os.environ.get("FIELDANT_LOAD_PLAN", "1")
TOKEN = os.environ.get("FIELDANT_LOAD_TOKEN", "")
ROWS = int(os.environ.get("FIELDANT_LOAD_ROWS", "200"))
# The field's north-west corner: uploads go to its first 10 x 10 cells (1 m cells).
LAT = float(os.environ.get("FIELDANT_LOAD_LAT", "20.0586"))
LON = float(os.environ.get("FIELDANT_LOAD_LON", "110.3238"))
BY_PATH = bool(os.environ.get("FIELDANT_LOAD_BY_PATH"))  # name reads by path (to diagnose)
_batch = itertools.count()


class Dashboard(FastHttpUser):
    """A dashboard open on the field: one read a second, cycling through the page's reads."""

    fixed_count = int(os.environ.get("FIELDANT_LOAD_READERS", "50"))
    wait_time = constant_pacing(1.0)
    paths = (
        "/api/fields",
        f"/api/fields/{FIELD}",
        f"/api/fields/{FIELD}/plans",
        f"/api/plans/{PLAN}",
        f"/api/fields/{FIELD}/readings/latest",
        f"/api/fields/{FIELD}/readings?limit=100",
        "/api/rover",
    )

    def on_start(self) -> None:
        # Dashboards opened at different moments: not all 50 reading in the same instant,
        # nor all the same read in the same second (each starts at its own point of the
        # cycle; in step, the 50 read the 265 KB plan in one second out of seven).
        gevent.sleep(random.random())
        start = random.randrange(len(self.paths))
        self._next = itertools.islice(itertools.cycle(self.paths), start, None)

    @task
    def read(self) -> None:
        path = next(self._next)
        self.client.get(path, name=path if BY_PATH else "read")


class Sensor(HttpUser):
    """A probe gateway uploading a CSV of readings every 5 s (``ROWS`` rows, new times)."""

    fixed_count = int(os.environ.get("FIELDANT_LOAD_UPLOADERS", "20"))
    wait_time = constant_pacing(5.0)

    @task
    def upload(self) -> None:
        batch = next(_batch)
        t0 = datetime(2026, 6, 1, tzinfo=UTC) + timedelta(hours=batch)
        lines = ["sensor_id,measured_at,lat,lon,value,kind"]
        for k in range(ROWS):
            at = (t0 + timedelta(seconds=k)).isoformat()
            lat, lon = LAT - (k % 10 + 0.5) * 1e-5, LON + ((k // 10) % 10 + 0.5) * 1e-5
            lines.append(f"load-{batch},{at},{lat:.7f},{lon:.7f},0.{k % 9 + 1},drought")
        with self.client.post(
            f"/api/fields/{FIELD}/readings/csv",
            files={"file": (f"batch{batch}.csv", "\n".join(lines).encode(), "text/csv")},
            headers={"Authorization": f"Bearer {TOKEN}"},
            name="upload",
            catch_response=True,
        ) as r:
            if r.status_code != 201:
                r.failure(f"{r.status_code}: {r.text[:200]}")
