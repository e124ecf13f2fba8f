"""Load on a real `fieldant serve`: farm-office traffic from locust, plans and followers.

Not a test: the measurement behind issue 9's numbers (``tests/e2e/test_load.py`` runs a
short one and checks nothing fails). It starts ``fieldant serve`` on loopback (2 job
workers, no rover), seeds the bundled farm with a finished plan, then measures two phases
of ``--seconds`` each with locust (``tests/load/locustfile.py``):

* ``quiet``: ``--readers`` dashboards, one read a second each, and ``--uploaders``
  sensors uploading a CSV of 200 readings every 5 s; no plan running;
* ``busy``: the same, and two plans running (one per job worker; another as one ends)
  and ``--followers`` clients following their event streams.

It prints one row per phase and kind of request (count, failures, throughput, p50, p95,
p99, max; ``probe`` is one more client's heaviest reads timed here, see `Probe`), the
followers' events and errors, and checks that every reading a 201 said was stored is in
the database::

    python -m tests.load.run                 # 50 readers, 20 uploaders, 20 followers, 60 s
    python -m tests.load.run --seconds 10 --readers 10 --uploaders 4 --followers 4
    python -m tests.load.run --by-path       # and the probe's times per path
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx

from planner import load_map
from tests.server import ROOT, Server, free_port

LOCUSTFILE = Path(__file__).with_name("locustfile.py")
FARM = load_map(ROOT / "planner" / "maps" / "farm.txt")
ENDS = {"start": list(FARM.start or (0, 0)), "target": list(FARM.target or (0, 0))}
# A plan that keeps one job worker busy for well over a minute on the farm.
LONG_PLAN = {**ENDS, "rounds": 5, "colony": {"ants": 500, "iterations": 1000}}


class Planners:
    """Keeps ``n`` plans running on the field: a plan that ends is followed by another
    (a long plan's colony may converge and end early, leaving the server unloaded)."""

    def __init__(self, api: httpx.Client, field_id: int, n: int = 2) -> None:
        self.api, self.field_id = api, field_id
        self.lock = threading.Lock()
        self.jobs = [self._submit() for _ in range(n)]
        self.ended: list[dict[str, Any]] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _submit(self) -> int:
        url = f"/api/fields/{self.field_id}/plans"
        return int(self.api.post(url, json=LONG_PLAN).json()["job"]["id"])

    def current(self, slot: int) -> int:
        with self.lock:
            return self.jobs[slot % len(self.jobs)]

    def _run(self) -> None:
        while not self.stop.wait(0.5):
            for slot, job in enumerate(list(self.jobs)):
                state = self.api.get(f"/api/jobs/{job}").json()
                if state["state"] in ("done", "failed", "cancelled"):
                    self.ended.append(state)
                    with self.lock:
                        self.jobs[slot] = self._submit()

    def __enter__(self) -> Planners:
        self.thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop.set()
        self.thread.join(timeout=40)
        for job in self.jobs:
            self.api.post(f"/api/jobs/{job}/cancel")


class Followers:
    """Clients following the running plans' event streams, each to its end and on to the
    next plan, counting events and errors."""

    def __init__(self, url: str, planners: Planners, n: int) -> None:
        self.url, self.planners = url, planners
        self.events = self.errors = 0
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.threads = [
            threading.Thread(target=self._run, args=(k,), daemon=True) for k in range(n)
        ]

    def _run(self, slot: int) -> None:
        while not self.stop.is_set():
            try:
                self._follow(self.planners.current(slot))
            except (httpx.HTTPError, RuntimeError):
                with self.lock:
                    self.errors += 1
                return

    def _follow(self, job: int) -> None:
        with httpx.Client(base_url=self.url, timeout=30) as c:
            with c.stream("GET", f"/api/jobs/{job}/events") as r:
                if r.status_code != 200:
                    raise RuntimeError(r.status_code)
                for line in r.iter_lines():
                    if line.startswith("event:"):
                        with self.lock:
                            self.events += 1
                    if self.stop.is_set():
                        return

    def __enter__(self) -> Followers:
        for t in self.threads:
            t.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop.set()
        for t in self.threads:
            t.join(timeout=40)


class Probe:
    """One more client reading the dashboard's heaviest reads in turn every 0.1 s, timed
    in this process: locust's own times on these 2-core machines carry tens of
    milliseconds of its own scheduling (5 users: 20-50 ms where this probe saw 5 ms).
    It also keeps the server's own time of each read (its ``Server-Timing`` header)."""

    def __init__(self, url: str, paths: list[str]) -> None:
        self.url, self.paths = url, paths
        self.times: list[float] = []
        self.by_path: dict[str, list[float]] = {path: [] for path in paths}
        self.server: list[float] = []
        self.failed = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        with httpx.Client(base_url=self.url, timeout=30) as c:
            for path in itertools.cycle(self.paths):
                if self.stop.wait(0.1):
                    return
                began = time.perf_counter()
                try:
                    response = c.get(path)
                    ok = response.status_code == 200
                    timing = response.headers.get("server-timing", "dur=nan")
                    self.server.append(float(timing.split("dur=")[1]) / 1000)
                except httpx.HTTPError:
                    ok = False
                self.times.append(time.perf_counter() - began)
                self.by_path[path].append(self.times[-1])
                self.failed += not ok

    def row(self, phase: str, seconds: int, path: str | None = None) -> dict[str, Any]:
        """Percentiles over every probe (or over one ``path``'s, or ``path="server"``:
        the server's own time of every probe)."""
        if path == "server":
            times = self.server
        else:
            times = self.times if path is None else self.by_path[path]
        t = sorted(times) or [0.0]

        def q(f: float) -> float:
            return round(t[min(int(f * len(t)), len(t) - 1)] * 1000, 1)

        return {
            "phase": phase,
            "request": "probe" if path is None else f"probe {path}",
            "count": len(times),
            "failed": self.failed if path is None else 0,
            "per_s": round(len(times) / seconds, 1),
            "p50_ms": q(0.5),
            "p95_ms": q(0.95),
            "p99_ms": q(0.99),
            "max_ms": round(t[-1] * 1000),
        }

    def rows(self, phase: str, seconds: int, by_path: bool) -> list[dict[str, Any]]:
        paths = ["server", *self.by_path] if by_path else ["server"]
        return [self.row(phase, seconds)] + [self.row(phase, seconds, p) for p in paths]

    def __enter__(self) -> Probe:
        self.thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop.set()
        self.thread.join(timeout=40)


def locust(server: Server, env: dict[str, str], users: int, seconds: int, out: Path) -> None:
    prefix = out / "locust"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "locust",
            "-f",
            str(LOCUSTFILE),
            "--headless",
            "--only-summary",
            "-u",
            str(users),
            "-r",
            str(users),
            "-t",
            f"{seconds}s",
            "--host",
            server.url,
            "--csv",
            str(prefix),
            "--exit-code-on-error",
            "0",
        ],
        cwd=ROOT,
        env={**os.environ, **env},
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def rows(out: Path, seconds: int) -> list[dict[str, Any]]:
    with (out / "locust_stats.csv").open() as f:
        stats = [r for r in csv.DictReader(f) if r["Name"] in ("read", "upload")]
    return [
        {
            "request": r["Name"],
            "count": int(r["Request Count"]),
            "failed": int(r["Failure Count"]),
            "per_s": round(int(r["Request Count"]) / seconds, 1),
            "p50_ms": float(r["50%"]),
            "p95_ms": float(r["95%"]),
            "p99_ms": float(r["99%"]),
            "max_ms": round(float(r["Max Response Time"])),
        }
        for r in stats
    ]


def seed(api: httpx.Client) -> tuple[dict[str, Any], dict[str, Any]]:
    farm = (ROOT / "planner" / "maps" / "farm.txt").read_text().splitlines()
    field = api.post(
        "/api/fields", json={"name": "load", "grid": farm, "lat": 20.0586, "lon": 110.3238}
    ).json()
    plan = api.post(f"/api/fields/{field['id']}/plans", json={**ENDS, "rounds": 2}).json()
    deadline = time.monotonic() + 300
    while api.get(f"/api/jobs/{plan['job']['id']}").json()["state"] != "done":
        if time.monotonic() > deadline:
            raise SystemExit("the seed plan did not finish in 300 s")
        time.sleep(0.5)
    return field, plan


def measure(
    seconds: int, readers: int, uploaders: int, followers: int, by_path: bool = False
) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="fieldant-load-") as tmp:
        work = Path(tmp)
        server = Server(work / "data", free_port(), FIELDANT_WORKERS="2", FIELDANT_ROVER_URL="")
        server.start()
        try:
            with server.client() as api:
                field, plan = seed(api)
                token = (server.data_dir / "api-token").read_text().strip()
                env = {
                    "FIELDANT_LOAD_FIELD": str(field["id"]),
                    "FIELDANT_LOAD_PLAN": str(plan["id"]),
                    "FIELDANT_LOAD_TOKEN": token,
                    "FIELDANT_LOAD_LAT": str(field["lat"]),
                    "FIELDANT_LOAD_LON": str(field["lon"]),
                }
                heavy = [
                    f"/api/plans/{plan['id']}",
                    f"/api/fields/{field['id']}/plans",
                    f"/api/fields/{field['id']}/readings/latest",
                    "/api/fields",
                ]
                before = api.get(f"/api/fields/{field['id']}/readings?limit=1").json()["total"]
                quiet = work / "quiet"
                quiet.mkdir()
                with Probe(server.url, heavy) as probe:
                    locust(
                        server,
                        {
                            **env,
                            "FIELDANT_LOAD_READERS": str(readers),
                            "FIELDANT_LOAD_UPLOADERS": str(uploaders),
                        },
                        readers + uploaders,
                        seconds,
                        quiet,
                    )
                quiet_rows = rows(quiet, seconds)
                out += [{"phase": "quiet", **r} for r in quiet_rows]
                out += probe.rows("quiet", seconds, by_path)
                busy = work / "busy"
                busy.mkdir()
                with (
                    Planners(api, field["id"]) as planners,
                    Followers(server.url, planners, followers) as crowd,
                    Probe(server.url, heavy) as probe,
                ):
                    locust(
                        server,
                        {
                            **env,
                            "FIELDANT_LOAD_READERS": str(readers),
                            "FIELDANT_LOAD_UPLOADERS": str(uploaders),
                        },
                        readers + uploaders,
                        seconds,
                        busy,
                    )
                states = [j["state"] for j in planners.ended]
                errors = [j["error"] for j in planners.ended if j.get("error")]
                busy_rows = rows(busy, seconds)
                after = api.get(f"/api/fields/{field['id']}/readings?limit=1").json()["total"]
                uploads = [r for r in quiet_rows + busy_rows if r["request"] == "upload"]
                uploaded = sum(r["count"] - r["failed"] for r in uploads)
                out += [{"phase": "busy", **r} for r in busy_rows]
                out += probe.rows("busy", seconds, by_path)
                out.append(
                    {
                        "phase": "busy",
                        "request": "follow",
                        "count": followers,
                        "failed": crowd.errors,
                        "events": crowd.events,
                        "plans_ended": len(states),
                        "plans_done": states.count("done"),
                        "job_errors": errors,
                        "readings_stored": after - before,
                        "readings_acknowledged": uploaded * 200,
                    }
                )
        finally:
            server.stop()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=int, default=60)
    parser.add_argument("--readers", type=int, default=50)
    parser.add_argument("--uploaders", type=int, default=20)
    parser.add_argument("--followers", type=int, default=20)
    parser.add_argument("--json", action="store_true", help="print JSON rows")
    parser.add_argument("--by-path", action="store_true", help="the probe's times per path too")
    args = parser.parse_args()
    result = measure(args.seconds, args.readers, args.uploaders, args.followers, args.by_path)
    if args.json:
        print(json.dumps(result))
        return
    print("| phase | request | count | failed | per s | p50 ms | p95 ms | p99 ms | max ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in result:
        if r["request"] == "follow":
            continue
        print(
            f"| {r['phase']} | {r['request']} | {r['count']} | {r['failed']} | {r['per_s']} "
            f"| {r['p50_ms']:g} | {r['p95_ms']:g} | {r['p99_ms']:g} | {r['max_ms']} |"
        )
    follow = result[-1]
    print(
        f"followers: {follow['count']}, {follow['events']} events, {follow['failed']} errors; "
        f"plans ended meanwhile (2 kept running): {follow['plans_ended']}, "
        f"{follow['plans_done']} done {follow['job_errors'] or ''}; readings "
        f"stored {follow['readings_stored']} of {follow['readings_acknowledged']} acknowledged"
    )


if __name__ == "__main__":
    main()
