"""The API docs (Swagger UI and ReDoc) render with no network beyond the server itself."""

from __future__ import annotations

from typing import Any
from urllib.parse import urlsplit

import pytest

pytestmark = pytest.mark.slow


def offline(page: Any) -> list[str]:
    """Refuse every request that leaves the server; returns the refused addresses."""
    refused: list[str] = []

    def route(r: Any) -> None:
        if urlsplit(r.request.url).hostname == "127.0.0.1":
            r.continue_()
        else:
            refused.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    return refused


def test_swagger_ui_renders_every_endpoint_offline(page: Any) -> None:
    refused = offline(page)
    page.goto("/docs")
    page.wait_for_selector(".opblock-summary-path", timeout=20_000)
    paths = page.locator(".opblock-summary-path").all_text_contents()
    assert "/api/fields/{field_id}/plans" in paths and "/api/rover/events" in paths
    operations = page.request.get("/openapi.json").json()["paths"].values()
    assert len(paths) == sum(len(methods) for methods in operations)
    assert page.locator("button.authorize").count() == 1  # the bearer scheme
    assert refused == []


def test_redoc_renders_offline(browser: Any, stack: dict[str, Any]) -> None:
    context = browser.new_context(base_url=stack["url"], viewport={"width": 1400, "height": 900})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    refused = offline(page)
    page.goto("/redoc")
    page.wait_for_selector("h2:has-text('Create Plan')", timeout=20_000)
    assert page.locator("h2:has-text('Latest Readings')").count() == 1
    # ReDoc's own "API docs by Redocly" badge is an image on its CDN: offline it stays
    # blank. It is the only thing the page asks of the network.
    assert refused == ["https://cdn.redoc.ly/redoc/logo-mini.svg"] and errors == []
    context.close()
