"""The water balance panel in headless Chromium: the balance this morning, today's
irrigation, the daily schedule, and an irrigation day driven from the campaign form.

A module of its own (its own server and rover): `make test`'s two workers take whole
modules, and the dashboard's main module is long already."""

from __future__ import annotations

import re
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any
from zoneinfo import ZoneInfo

import httpx
import numpy as np
import pytest

from planner import GeoReference
from tests.data import FARM

from .conftest import FIELD_LAT, FIELD_LON, shot
from .test_dashboard import CELL_ON_SCREEN, pixel, upload_field

pytestmark = pytest.mark.slow


def test_the_water_balance_today_s_irrigation_and_an_irrigation_day(
    page: Any, stack: dict[str, Any], tmp_path: Path
) -> None:
    """This morning's probes say the crop south of the road is dry: the balance says how
    many crop cells are stressed and tints them, the preview names what today waters,
    and an irrigation day started from the campaign form drives it and ends by itself."""
    from planner import parse_text

    page.goto("/")
    upload_field(page, tmp_path, "Balance plot")
    grid = parse_text("\n".join(FARM))
    g = GeoReference(FIELD_LAT, FIELD_LON, 1.0)
    morning = (datetime.now().astimezone() - timedelta(minutes=30)).isoformat()
    lines = ["sensor_id,measured_at,lat,lon,value,kind"]
    for r, c in np.argwhere(grid.crop):
        lat, lon = g.cell_to_latlon([r], [c])
        value = 0.6 if r >= 5 else 0.05
        lines.append(f"p{r}-{c},{morning},{lat[0]},{lon[0]},{value},drought")
    csv = tmp_path / "probes.csv"
    csv.write_text("\n".join(lines) + "\n")
    page.set_input_files("#csv-file", str(csv))
    page.click("#csv-form button[type=submit]")
    dry = int(grid.crop[5:].sum())
    page.wait_for_function(
        "document.getElementById('balance-summary').textContent.startsWith("
        f"'This morning: {dry} of {int(grid.crop.sum())} crop cells past the stress point')"
    )
    plain_dry, plain_wet = pixel(page, 6, 5), pixel(page, 1, 5)
    assert plain_dry == plain_wet  # both crop green
    page.check("#layer-balance")
    assert pixel(page, 6, 5) != plain_dry and pixel(page, 6, 5) != pixel(page, 1, 5)
    x, y = page.evaluate(CELL_ON_SCREEN, [6, 5])
    page.mouse.move(x, y)
    assert re.search(r"deficit 0\.6\d ± 0\.\d\d \(water balance\)", page.text_content("#hover"))
    page.click("#day-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('day-summary').textContent.includes('need water')"
    )
    summary = page.text_content("#day-summary")
    need = rf"{dry} crop cells need water before the next irrigation day\. \d+ watered in"
    assert re.match(need, summary), summary
    assert page.text_content("#day-error") == ""
    r, g_, b = pixel(page, 6, 5)
    assert b > 200 and r < 100, (r, g_, b)  # today's "to water"
    # The daily schedule: off until set; set, it says when it runs next. (An hour ago,
    # Madrid time: its next start is tomorrow, never during this test.)
    assert page.text_content("#schedule-state").startswith("No daily irrigation")
    at = (datetime.now(ZoneInfo("Europe/Madrid")) - timedelta(hours=1)).strftime("%H:%M")
    page.fill("#schedule-form input[name=at]", at)
    page.fill("#schedule-form input[name=timezone]", "Europe/Madrid")
    page.click("#schedule-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('schedule-state').textContent.startsWith('Next irrigation day')"
    )
    assert page.text_content("#schedule-error") == ""
    field_id = page.evaluate("document.querySelector('#field-list [aria-current=true]').dataset.id")
    schedule = httpx.get(f"{stack['url']}/api/fields/{field_id}/schedule").json()
    assert (schedule["at"], schedule["timezone"], schedule["enabled"]) == (
        f"{at}:00", "Europe/Madrid", True,
    )
    assert datetime.fromisoformat(schedule["next_run_at"]) > datetime.now().astimezone()
    shot(page, "water-balance")
    # Driven: an irrigation day from the campaign form.
    page.wait_for_function(
        "document.getElementById('rover-state').textContent.includes('connected (')"
    )
    page.click("#plan-form summary")
    page.fill("#plan-form input[name=ants]", "20")
    page.fill("#plan-form input[name=iterations]", "10")
    page.click("#campaign-panel summary")
    # At most 20: the day ends by itself well before (3-8 cruises seen; each needy cell
    # gets one cruise a day, so it always ends).
    page.fill("#campaign-form input[name=cruises]", "20")
    page.select_option("#campaign-form select[name=ends]", "day")
    page.click("#campaign-form button[type=submit]")
    page.wait_for_function(
        "/Campaign #\\d+ (complete|failed|cancelled|interrupted|stopped)/"
        ".test(document.getElementById('campaign-state').textContent)",
        timeout=240_000,
    )
    state = page.text_content("#campaign-state")
    assert "complete" in state and "(no crop the rover can reach needs water" in state, (
        state + page.text_content("#campaign-error")
    )
    # The recorded cruises count in the balance: fewer stressed cells than this morning.
    page.wait_for_function(
        "!document.getElementById('balance-summary').textContent.startsWith("
        f"'This morning: {dry} of')"
    )
    after = int(re.match(r"This morning: (\d+) of", page.text_content("#balance-summary"))[1])
    assert after < dry // 2, page.text_content("#balance-summary")
