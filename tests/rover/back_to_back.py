"""Cruises back to back on the bundled farm, each from wherever the rover ended.

Not a test: the measurement behind issue 21's closing note ("no 'turn the rover by
hand'"). It runs `fieldant serve` and `fieldant sim-rover` (10x clock), then

* ``--plans N``: N plans in a row, each from the rover's cell to a crop cell drawn from
  the seed, uploaded, started and driven to the end;
* ``--campaign N``: one campaign of N cruises whose ends the rover chooses;

and prints, as JSON, how each ended and how often the rover backed out first::

    python -m tests.rover.back_to_back --plans 10 --campaign 10
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from planner import GeoReference
from planner.maps import bundled_map
from tests.rovers import ENV, rover_args, sim_rover
from tests.server import Server, free_port, free_udp_port
from tests.waiting import wait_for

LAT0, LON0 = 20.0, 110.0


def ended(api: httpx.Client, mission_id: int) -> dict[str, Any] | None:
    m = api.get(f"/api/missions/{mission_id}").json()
    return m if m["state"] not in ("uploaded", "running") else None  # type: ignore[no-any-return]


def run(plans: int, cruises: int, seed: int, work: Path) -> dict[str, Any]:
    farm = bundled_map("farm")
    rows = farm.to_text().replace("S", "c").replace("T", "c").splitlines()
    (work / "farm.txt").write_text("\n".join(rows) + "\n")
    georef = GeoReference(LAT0, LON0, 1.0)
    assert farm.start is not None
    lat, lon = georef.cell_to_latlon([farm.start[0]], [farm.start[1]])
    port = free_udp_port()
    env = {**ENV, "FIELDANT_REFILL_SECONDS": "60", "FIELDANT_PUMP_L_PER_S": "0.2"}
    server = Server(work, free_port(), FIELDANT_ROVER_URL=f"udpin://127.0.0.1:{port}", **env)
    server.start()
    rng = np.random.default_rng(seed)
    crop = np.argwhere(farm.crop)
    out: dict[str, Any] = {"plans": [], "campaign": None}
    try:
        args = rover_args(work, home=f"{lat[0]},{lon[0]}")
        with server.client() as api, sim_rover(*args, speedup=10, port=port):
            field = api.post(
                "/api/fields", json={"name": "farm", "grid": rows, "lat": LAT0, "lon": LON0}
            ).json()
            wait_for(lambda: api.get("/api/rover").json()["heading"] is not None, 30, "rover")
            for _ in range(plans):
                s = api.get("/api/rover").json()
                r, c = georef.latlon_to_cell([s["lat"]], [s["lon"]])
                here = [int(r[0]), int(c[0])]
                target = [int(v) for v in crop[rng.integers(len(crop))]]
                body = {"start": here, "target": target, "colony": {"ants": 30, "iterations": 30}}
                made = api.post(f"/api/fields/{field['id']}/plans", json=body)
                row: dict[str, Any] = {"from": here, "to": target}
                if made.status_code != 202:
                    row["refused"] = made.json()["detail"]
                    out["plans"].append(row)
                    continue
                plan = made.json()
                wait_for(
                    lambda p=plan: (
                        api.get(f"/api/jobs/{p['job']['id']}").json()["state"] in ("done", "failed")
                    ),
                    300,
                    "plan",
                )
                before = len(server.log.read_text().split("backing the rover out")) - 1
                up = api.post(f"/api/plans/{plan['id']}/rounds/1/mission")
                row["backed_out"] = (
                    len(server.log.read_text().split("backing the rover out")) - 1 > before
                )
                if up.status_code != 201:
                    row["upload"] = up.json()["detail"]
                    out["plans"].append(row)
                    continue
                mission = up.json()
                api.post(f"/api/missions/{mission['id']}/start")
                done = wait_for(lambda m=mission: ended(api, m["id"]), 600, "mission")
                row.update(state=done["state"], reason=done["reason"])
                out["plans"].append(row)
            if cruises:
                made = api.post(
                    f"/api/fields/{field['id']}/campaigns",
                    json={"cruises": cruises, "plan": {"colony": {"ants": 30, "iterations": 30}}},
                ).json()
                done = wait_for(
                    lambda: (
                        (c := api.get(f"/api/campaigns/{made['id']}").json())["state"] != "running"
                        and c
                    ),
                    3600,
                    "campaign",
                    every=1.0,
                )
                out["campaign"] = {
                    "state": done["state"],
                    "done": done["done"],
                    "error": done["error"],
                    "missions": len(done["mission_ids"]),
                }
            log = server.log.read_text()
            out["backed_out"] = log.count("backing the rover out")
            out["turn_by_hand"] = log.count("turn the rover by hand")
    finally:
        server.stop()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plans", type=int, default=10)
    ap.add_argument("--campaign", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="fieldant-back-to-back-") as tmp:
        print(json.dumps(run(args.plans, args.campaign, args.seed, Path(tmp))), flush=True)


if __name__ == "__main__":
    main()
