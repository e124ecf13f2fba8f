"""The water balance through the API: the field's soil, weather, water by hand, the
balance that counts the water given, and the irrigation day it leads to."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
from fastapi.testclient import TestClient

from tests.waiting import wait_job

from .helpers import make_field
from .test_readings import reading

TODAY = datetime.now(UTC).date()


def day(offset: int) -> str:
    return (TODAY + timedelta(days=offset)).isoformat()


def at(offset: int, hour: int = 7) -> str:
    return f"{day(offset)}T{hour:02d}:00:00Z"


def test_a_fields_soil_is_fao56s_and_the_root_zone_follows_the_root_depth(
    client: TestClient,
) -> None:
    f = make_field(client, field_capacity=30.0, wilting_point=15.0, root_depth_m=0.5)
    assert f["taw_mm"] == pytest.approx(75.0)  # 1000 x (0.30 - 0.15) x 0.5 mm
    assert (f["crop_kc"], f["stress_p"], f["irrigation_efficiency"]) == (1.0, 0.5, 1.0)
    moved = client.patch(f"/api/fields/{f['id']}", json={"wilting_point": 20.0}).json()
    assert moved["taw_mm"] == pytest.approx(50.0) and moved["revision"] == f["revision"] + 1
    given = client.patch(f"/api/fields/{f['id']}", json={"taw_mm": 2.0}).json()
    assert given["taw_mm"] == 2.0 and given["root_depth_m"] is None
    bad = client.patch(f"/api/fields/{f['id']}", json={"stress_p": 1.5})
    assert bad.status_code == 422 and "stress_p" in bad.text
    assert client.get(f"/api/fields/{f['id']}").json()["taw_mm"] == 2.0  # nothing lost


def test_weather_days_by_json_and_csv_with_penman_monteith_where_the_station_measured(
    client: TestClient,
) -> None:
    f = make_field(client)
    url = f"/api/fields/{f['id']}/weather"
    summer = {"tmin_c": 14.0, "tmax_c": 30.0, "rh_mean": 45.0, "wind_m_s": 2.5, "solar_mj_m2": 26}
    cool = {"tmin_c": 8.0, "tmax_c": 15.0, "rh_mean": 85.0, "wind_m_s": 1.0, "solar_mj_m2": 8}
    body = {
        "days": [
            {"day": day(-3), "et0_mm": 4.2, "rain_mm": 1.5},
            {"day": day(-2), **summer},
            {"day": day(-1), **cool, "rain_mm": 6.0},
        ]
    }
    stored = client.post(url, json=body)
    assert stored.status_code == 201, stored.text
    assert stored.json()["stored"] == 3
    days = client.get(url).json()
    assert [d["et0_source"] for d in days] == ["given", "penman-monteith", "penman-monteith"]
    assert days[0]["et0_mm"] == 4.2 and days[0]["rain_mm"] == 1.5
    # A hot, dry, sunny day evaporates several times what a cool, humid, dull one does.
    assert 4.0 < days[1]["et0_mm"] < 9.0 and 0.3 < days[2]["et0_mm"] < 2.0
    # A CSV: the same day again replaces it; a bad line is named and nothing is stored.
    good = f"day,rain_mm,et0_mm\n{day(-3)},0,3.0\n{day(-4)},2.5,3.5\n".encode()
    up = client.post(f"{url}/csv", files={"file": ("station.csv", good, "text/csv")})
    assert up.status_code == 201 and up.json()["stored"] == 2
    days = client.get(url).json()
    assert [(d["day"], d["et0_mm"]) for d in days[:2]] == [(day(-4), 3.5), (day(-3), 3.0)]
    bad = f"day,rain_mm,et0_mm\n{day(-6)},0,3\nyesterday,0,3\n{day(-5)},-1,3\n{day(-7)},0,\n"
    refused = client.post(f"{url}/csv", files={"file": ("s.csv", bad.encode(), "text/csv")})
    assert refused.status_code == 422
    detail = refused.json()["detail"]
    assert "line 3" in detail and "line 4" in detail and "line 5" in detail
    assert "line 2" not in detail
    assert len(client.get(url).json()) == 4  # nothing of the bad file stored


def test_the_balance_counts_the_crops_use_the_rain_and_the_water_given_by_hand(
    client: TestClient,
) -> None:
    f = make_field(client, grid=["cccccccccc"] * 4, dry_rate_per_day=0.05)
    fid = f["id"]
    # A probe read the corner cell 0.3 four mornings ago; nothing since.
    readings = [reading(f, 0, 0, 0.3, at=at(-4), sensor="probe-1")]
    assert client.post(f"/api/fields/{fid}/readings", json={"readings": readings}).is_success
    before = client.get(f"/api/fields/{fid}/balance").json()
    assert before["days"] == 4 and before["since"] == day(-4)
    assert before["taw_mm"] == 1.0 and before["crop_cells"] == 40
    # Four days of the field's dry rate (0.05 a day, no weather sent) since the reading.
    assert before["drought"][0][0] == pytest.approx(0.3 + 4 * 0.05, abs=0.05)
    assert before["sd"][0][0] < before["sd"][3][9]  # the read cell is known best
    # 0.2 L by hand on that cell yesterday (1 m2, 1 mm of available water): 0.2 wetter.
    hand = {"cells": [[0, 0]], "litres_per_cell": 0.2, "given_at": at(-1, 18)}
    assert client.post(f"/api/fields/{fid}/hand-water", json=hand).status_code == 201
    watered = client.get(f"/api/fields/{fid}/balance").json()
    assert watered["drought"][0][0] == pytest.approx(before["drought"][0][0] - 0.2, abs=0.02)
    # A far cell hardly moves (the estimate couples cells a little through their correlation).
    assert watered["drought"][3][9] == pytest.approx(before["drought"][3][9], abs=5e-3)
    # 5 mm of rain two days ago refills every cell to field capacity that day.
    rain = {"days": [{"day": day(-2), "et0_mm": 0.0, "rain_mm": 5.0}]}
    assert client.post(f"/api/fields/{fid}/weather", json=rain).status_code == 201
    rained = client.get(f"/api/fields/{fid}/balance").json()
    assert rained["drought"][3][9] == pytest.approx(0.05, abs=0.03)  # one dry day since
    refused = client.post(
        f"/api/fields/{fid}/hand-water", json={**hand, "cells": [[0, 0], [9, 9]]}
    )
    assert refused.status_code == 422 and "(9, 9)" in refused.json()["detail"]
    assert len(client.get(f"/api/fields/{fid}/hand-water").json()) == 1


GRID = [
    "S.cccccccccccccccccc",
    "..cccccccccccccccccc",
    "..cccccccccccccccccc",
    "..ccccccccccccc###cc",
    "..ccccccccccccc#c#cc",
    "..ccccccccccccc###cc",
    "..cccccccccccccccccc",
    "..cccccccccccccccccc",
]


def test_an_irrigation_day_waters_the_cells_the_balance_says_and_names_the_rest(
    client: TestClient,
) -> None:
    """This morning's probes: the west block and the walled-in cell are dry, the rest
    wet. The day waters the dry cells it can reach from the field's S, and names the
    walled-in one out of reach; the wet get nothing."""
    f = make_field(client, grid=GRID)
    fid = f["id"]
    probes = [
        reading(f, r, c, 0.55 if (c < 8 or (r, c) == (4, 16)) else 0.05, at=at(0, 6),
                sensor=f"p{r}-{c}")
        for r in range(8)
        for c in range(2, 20)
        if GRID[r][c] == "c"
    ]
    assert client.post(f"/api/fields/{fid}/readings", json={"readings": probes}).is_success
    plan = client.post(f"/api/fields/{fid}/irrigation-day", json={"ants": 20, "iterations": 10})
    assert plan.status_code == 200, plan.text
    got = plan.json()
    assert got["start"] == [0, 0] and got["cruises"][0]["start"] == [0, 0]  # the field's S
    assert got["out_of_reach"] == [[4, 16]]
    watered = {tuple(w["cell"]) for w in got["watered"]}
    dry = {(r, c) for r in range(8) for c in range(2, 8)}
    assert watered == dry and got["out_of_time"] == [] and got["needy"] == len(dry) + 1
    # Each dry cell back to 0.35 (the day's refill target): about 0.2 L on 1 m2 of 1 mm.
    assert all(w["litres"] == pytest.approx(w["drought"] - 0.35, abs=0.02) for w in got["watered"])
    assert got["litres"] == pytest.approx(sum(w["litres"] for w in got["watered"]), abs=1e-2)
    assert got["litres"] == pytest.approx(sum(c["litres"] for c in got["cruises"]), abs=1e-2)
    assert got["seconds"] > 0 and all(c["metres"] > 0 for c in got["cruises"])
    short = client.post(
        f"/api/fields/{fid}/irrigation-day",
        json={"ants": 20, "iterations": 10, "working_minutes": 0.1},
    ).json()
    assert short["cruises"] == [] and len(short["out_of_time"]) == len(dry)
    bad = client.post(f"/api/fields/{fid}/irrigation-day", json={"start": [3, 16]})
    assert bad.status_code == 422 and "start (3, 16)" in bad.json()["detail"]


def test_a_plan_dosed_from_the_balance_waters_only_the_needy_crop_and_refills_it(
    client: TestClient,
) -> None:
    """The same morning, a plan from S across the whole field: dosed from readings it
    waters every dry cell with its estimate's litres; dosed from the balance, only the
    crop the balance says needs water, each brought back to 0.35."""
    f = make_field(client, grid=GRID)
    fid = f["id"]
    probes = [
        reading(f, r, c, 0.55 if c < 8 else 0.05, at=at(0, 6), sensor=f"p{r}-{c}")
        for r in range(8)
        for c in range(2, 20)
        if GRID[r][c] == "c"
    ]
    assert client.post(f"/api/fields/{fid}/readings", json={"readings": probes}).is_success
    body = {"target": [7, 19], "seed": 3, "colony": {"ants": 20, "iterations": 10}}
    done = {}
    for dose_from in ("readings", "balance"):
        posted = client.post(f"/api/fields/{fid}/plans", json={**body, "dose_from": dose_from})
        assert posted.status_code == 202, posted.text
        assert wait_job(client, posted.json()["job"]["id"])["state"] == "done"
        done[dose_from] = client.get(f"/api/plans/{posted.json()['id']}").json()
    balance = done["balance"]
    assert balance["params"]["dose_from"] == "balance"
    got = balance["results"][0]
    watered = {(w["row"], w["col"]): w["litres"] for w in got["watered"]}
    assert watered and all(c < 8 for _, c in watered)  # the wet east gets nothing
    assert all(v == pytest.approx(0.55 - 0.35, abs=0.03) for v in watered.values())
    assert got["litres"] == pytest.approx(sum(watered.values()), abs=0.01)
    by_readings = done["readings"]["results"][0]
    assert by_readings["watered"] and by_readings["litres"] > 1.5 * got["litres"]
