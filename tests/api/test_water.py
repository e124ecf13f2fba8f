"""The water report: per cruise, per cell and in all, over a date range; CSV too."""

import csv
import io

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.waiting import wait_job

from .helpers import FARM, make_field, small_plan


def test_the_water_report_adds_up_the_cruises_of_a_range(client: TestClient) -> None:
    f = make_field(client)
    plan = client.post(f"/api/fields/{f['id']}/plans", json=small_plan(rounds=2)).json()
    wait_job(client, plan["job"]["id"])
    first = client.post(f"/api/plans/{plan['id']}/rounds/1/simulate").json()
    second = client.post(f"/api/plans/{plan['id']}/rounds/2/simulate").json()
    report = client.get(f"/api/fields/{f['id']}/water").json()
    assert [c["cruise_id"] for c in report["cruises"]] == [first["id"], second["id"]]
    assert [c["litres"] for c in report["cruises"]] == pytest.approx(
        [first["litres"], second["litres"]], abs=1e-3
    )
    cells = np.array(report["litres_per_cell"])
    assert cells.shape == (len(FARM), len(FARM[0]))
    assert cells.sum() == pytest.approx(report["total_litres"], abs=1e-2)
    assert report["total_litres"] == pytest.approx(first["litres"] + second["litres"], abs=1e-2)
    crop = sum(row.count("c") for row in FARM)
    assert report["uniform_litres"] == 2 * crop * 1.0  # the full-dose reference
    # Against the farmer's schedule: the day's crop ET on every crop cell (no weather
    # sent: the ET that dries the field's soil by its dry rate a day), here one day.
    assert report["farmer_days"] == 1
    et0 = f["dry_rate_per_day"] * f["taw_mm"] / f["crop_kc"]
    assert report["farmer_litres"] == pytest.approx(f["crop_kc"] * et0 * crop, rel=1e-3)
    assert report["water_saved"] == pytest.approx(
        1 - report["total_litres"] / report["farmer_litres"], abs=1e-4
    )
    # Rain that day covers the crop's use: the farmer would have given nothing.
    today = report["cruises"][0]["ended_at"][:10]
    rain = {"days": [{"day": today, "et0_mm": et0, "rain_mm": 5.0}]}
    assert client.post(f"/api/fields/{f['id']}/weather", json=rain).status_code == 201
    wet = client.get(f"/api/fields/{f['id']}/water").json()
    assert wet["farmer_litres"] == 0 and wet["water_saved"] is None
    # Water lands only where a cruise watered.
    watered = {tuple(x) for x in first["irrigated"]} | {tuple(x) for x in second["irrigated"]}
    assert {tuple(x) for x in np.argwhere(cells > 0)} <= watered
    assert 0 < report["dry_cells_served"] <= report["dry_cells"] <= crop
    assert report["dry_share_served"] == pytest.approx(
        report["dry_cells_served"] / report["dry_cells"], abs=1e-6
    )
    later = client.get(
        f"/api/fields/{f['id']}/water", params={"since": report["cruises"][1]["ended_at"]}
    ).json()
    assert [c["cruise_id"] for c in later["cruises"]] == [second["id"]]
    text = client.get(f"/api/fields/{f['id']}/water.csv")
    assert text.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(text.text)))
    assert rows[0][0] == "cruise_id" and [r[0] for r in rows[1:]] == [
        str(first["id"]),
        str(second["id"]),
        "total",
    ]
    assert float(rows[-1][4]) == pytest.approx(report["total_litres"])


def test_a_field_without_cruises_has_an_empty_report_and_bad_ranges_are_refused(
    client: TestClient,
) -> None:
    f = make_field(client)
    empty = client.get(f"/api/fields/{f['id']}/water").json()
    assert empty["cruises"] == [] and empty["total_litres"] == 0 and empty["water_saved"] is None
    bad = client.get(f"/api/fields/{f['id']}/water", params={"since": "last week"})
    assert bad.status_code == 422 and "since" in bad.text
    assert client.get("/api/fields/999/water").status_code == 404
