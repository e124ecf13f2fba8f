"""The dashboard in headless Chromium: from a map on disk to a rover driving the cruise."""

from __future__ import annotations

import re
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from planner import GeoReference
from tests.data import FARM, FARM_TARGET
from tests.waiting import wait_job

from .conftest import FIELD_LAT, FIELD_LON, START, TOKEN, shot

pytestmark = pytest.mark.slow

TARGET = FARM_TARGET
ROUTE_RGB = (214, 19, 155)


CELL_ON_SCREEN = """([r, c]) => {
  const m = window.fieldantMap, rect = m.canvas.getBoundingClientRect();
  const [x, y] = m.cellCenter(r, c);
  const sx = rect.width / m.canvas.width, sy = rect.height / m.canvas.height;
  return [rect.left + x * sx, rect.top + y * sy];
}"""
PIXEL = """([r, c]) => {
  const m = window.fieldantMap, [x, y] = m.cellCenter(r, c);
  return Array.from(m.ctx.getImageData(Math.round(x), Math.round(y), 1, 1).data.slice(0, 3));
}"""

PIXEL_BESIDE_CENTRE = """([r, c]) => {
  const m = window.fieldantMap, [x, y] = m.cellCenter(r, c), s = m.view.scale;
  const at = [Math.round(x + 0.47 * s), Math.round(y + 0.2 * s)];  // off any route line
  return Array.from(m.ctx.getImageData(at[0], at[1], 1, 1).data.slice(0, 3));
}"""


# Whether an element is wholly inside the window (the page's own scrolling included).
# Seen, not merely inside the window: each corner of the element is on screen and shows
# the element itself, not something drawn over it (a sticky panel, a dialog).
IN_VIEW = """(id) => {
  const el = document.getElementById(id), r = el.getBoundingClientRect();
  if (r.top < 0 || r.left < 0 || r.bottom > innerHeight || r.right > innerWidth) return false;
  const corners = [[r.left + 2, r.top + 2], [r.right - 2, r.top + 2],
                   [r.left + 2, r.bottom - 2], [r.right - 2, r.bottom - 2]];
  return corners.every(([x, y]) => el.contains(document.elementFromPoint(x, y)));
}"""


LAYOUT = """() => Object.fromEntries(['map-panel', 'map', 'rover-state'].map((id) => {
  const r = document.getElementById(id).getBoundingClientRect();
  return [id, [Math.round(r.top), Math.round(r.bottom)]];
}).concat([['scroll', document.scrollingElement.scrollTop], ['height', innerHeight]]))"""


def map_and_rover_in_view(page: Any) -> bool:
    """Scrolled to the rover's status as the browser scrolls to anything (an anchor, a
    focused control: ``scrollIntoView``, which keeps clear of the sticky map), is the map
    still in view beside it? Scrolled again if the page was still settling (a panel that
    grew after the first scroll); the layout is printed when it never is."""
    for _ in range(3):
        page.evaluate("document.getElementById('rover-state').scrollIntoView({block: 'center'})")
        if page.evaluate(IN_VIEW, "rover-state") and page.evaluate(IN_VIEW, "map"):
            return True
        page.wait_for_timeout(300)
    print("layout (top, bottom):", page.evaluate(LAYOUT))
    return False


def click_cell(page: Any, r: int, c: int) -> None:
    page.evaluate("window.scrollTo(0, 0)")  # where an operator picks cells: the page's top
    page.locator("#map").scroll_into_view_if_needed()
    x, y = page.evaluate(CELL_ON_SCREEN, [r, c])
    page.mouse.click(x, y)


def pixel(page: Any, r: int, c: int) -> tuple[int, int, int]:
    return tuple(page.evaluate(PIXEL, [r, c]))


def open_upload(page: Any) -> None:
    """The "Add a field" form, which is open only while the server has no field."""
    page.wait_for_selector("#field-list[data-loaded]", state="attached")
    if not page.evaluate("document.getElementById('upload').open"):
        page.click("#upload summary")


def upload_field(page: Any, tmp_path: Path, name: str) -> None:
    path = tmp_path / "plot.txt"
    path.write_text("\n".join(FARM) + "\n")
    open_upload(page)
    page.set_input_files("#upload-file", str(path))
    page.wait_for_selector("#upload-preview canvas")
    page.fill("#upload-form input[name=name]", name)
    page.click("#upload-form button[type=submit]")
    page.wait_for_function(
        f"document.getElementById('field-title').textContent.startsWith({name!r})"
    )


def test_map_to_plan_to_rover_to_recorded_cruise(
    page: Any, stack: dict[str, Any], tmp_path: Path
) -> None:
    page.goto("/")
    upload_field(page, tmp_path, "Browser plot")
    assert f"{len(FARM)}x{len(FARM[0])} cells" in page.text_content("#field-title")
    click_cell(page, *START)
    click_cell(page, *TARGET)
    assert page.input_value("#plan-form input[name=start]") == "0,2"
    assert page.input_value("#plan-form input[name=target]") == "7,15"
    page.click("#plan-form summary")
    page.fill("#plan-form input[name=ants]", "30")
    page.fill("#plan-form input[name=iterations]", "30")
    page.fill("#plan-form input[name=rounds]", "2")
    page.select_option("#plan-form select[name=dose_quantile]", "0.9")
    page.click("#plan-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('job-state').textContent.startsWith('done')", timeout=60_000
    )
    assert page.text_content("#job-state") == "done: 60 of 60 iterations"
    # Progress while it runs: the round, the iteration of all rounds, the round's best and
    # the time left at the pace seen so far (here 30 iterations in 6 s: 0.2 s each).
    running = page.evaluate(
        """async () => (await import('/js/panels/planning.js')).progressText(
             {state: 'running', done: 45, total: 60, best_length: 15.9}, 2,
             {t: performance.now() - 6000, done: 15})"""
    )
    assert running == (
        "running: round 2 of 2, iteration 45 of 60 in all, this round's best 15.9 cells,"
        " about 3 s left"
    )
    page.wait_for_selector("#metrics tr")
    page.wait_for_selector("#convergence canvas")
    field_id = page.evaluate("document.querySelector('#field-list [aria-current=true]').dataset.id")
    plans = httpx.get(f"{stack['url']}/api/fields/{field_id}/plans").json()["items"]
    plan = httpx.get(f"{stack['url']}/api/plans/{plans[-1]['id']}").json()
    assert plan["params"]["estimate"]["dose_quantile"] == 0.9  # watered toward the top
    assert plan["params"]["continuation"] == "none"
    assert "litres on estimated soil" in page.text_content("#metrics")
    # The headline is what the rover will do, refill trips included, as the upload says.
    drive = plan["results"][0]["drive"]
    minutes = max(1, round(drive["seconds"] / 60))
    headline = f"{drive['metres']:.0f} m, about {minutes} min, {drive['litres']:.1f} litres"
    assert headline in page.text_content("#metrics")
    # A round that ends with less room than a turning circle says so; this one has room.
    assert drive["cramped_end"] is False and "room at the end" not in page.text_content("#metrics")
    cramped = page.evaluate(
        """async () => (await import('/js/panels/results.js')).driveRows({refills: 0, drive:
             {metres: 20, seconds: 60, litres: 2, cramped_end: true, end_room_m: 1.42}})"""
    )
    assert cramped[1] == [
        "room at the end",
        "1.4 m, less than a turning circle: the rover may have to be turned by hand before"
        " its next cruise (a target farther from edges and obstacles avoids it)",
    ]
    refills = [w for w in drive["waypoints"] if w["kind"] == "stop" and w["hold_flow"] == 0]
    assert plan["results"][0]["refills"] >= 1 and len(refills) >= 1
    drawn = page.evaluate("window.fieldantMap.layers.drive")
    assert len(drawn["refills"]) == len(refills) and len(drawn["track"]) == len(drive["track"])
    path = plan["results"][0]["path"]
    middle = path[len(path) // 2]
    assert pixel(page, *middle) == ROUTE_RGB  # the route is drawn over the map
    far = next(
        (r, c)
        for r in range(len(FARM))
        for c in range(len(FARM[0]))
        if min(max(abs(r - a), abs(c - b)) for a, b in path) > 2 and FARM[r][c] == "c"
    )
    assert pixel(page, *far) != ROUTE_RGB
    assert page.locator("#round-select option").count() == 2
    assert page.locator("#downloads a").count() == 4
    shot(page, "results")

    page.wait_for_function(
        "document.getElementById('rover-state').textContent.includes('connected (')"
    )
    page.click("#upload-mission")
    page.wait_for_selector("#confirm-upload[open]")
    text = page.text_content("#confirm-text")
    # The dialog says what the mission will do: routed for the rover's real heading, it
    # can differ a little from the plan's headline, and then the dialog says so.
    p = httpx.get(f"{stack['url']}/api/plans/{plan['id']}/rounds/1/mission/preview").json()
    mission = (
        f"{p['distance_m']:.0f} m, about {max(1, round(p['seconds'] / 60))} min, "
        f"{p['litres']:.1f} litres"
    )
    assert "waypoints (" in text and f"stops), {mission}." in text
    assert (mission == headline) == (f"The plan said {headline}:" not in text)
    assert p["litres"] == pytest.approx(drive["litres"], rel=0.05)
    page.click("#confirm-ok")
    page.wait_for_function(
        "document.getElementById('mission-state').textContent.includes('verified')", timeout=20_000
    )
    page.click("#start-mission")
    page.wait_for_function(
        "document.getElementById('rover-state').textContent.includes('MISSION')", timeout=20_000
    )
    # How long the mission has left, from its forecast and progress (stops included).
    page.wait_for_function(
        "/time left\\d+ (s|min)/.test(document.getElementById('rover-state').textContent)",
        timeout=10_000,
    )
    assert " left, pump" in page.text_content("#rover-strip")
    # The map and the rover's status in view together: at 1400x900 on one screen, on a
    # tablet with the map held at the top.
    if page.viewport_size["width"] >= 1100:
        assert page.evaluate("document.scrollingElement.scrollHeight <= innerHeight")
    assert map_and_rover_in_view(page)
    assert page.text_content("#rover-strip").startswith("Rover: #")  # under the map too
    before = page.evaluate("JSON.stringify(window.fieldantMap.layers.rover)")
    page.wait_for_function(
        f"JSON.stringify(window.fieldantMap.layers.rover) !== {before!r}", timeout=10_000
    )
    shot(page, "rover-driving")
    # The marker stands where the server's geo-reference puts the rover's position.
    marker = page.evaluate("window.fieldantMap.layers.rover")
    field = httpx.get(f"{stack['url']}/api/fields").json()["items"][-1]
    georef = GeoReference(field["lat"], field["lon"], field["cell_size"], field["rotation"])
    row, col = georef.latlon_to_grid([marker["lat"]], [marker["lon"]])
    assert abs(marker["row"] - row[0]) < 0.01 and abs(marker["col"] - col[0]) < 0.01, marker
    # A page opened while the mission runs (another tab, a tablet) can stop it, and
    # cannot upload another.
    other = page.context.new_page()
    other.goto("/")
    other.wait_for_selector("#field-list li")
    other.wait_for_function("!document.getElementById('stop-mission').disabled", timeout=10_000)
    assert other.is_disabled("#upload-mission")
    assert "part " in other.text_content("#rover-state")
    other.close()
    page.wait_for_function(
        "document.getElementById('cruise-list').textContent.includes('driven complete')",
        timeout=120_000,
    )
    assert "readings" in page.text_content("#cruise-list")
    page.wait_for_function(
        "document.getElementById('water-report').textContent.includes('in 1 cruise,')"
    )
    href = page.get_attribute("#water-report a", "href")
    assert href is not None and href.endswith("/water.csv")
    water = httpx.get(f"{stack['url']}/api/fields/{field_id}/water").json()
    report = page.text_content("#water-report")
    assert f"{water['total_litres']:.1f} L" in report
    # Against what the farmer would have given, never against a full dose.
    assert f"than the farmer's daily ET replacement ({water['farmer_litres']:.1f} L" in report
    shot(page, "cruise-recorded")


def test_the_map_reads_at_a_glance(page: Any, stack: dict[str, Any], tmp_path: Path) -> None:
    """A legend; roads not in "no-go" red; start and target marks that stand out on crop;
    a click on water or an obstacle refused at once, beside the plan form."""
    page.goto("/")
    upload_field(page, tmp_path, "Legend plot")
    legend = page.text_content("#legend")
    for word in ("crop", "road", "water", "obstacle", "route", "water per cell", "S start"):
        assert word in legend
    road = next((r, c) for r, row in enumerate(FARM) for c, ch in enumerate(row) if ch == "=")
    red, green, blue = pixel(page, *road)
    assert not (red > 180 and green < 100 and blue < 100)  # not red
    crop = pixel(page, *START)
    click_cell(page, 0, 0)  # the river
    assert "is water: the rover cannot drive there" in page.text_content("#plan-error")
    assert page.input_value("#plan-form input[name=start]") == ""
    click_cell(page, 2, 6)  # the shed
    assert "is obstacle" in page.text_content("#plan-error")
    click_cell(page, *START)
    assert page.input_value("#plan-form input[name=start]") == "0,2"
    assert page.text_content("#plan-error") == ""
    marked = pixel(page, *START)
    assert marked != crop and max(abs(a - b) for a, b in zip(marked, crop, strict=True)) > 100
    shot(page, "legend")


@pytest.mark.allow_status(401, 422)
def test_bad_input_shows_the_api_message(page: Any, stack: dict[str, Any], tmp_path: Path) -> None:
    page.goto("/")
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 40)
    open_upload(page)
    page.set_input_files("#upload-file", str(broken))
    page.fill("#upload-form input[name=name]", "broken")
    page.click("#upload-form button[type=submit]")
    page.wait_for_selector("#upload-error:not(:empty)")
    assert "not a readable image" in page.text_content("#upload-error")
    upload_field(page, tmp_path, "Obstacle plot")
    page.fill("#plan-form input[name=start]", "2,6")
    page.fill("#plan-form input[name=target]", "7,15")
    page.click("#plan-form button[type=submit]")
    page.wait_for_selector("#plan-error:not(:empty)")
    assert "start (2, 6) is on obstacle" in page.text_content("#plan-error")
    page.fill("#plan-form input[name=start]", "two")
    page.click("#plan-form button[type=submit]")
    page.wait_for_function("document.getElementById('plan-error').textContent.includes('row,col')")
    page.fill("#token", "wrong")  # a mistyped token is checked, and not saved
    page.click("#token-form button")
    page.wait_for_function(
        "document.getElementById('token-state').textContent.includes('not saved')"
    )
    assert page.evaluate("localStorage.getItem('fieldant-token')") == TOKEN
    page.fill("#token", TOKEN)
    page.click("#token-form button")
    page.wait_for_function("document.getElementById('token-state').textContent.includes('allowed')")
    # A token saved once and since changed on the server: writes are refused in plain words.
    page.evaluate("localStorage.setItem('fieldant-token', 'stale')")
    page.click("#delete-field")  # confirm() is auto-dismissed by Playwright: nothing happens
    page.on("dialog", lambda d: d.accept())
    page.click("#delete-field")
    page.wait_for_selector("#map-error:not(:empty)")
    refused = page.text_content("#map-error")
    assert "API token: paste it in the box at the top right" in refused, refused
    assert "Bearer" not in refused and "endpoint" not in refused
    assert "Obstacle plot" in page.text_content("#field-list")  # nothing was deleted
    shot(page, "bad-input")


def test_tablet_layout_and_keyboard(browser: Any, stack: dict[str, Any]) -> None:
    context = browser.new_context(
        base_url=stack["url"], viewport={"width": 820, "height": 1180}, has_touch=True
    )
    httpx.post(
        f"{stack['url']}/api/fields",
        json={"name": "tablet plot", "grid": FARM},
        headers={"Authorization": f"Bearer {TOKEN}"},
    ).raise_for_status()
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto("/")
        page.wait_for_selector("#field-list li")
        # Nothing sticks out sideways on a tablet: the panels stack, the map first, and
        # it stays at the top while the rover's status is scrolled to; the "Add a field"
        # form is closed while fields exist.
        assert page.evaluate("document.scrollingElement.scrollWidth <= window.innerWidth")
        assert page.evaluate(IN_VIEW, "map") and not page.is_visible("#upload-form")
        page.wait_for_function(
            "document.getElementById('rover-state').textContent.includes('HOLD')"
        )
        assert map_and_rover_in_view(page)
        assert page.evaluate("document.scrollingElement.scrollTop") > 0  # it did scroll
        # The map takes the keyboard: focus it, zoom with +, pan with the arrows.
        page.focus("#map")
        before = page.evaluate("({...window.fieldantMap.view})")
        page.keyboard.press("+")
        page.keyboard.press("ArrowLeft")
        after = page.evaluate("({...window.fieldantMap.view})")
        assert after["scale"] > before["scale"] and after["x"] != before["x"]
        # Every control is reachable with Tab, in a sensible order.
        page.focus("#plan-form input[name=start]")
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.name") == "target"
        page.wait_for_function(
            "document.getElementById('rover-state').textContent.includes('HOLD')"
        )
        shot(page, "tablet")
    finally:
        context.close()
    assert errors == []


@pytest.mark.allow_status(422)
@pytest.mark.parametrize("page", ["desktop", "tablet"], indirect=True)
def test_readings_layers_and_hover(page: Any, stack: dict[str, Any], tmp_path: Path) -> None:
    from planner import GeoReference

    page.goto("/")
    upload_field(page, tmp_path, "Sensor plot")
    # A new field shows none of another field's results.
    page.wait_for_function(
        "document.getElementById('metrics').textContent === 'No finished plan for this field yet.'"
    )
    assert page.locator("#downloads a").count() == 0
    g = GeoReference(20.0586, 110.3238, 1.0)
    lines = ["sensor_id,measured_at,lat,lon,value,kind"]
    for k, (r, c) in enumerate([(1, 3), (5, 9), (6, 12)]):
        lat, lon = g.cell_to_latlon([r], [c])
        for day in range(1, 4):
            value = 0.2 * day + 0.1 * k
            lines.append(f"probe-{k},2026-06-0{day}T08:00:00Z,{lat[0]},{lon[0]},{value},drought")
    csv = tmp_path / "readings.csv"
    # A file with two bad lines: both are listed beside the form, and nothing is stored.
    bad = [*lines[:2], "probe-x,yesterday,20.05,110.32,0.5,drought", *lines[2:], "p,2026-06-01,x"]
    csv.write_text("\n".join(bad) + "\n")
    page.set_input_files("#csv-file", str(csv))
    page.click("#csv-form button[type=submit]")
    page.wait_for_selector("#csv-error:not(:empty)")
    error = page.text_content("#csv-error")
    assert error.startswith("2 bad lines, nothing was stored: line 3: measured_at"), error
    assert "line 12: expected 6 columns" in error
    csv.write_text("\n".join(lines) + "\n")
    page.set_input_files("#csv-file", str(csv))
    page.click("#csv-form button[type=submit]")
    page.wait_for_function("document.getElementById('csv-state').textContent !== ''")
    assert page.text_content("#csv-state") == "Stored 9 readings."
    assert page.locator("#latest-readings tr").count() == 4
    assert page.text_content("#csv-error") == ""
    latest = page.text_content("#latest-readings")
    assert "probe-0" in latest and "(5, 9)" in latest and "0.70" in latest  # day 3 of probe-0
    page.wait_for_selector("#sensor-plot canvas")
    # Layers: the drought layer tints a measured cell; the sensors layer marks it.
    plain = pixel(page, 1, 3)
    page.check("#layer-drought")
    tinted = pixel(page, 1, 3)
    assert tinted != plain
    page.check("#layer-sensors")
    assert pixel(page, 1, 3) != tinted
    # Hover: the cell, its terrain, drought, where that comes from, and its last reading.
    x, y = page.evaluate(CELL_ON_SCREEN, [5, 9])
    page.mouse.move(x, y)
    hover = page.text_content("#hover")
    assert hover.startswith("cell (5, 9): crop, drought 0.70 (its own reading)"), hover
    assert "probe-1" in hover and "estimate" not in hover
    # A cell never explored and never measured: the ants' value is marked as assumed, with
    # the best estimate its water follows (the API's, test_readings checks its value).
    x, y = page.evaluate(CELL_ON_SCREEN, [2, 14])
    page.mouse.move(x, y)
    hover = page.text_content("#hover")
    assert re.search(
        r"drought 1\.00 \(assumed driest: never explored\), watered as [01]\.\d\d \(best", hover
    ), hover
    shot(page, "readings")


def test_a_campaign_from_the_rover_panel(page: Any, stack: dict[str, Any], tmp_path: Path) -> None:
    """Two cruises the server chooses the ends of, started from the rover panel: the
    panel follows them to the end, and the cruise history shows both."""
    page.goto("/")
    upload_field(page, tmp_path, "Campaign plot")
    page.wait_for_function(
        "document.getElementById('rover-state').textContent.includes('connected (')"
    )
    page.click("#plan-form summary")
    page.fill("#plan-form input[name=ants]", "20")
    page.fill("#plan-form input[name=iterations]", "10")
    page.click("#campaign-panel summary")
    page.fill("#campaign-form input[name=cruises]", "2")
    page.select_option("#campaign-form select[name=ends]", "chosen")
    page.click("#campaign-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('campaign-state').textContent.includes('driving')",
        timeout=60_000,
    )
    assert not page.is_disabled("#cancel-campaign")
    page.wait_for_function(
        "/Campaign #\\d+ (complete|failed|cancelled|interrupted)/"
        ".test(document.getElementById('campaign-state').textContent)",
        timeout=180_000,
    )
    assert "complete: 2 of 2 cruises recorded" in page.text_content("#campaign-state"), (
        page.text_content("#campaign-state") + page.text_content("#campaign-error")
    )
    assert page.is_disabled("#cancel-campaign")
    assert page.text_content("#campaign-error") == ""
    page.wait_for_function(
        "document.getElementById('cruise-list').textContent.split('driven complete').length === 3"
    )
    field_id = page.evaluate("document.querySelector('#field-list [aria-current=true]').dataset.id")
    plans = httpx.get(f"{stack['url']}/api/fields/{field_id}/plans").json()["items"]
    assert len(plans) == 2 and plans[1]["start"] != plans[0]["start"]
    # The results show the campaign's latest plan: the route the rover drove last.
    assert page.input_value("#plan-select") == str(plans[1]["id"])
    shot(page, "campaign")


def test_a_season_from_the_results_panel(page: Any, stack: dict[str, Any], tmp_path: Path) -> None:
    """The season simulator with the plan form's ends: progress, then each routine's
    totals as the API has them (litres against the farmer's schedule) and a chart a day."""
    page.goto("/")
    upload_field(page, tmp_path, "Season plot")
    click_cell(page, *START)
    click_cell(page, *TARGET)
    page.click("#season-panel summary")
    page.fill("#season-form input[name=days]", "4")
    page.fill("#season-form input[name=season_seed]", "5")
    page.click("#season-form button[type=submit]")
    page.wait_for_function(
        "document.querySelectorAll('#season-totals tr').length === 7", timeout=120_000
    )
    assert "done, 24 of 24 simulated days" in page.text_content("#season-state")
    assert page.text_content("#season-error") == ""
    field_id = page.evaluate("document.querySelector('#field-list [aria-current=true]').dataset.id")
    (season,) = httpx.get(f"{stack['url']}/api/fields/{field_id}/seasons").json()
    assert season["start"] == list(START) and season["target"] == list(TARGET)
    assert season["seed"] == 5 and season["days"] == 4
    rows = page.eval_on_selector_all(
        "#season-totals tr", "rows => rows.slice(1).map(r => [...r.cells].map(c => c.textContent))"
    )
    assert [r[0] for r in rows] == [
        "FieldAnt's irrigation day",
        "farmer's schedule (ET replacement)",
        "full root zone daily",
        "no water",
        "classic colony",
        "oracle (knows the soils)",
    ]
    farmer = season["runs"][1]["totals"]["litres"]
    for row, run in zip(rows, season["runs"], strict=True):
        assert row[1] == str(run["totals"]["stressed_cell_days"])
        assert row[2] == f"{run['totals']['litres']:.0f}"
        assert row[3] == f"{round(100 * (run['totals']['litres'] / farmer - 1))} %"
    page.wait_for_selector("#season-stressed canvas")
    for series in ("litres", "metres", "coverage"):
        page.wait_for_selector(f"#season-{series} canvas")
    assert "day" in page.text_content("#season-stressed")  # the x axis is labelled
    shot(page, "season")
    page.reload()
    page.click(f"#field-list li[data-id='{field_id}'] button")
    page.wait_for_function(
        "document.getElementById('field-title').textContent.startsWith('Season plot')"
    )
    page.click("#season-panel summary")
    page.wait_for_function("document.querySelectorAll('#season-totals tr').length === 7")
    assert f"Season #{season['id']}" in page.text_content("#season-totals caption")


def test_the_rover_panel_drives_the_rover_to_the_round_s_start(
    page: Any, stack: dict[str, Any], tmp_path: Path
) -> None:
    """A round that starts away from where the rover stands: "Drive to the round's
    start" sends it there (a transit, pump off), and is disabled once it is there."""
    page.goto("/")
    upload_field(page, tmp_path, "Transit plot")
    page.wait_for_function(
        "document.getElementById('rover-state').textContent.includes('connected (')"
    )
    start = (9, 5)  # open ground south of the crop, away from the rover
    click_cell(page, *start)
    click_cell(page, *TARGET)
    page.click("#plan-form summary")
    page.fill("#plan-form input[name=ants]", "10")
    page.fill("#plan-form input[name=iterations]", "10")
    page.click("#plan-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('job-state').textContent.startsWith('done')", timeout=60_000
    )
    page.wait_for_selector("#metrics tr")  # the plan is shown
    page.wait_for_function("!document.getElementById('transit-mission').disabled")
    page.click("#transit-mission")
    assert "Drive the rover to cell (9,5)" in page.text_content("#confirm-text")
    page.click("#confirm-ok")
    page.wait_for_function(
        "/Mission #\\d+: complete/.test(document.getElementById('mission-state').textContent)",
        timeout=120_000,
    )
    assert page.text_content("#rover-error") == ""
    page.wait_for_function("document.getElementById('transit-mission').disabled")
    rover = httpx.get(f"{stack['url']}/api/rover").json()
    r, c = GeoReference(FIELD_LAT, FIELD_LON, 1.0).latlon_to_grid([rover["lat"]], [rover["lon"]])
    assert abs(r[0] - 0.5 - start[0]) < 1.5 and abs(c[0] - 0.5 - start[1]) < 1.5
    assert not page.is_disabled("#upload-mission")  # the round can go up from here


def test_the_water_given_layer_and_its_days(
    page: Any, stack: dict[str, Any], tmp_path: Path
) -> None:
    """The water report on the map: litres the field's cruises gave each cell, over the
    days chosen; days with no cruise show none."""
    page.goto("/")
    upload_field(page, tmp_path, "Water plot")
    field_id = page.evaluate("document.querySelector('#field-list [aria-current=true]').dataset.id")
    auth = {"Authorization": f"Bearer {TOKEN}"}
    body = {"start": list(START), "target": list(TARGET), "colony": {"ants": 10, "iterations": 10}}
    plan = httpx.post(f"{stack['url']}/api/fields/{field_id}/plans", json=body, headers=auth)
    job = plan.json()["job"]["id"]
    for _ in range(600):
        if httpx.get(f"{stack['url']}/api/jobs/{job}").json()["state"] == "done":
            break
        page.wait_for_timeout(100)
    plan_id = plan.json()["id"]
    cruise = httpx.post(
        f"{stack['url']}/api/plans/{plan_id}/rounds/1/simulate", headers=auth
    ).json()
    report = httpx.get(f"{stack['url']}/api/fields/{field_id}/water").json()
    grid = np.array(report["litres_per_cell"])
    wet = tuple(int(v) for v in np.unravel_index(np.argmax(grid), grid.shape))
    assert grid[wet] > 0 and cruise["litres"] > 0
    # The page shows this field still: the report's Show reads its water again.
    page.click("#water-range button[type=submit]")
    page.wait_for_function(
        "document.getElementById('water-report').textContent.includes('L in 1 cruise')"
    )
    page.uncheck("#layer-water")  # the plan's own water layer, for a clean look

    def off_route() -> tuple[int, int, int]:
        """The cell's colour beside its centre, where no route line passes."""
        return tuple(page.evaluate(PIXEL_BESIDE_CENTRE, list(wet)))

    before = off_route()
    page.check("#layer-given")
    given = off_route()
    assert given != before and given[1] > given[0]  # teal over the crop's green
    tomorrow = (datetime.now() + timedelta(days=1)).strftime("%Y-%m-%d")
    page.fill("#water-range input[name=since]", tomorrow)
    page.click("#water-range button[type=submit]")
    page.wait_for_function(
        "document.getElementById('water-report').textContent === 'No cruise ended in these days.'"
    )
    after = off_route()  # the layer is gone (give or take the rover's mark nearby)
    assert max(abs(a - b) for a, b in zip(after, before, strict=True)) < 10, (after, before)


@pytest.mark.allow_status(422)
@pytest.mark.parametrize("page", ["desktop", "tablet"], indirect=True)
def test_a_marked_map_a_correction_and_a_fair_comparison(
    page: Any, stack: dict[str, Any], tmp_path: Path
) -> None:
    """A map file's S and T fill the plan form; the field is corrected in place; plans
    are compared only with one made from the same ends, rounds and history, named."""
    page.goto("/")
    marked = [row[:2] + "S" + row[3:] if k == 0 else row for k, row in enumerate(FARM)]
    marked[7] = marked[7][:15] + "T" + marked[7][16:]
    path = tmp_path / "marked.txt"
    path.write_text("\n".join(marked) + "\n")
    open_upload(page)
    page.set_input_files("#upload-file", str(path))
    page.fill("#upload-form input[name=name]", "Marked plot")
    page.fill("#upload-form input[name=lat]", str(FIELD_LAT))
    page.fill("#upload-form input[name=lon]", str(FIELD_LON))
    page.click("#upload-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('field-title').textContent.startsWith('Marked plot')"
    )
    assert "demo location" not in page.text_content("#field-title")
    assert page.input_value("#plan-form input[name=start]") == "0,2"
    assert page.input_value("#plan-form input[name=target]") == "7,15"

    # Correct the cell size: saved in place, and the page says what it means for plans.
    page.click("#edit-panel summary")
    assert page.input_value("#edit-form input[name=cell_size]") == "1"
    page.fill("#edit-form input[name=cell_size]", "2")
    page.click("#edit-form button[type=submit]")
    page.wait_for_function("document.getElementById('edit-state').textContent.includes('Saved')")
    assert "plan again" in page.text_content("#edit-state")
    assert "cells of 2 m" in page.text_content("#field-title")
    # A wrong pair of soil values is refused beside the form, in its words.
    page.fill("#edit-form input[name=wilting_point]", "50")
    page.click("#edit-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('edit-state').textContent.includes('below field_capacity')"
    )

    # Three plans: Bayesian and classic alike, and a Bayesian one to another target.
    field_id = page.evaluate("document.querySelector('#field-list [aria-current=true]').dataset.id")
    auth = {"Authorization": f"Bearer {TOKEN}"}
    ids = []
    for algorithm, target in [("bayes", [7, 15]), ("classic", [7, 15]), ("bayes", [3, 15])]:
        colony = {"ants": 10, "iterations": 10}
        body = {"start": [0, 2], "target": target, "algorithm": algorithm, "rounds": 1}
        body["colony"] = colony
        r = httpx.post(f"{stack['url']}/api/fields/{field_id}/plans", json=body, headers=auth)
        ids.append(r.json()["id"])
        assert wait_job(stack["http"], r.json()["job"]["id"])["state"] == "done"
    page.reload()
    page.click(f"#field-list li[data-id='{field_id}'] button")
    page.wait_for_function(f"document.getElementById('plan-select').value === '{ids[2]}'")
    page.wait_for_function(
        "document.getElementById('compare').textContent.startsWith('No classic')"
    )
    page.select_option("#plan-select", str(ids[0]))
    page.wait_for_selector("#compare caption", state="attached")
    caption = page.text_content("#compare caption")
    assert caption.startswith(f"Plan #{ids[0]} (Bayesian) beside plan #{ids[1]} (classic)")
    assert "from (0,2) to (7,15), 1 round(s), both made from 0 cruise(s)" in caption
    shot(page, "comparison")


@pytest.mark.parametrize("page", ["desktop", "tablet"], indirect=True)
def test_an_image_map_takes_rows_and_columns(
    page: Any, stack: dict[str, Any], tmp_path: Path
) -> None:
    from PIL import Image

    from planner import TERRAIN_COLOURS

    classes = np.array([[4, 2, 2], [0, 3, 2]])  # ground, crop, crop / obstacle, water, crop
    pixels = TERRAIN_COLOURS[classes.repeat(40, 0).repeat(40, 1)].astype(np.uint8)
    path = tmp_path / "photo.png"
    Image.fromarray(pixels, "RGB").save(path)
    page.goto("/")
    open_upload(page)
    page.set_input_files("#upload-file", str(path))
    page.wait_for_function(
        "document.getElementById('upload-preview').textContent.includes('80 x 120 pixels')"
    )
    assert page.is_visible("#upload-form input[name=rows]")
    page.fill("#upload-form input[name=name]", "Photo plot")
    page.fill("#upload-form input[name=rows]", "2")
    page.fill("#upload-form input[name=cols]", "3")
    page.click("#upload-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('field-title').textContent.startsWith('Photo plot: 2x3 cells')"
    )
    assert "demo location" in page.text_content("#field-title")  # no corner was given


@pytest.mark.parametrize("page", ["desktop", "tablet"], indirect=True)
def test_the_field_on_a_basemap_at_its_true_position(
    page: Any, stack: dict[str, Any], tmp_path: Path
) -> None:
    """A rotated field on the basemap: its corners where the server's geo-reference puts
    them, the route through its cells' centres, over tiles from the configured URL."""
    auth = {"Authorization": f"Bearer {TOKEN}"}
    body = {"name": "Turned plot", "grid": FARM, "lat": 20.0601, "lon": 110.3251, "rotation": 30}
    field = httpx.post(f"{stack['url']}/api/fields", json=body, headers=auth).json()
    colony = {"ants": 10, "iterations": 10}
    plan = {"start": list(START), "target": list(TARGET), "rounds": 1, "colony": colony}
    job = httpx.post(
        f"{stack['url']}/api/fields/{field['id']}/plans", json=plan, headers=auth
    ).json()
    assert wait_job(stack["http"], job["job"]["id"])["state"] == "done"
    page.goto("/")
    page.click(f"#field-list li[data-id='{field['id']}'] button")
    page.wait_for_function(f"document.getElementById('plan-select').value === '{job['id']}'")
    page.wait_for_selector("#metrics tr")
    asked = len(stack["tiles"].asked)
    page.check("#layer-basemap")
    page.wait_for_selector(".leaflet-tile-loaded")
    assert page.is_hidden("#map") and page.text_content("#basemap-note") == ""
    assert len(stack["tiles"].asked) > asked  # tiles come from the configured URL
    # The corners: the server's geo-reference (cell centres count from 0; edges at -0.5).
    g = GeoReference(field["lat"], field["lon"], field["cell_size"], field["rotation"])
    rows, cols = len(FARM), len(FARM[0])
    lat, lon = g.cell_to_latlon(
        [-0.5, -0.5, rows - 0.5, rows - 0.5], [-0.5, cols - 0.5, cols - 0.5, -0.5]
    )
    drawn = np.array(page.evaluate("window.fieldantBasemap.corners()"))
    assert np.abs(drawn - np.column_stack([lat, lon])).max() < 2e-7  # about 2 cm
    # The rotation shows: the north-east corner lies south of the north-west one.
    assert drawn[1, 0] < drawn[0, 0]
    route = page.evaluate("window.fieldantBasemap.route.getLatLngs().map(p => [p.lat, p.lng])")
    result = httpx.get(f"{stack['url']}/api/plans/{job['id']}").json()["results"][0]
    assert np.abs(np.array(route) - np.array(result["latlon"])).max() < 2e-7
    shot(page, "basemap")
    page.uncheck("#layer-basemap")
    assert page.is_visible("#map") and page.is_hidden("#basemap")

