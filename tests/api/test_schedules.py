"""A field's daily irrigation schedule: set, read, refused, and when it starts a day
(the scheduler's tick on the real database; the rover run is tests/rover)."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from fastapi.testclient import TestClient

from app.models import Campaign, IrrigationSchedule
from app.services.schedules import Scheduler

from .helpers import make_field


def test_a_schedule_is_set_read_refused_and_deleted(client: TestClient) -> None:
    f = make_field(client)
    url = f"/api/fields/{f['id']}/schedule"
    never = client.get(url)
    assert never.status_code == 200 and never.json()["enabled"] is False
    assert never.json()["at"] is None and never.json()["next_run_at"] is None
    put = client.put(url, json={"at": "06:00", "timezone": "Europe/Madrid", "cruises": 5})
    assert put.status_code == 200, put.text
    got = client.get(url).json()
    assert (got["at"], got["timezone"], got["cruises"], got["working_minutes"]) == (
        "06:00:00", "Europe/Madrid", 5, 240.0,
    )
    assert got["colony"]["ants"] == 30 and got["last_run_at"] is None
    # 06:00 in Madrid is 04:00 or 05:00 UTC, the next one within a day.
    nxt = datetime.fromisoformat(got["next_run_at"])
    assert nxt.astimezone(UTC).hour in (4, 5) and nxt.minute == 0
    assert timedelta(0) < nxt - datetime.now(UTC) <= timedelta(days=1)
    for body, where in [
        ({"at": "06:00", "timezone": "Mars/Olympus"}, "unknown time zone 'Mars/Olympus'"),
        ({"at": "25:00"}, "at:"),
        ({"at": "06:00+02:00"}, "without a zone"),
        ({"at": "06:00", "working_minutes": 0}, "working_minutes"),
    ]:
        r = client.put(url, json=body)
        assert r.status_code == 422 and where in r.json()["detail"], (body, r.json())
    assert client.get(url).json()["timezone"] == "Europe/Madrid"  # nothing lost
    assert client.delete(url).status_code == 204
    assert client.get(url).json()["enabled"] is False
    gone = client.delete(url)
    assert gone.status_code == 404
    assert gone.json()["detail"] == f"field {f['id']} has no irrigation schedule"


def test_the_scheduler_acts_once_on_each_day_and_says_why_nothing_started(
    client: TestClient,
) -> None:
    """No rover link in this app: a due day is acted on once and says why no campaign
    started; not before its time, not again the same day; too late, it is skipped."""
    f = make_field(client)
    url = f"/api/fields/{f['id']}/schedule"
    now = datetime.now(UTC).replace(microsecond=0)
    at = (now + timedelta(minutes=10)).time()
    assert client.put(url, json={"at": at.isoformat(), "timezone": "UTC"}).status_code == 200
    app = client.app
    scheduler = Scheduler(
        app.state.session_factory,  # type: ignore[attr-defined]
        app.state.settings,  # type: ignore[attr-defined]
        app.state.campaigns,  # type: ignore[attr-defined]
        None,
    )
    assert scheduler.tick(now) == []
    assert client.get(url).json()["last_run_at"] is None  # not yet: it was set after 10 min ago
    later = now + timedelta(minutes=11)
    assert scheduler.tick(later) == []
    got = client.get(url).json()
    assert datetime.fromisoformat(got["last_run_at"]) == now + timedelta(minutes=10)
    assert got["last_outcome"].startswith("not started") and "no rover link" in got["last_outcome"]
    with app.state.session_factory() as s:  # type: ignore[attr-defined]
        assert s.query(IrrigationSchedule).count() == 1
        assert s.query(Campaign).count() == 0  # a refused start adds nothing
    scheduler.tick(later + timedelta(minutes=5))
    assert client.get(url).json()["last_run_at"] == got["last_run_at"]  # once a day
    # The next day, the server back two hours late: that day is skipped, saying so.
    scheduler.tick(now + timedelta(days=1, hours=2, minutes=10))
    skipped = client.get(url).json()["last_outcome"]
    assert skipped.startswith("skipped") and "not running" in skipped
