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
import time
from datetime import UTC, datetime, timedelta

import gevent
from locust import FastHttpUser, HttpUser, task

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
        # Dashboards opened at different moments: each reads at its own instant of the
        # second, and starts at its own point of the cycle. With locust's
        # constant_pacing and a random first sleep, the server saw 93 % of the reads
        # arrive in the same 100 ms of every second (85 % less than 2 ms apart).
        self._phase = random.random()
        start = random.randrange(len(self.paths))
        self._next = itertools.islice(itertools.cycle(self.paths), start, None)
        gevent.sleep(self.wait_time())  # the first read too

    def wait_time(self) -> float:
        """Until this dashboard's next instant (its phase, once a second)."""
        return (self._phase - time.time()) % 1.0 or 1.0

    @task
    def read(self) -> None:
        path = next(self._next)
        self.client.get(path, name=path if BY_PATH else "read")


class Sensor(HttpUser):
    """A probe gateway uploading a CSV of readings every 5 s (``ROWS`` rows, new times)."""

    fixed_count = int(os.environ.get("FIELDANT_LOAD_UPLOADERS", "20"))

    def on_start(self) -> None:
        self._phase = 5.0 * random.random()  # gateways do not all upload at once
        gevent.sleep(self.wait_time())

    def wait_time(self) -> float:
        """Until this gateway's next instant (its phase, every 5 s)."""
        return (self._phase - time.time()) % 5.0 or 5.0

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
