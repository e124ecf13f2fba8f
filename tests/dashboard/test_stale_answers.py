"""Answers that come back after the operator moved on never paint over newer ones."""

from __future__ import annotations

import time
from typing import Any

import httpx
import pytest

from tests.data import FARM
from tests.waiting import wait_job

from .conftest import TOKEN

pytestmark = pytest.mark.slow


def test_a_slow_answer_for_the_last_field_does_not_replace_the_new_fields_plans(
    page: Any, stack: dict[str, Any]
) -> None:
    with httpx.Client(
        base_url=stack["url"], headers={"Authorization": f"Bearer {TOKEN}"}, timeout=30
    ) as api:
        slow = api.post("/api/fields", json={"name": "slow plot", "grid": FARM}).json()
        quick = api.post("/api/fields", json={"name": "quick plot", "grid": FARM}).json()
        plan = api.post(
            f"/api/fields/{slow['id']}/plans",
            json={"start": [0, 2], "target": [7, 15], "colony": {"ants": 10, "iterations": 5}},
        ).json()
        assert wait_job(api, plan["job"]["id"])["state"] == "done"
    held: list[Any] = []
    page.route(f"**/api/fields/{slow['id']}/plans?*", lambda route: held.append(route))
    page.goto("/")
    page.click(f"#field-list li[data-id='{slow['id']}'] button")
    page.wait_for_function("document.getElementById('field-title').textContent.startsWith('slow')")
    deadline = time.monotonic() + 10
    while not held and time.monotonic() < deadline:
        page.wait_for_timeout(50)
    assert held, "the slow field's plans were asked for"
    page.click(f"#field-list li[data-id='{quick['id']}'] button")
    page.wait_for_function("document.getElementById('field-title').textContent.startsWith('quick')")
    page.wait_for_function(
        "document.getElementById('metrics').textContent.includes('No finished plan')"
    )
    with page.expect_response(lambda r: f"/api/fields/{slow['id']}/plans" in r.url):
        held[0].continue_()  # the slow field's plans arrive now, late
    page.wait_for_timeout(300)  # the page's handler runs once the body is read
    assert page.locator("#plan-select option").count() == 0
    assert "No finished plan" in page.text_content("#metrics")
    assert page.evaluate("window.fieldantMap.layers.routes.length") == 0
