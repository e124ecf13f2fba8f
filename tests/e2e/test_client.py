"""The API contract, checked by a client generated from the served ``/openapi.json``.

`openapi-python-client` writes a typed client from the document a running server serves;
the walk below drives it like an integrator would: a field upload, readings (JSON and
CSV, pages, latest per sensor), a plan and its live events, the results, a mission
preview and export, the rover's state, and errors. The generated client raises on any
status the document does not declare, parses every body into the declared model, and
keeps keys the model does not name in ``additional_properties``: the walk fails if the
server says anything the contract does not.
"""

from __future__ import annotations

import importlib
import io
import json
import subprocess
import sys
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from types import ModuleType
from typing import Any

import httpx
import pytest

from tests.api.helpers import FARM
from tests.server import Server, running_server

pytestmark = pytest.mark.slow

FIELD_TEXT = "\n".join(FARM)
LAT, LON = 20.0586, 110.3238


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    with running_server(tmp_path_factory.mktemp("served"), FIELDANT_DEMO_FIELD="false") as s:
        yield s


@pytest.fixture(scope="module")
def gen(server: Server, tmp_path_factory: pytest.TempPathFactory) -> Iterator[ModuleType]:
    """The client package generated from what the server serves, imported."""
    out = tmp_path_factory.mktemp("client")
    (out / "openapi.json").write_text(httpx.get(server.url + "/openapi.json").text)
    (out / "config.yaml").write_text(
        "project_name_override: fieldant-client\n"
        "package_name_override: fieldant_client\n"
        "post_hooks: []\n"
    )
    done = subprocess.run(
        [
            str(Path(sys.executable).with_name("openapi-python-client")),
            "generate",
            "--path",
            str(out / "openapi.json"),
            "--config",
            str(out / "config.yaml"),
            "--meta",
            "none",
            "--output-path",
            str(out / "fieldant_client"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    sys.path.insert(0, str(out))
    try:
        yield importlib.import_module("fieldant_client")
    finally:
        sys.path.remove(str(out))
        for name in [m for m in sys.modules if m.split(".")[0] == "fieldant_client"]:
            del sys.modules[name]


def module(gen: ModuleType, path: str) -> Any:
    return importlib.import_module(f"{gen.__name__}.{path}")


def undeclared(value: Any, where: str = "body") -> list[str]:
    """Keys the server sent that the generated models do not name, anywhere in ``value``."""
    found: list[str] = []
    if isinstance(value, list):
        for k, item in enumerate(value):
            found += undeclared(item, f"{where}[{k}]")
    elif hasattr(value, "additional_properties") and hasattr(value, "to_dict"):
        if type(value).__name__ not in ("FieldDetailCounts",):  # a map by design
            found += [f"{where}.{key}" for key in value.additional_properties]
        for name in value.__attrs_attrs__:
            if name.name != "additional_properties":
                found += undeclared(getattr(value, name.name), f"{where}.{name.name}")
    return found


def parsed(response: Any, status: int, model: str) -> Any:
    assert response.status_code == status, response.content[:500]
    assert type(response.parsed).__name__ == model, response.parsed
    assert undeclared(response.parsed) == []
    return response.parsed


def test_a_generated_client_walks_the_whole_api(
    server: Server, gen: ModuleType, request: pytest.FixtureRequest
) -> None:
    token = (server.data_dir / "api-token").read_text().strip()
    client = gen.AuthenticatedClient(
        base_url=server.url, token=token, raise_on_unexpected_status=True, timeout=60
    )
    request.addfinalizer(lambda: client.get_httpx_client().close())
    models = module(gen, "models")
    types = module(gen, "types")

    # A field from a map file, at its address.
    upload = module(gen, "api.fields.upload_field").sync_detailed(
        client=client,
        body=models.BodyUploadField(
            file=types.File(payload=io.BytesIO(FIELD_TEXT.encode()), file_name="plot.txt"),
            name="Contract plot",
            lat=LAT,
            lon=LON,
        ),
    )
    field = parsed(upload, 201, "FieldDetail")
    assert upload.headers["location"] == f"/api/fields/{field.id}"
    assert (field.rows, field.cols, field.counts["crop"]) == (7, 12, 57)

    # Readings: a JSON batch from probes, a CSV file, then pages and the latest per sensor.
    stored = module(gen, "api.readings.add_readings").sync_detailed(
        client=client,
        field_id=field.id,
        body=models.ReadingBatch(
            readings=[
                models.ReadingCreate(
                    sensor_id=f"probe-{k % 3}",
                    measured_at=datetime(2026, 6, 1 + k // 3, 8, tzinfo=UTC),
                    lat=LAT - 0.00001 * k,
                    lon=LON + 0.00002 * k,
                    value=0.1 * k,
                )
                for k in range(6)
            ]
        ),
    )
    assert parsed(stored, 201, "ReadingsStored").stored == 6
    csv = "sensor_id,measured_at,lat,lon,value,kind\nwet-1,2026-06-03T09:00:00Z,%s,%s,30,moisture\n"
    from_csv = module(gen, "api.readings.upload_readings_csv").sync_detailed(
        client=client,
        field_id=field.id,
        body=models.BodyUploadReadingsCsv(
            file=types.File(payload=io.BytesIO((csv % (LAT, LON)).encode()), file_name="r.csv")
        ),
    )
    assert parsed(from_csv, 201, "ReadingsStored").stored == 1
    listing = module(gen, "api.readings.list_readings")
    first = parsed(
        listing.sync_detailed(client=client, field_id=field.id, limit=4), 200, "PageReadingRead"
    )
    assert (first.total, len(first.items), first.offset) == (7, 4, 0)
    assert first.next_ == f"/api/fields/{field.id}/readings?offset=4&limit=4"
    second = parsed(
        listing.sync_detailed(client=client, field_id=field.id, offset=4, limit=4),
        200,
        "PageReadingRead",
    )
    assert second.next_ is None and len(second.items) == 3
    assert len({r.id for r in [*first.items, *second.items]}) == 7
    moisture = parsed(
        listing.sync_detailed(client=client, field_id=field.id, kind=models.Kind.MOISTURE),
        200,
        "PageReadingRead",
    )
    assert [r.sensor_id for r in moisture.items] == ["wet-1"]
    assert moisture.items[0].drought == pytest.approx((35 - 30) / (35 - 12), abs=1e-9)
    rover = listing.sync_detailed(client=client, field_id=field.id, source=models.Source.ROVER)
    assert parsed(rover, 200, "PageReadingRead").total == 0
    latest = parsed(
        module(gen, "api.readings.latest_readings").sync_detailed(client=client, field_id=field.id),
        200,
        "PageReadingRead",
    )
    by_sensor = {r.sensor_id: r for r in latest.items}
    assert sorted(by_sensor) == ["probe-0", "probe-1", "probe-2", "wet-1"]
    assert by_sensor["probe-2"].value == pytest.approx(0.5)  # June 2nd beats June 1st
    drought = parsed(
        module(gen, "api.readings.drought").sync_detailed(client=client, field_id=field.id),
        200,
        "DroughtGrid",
    )
    assert drought.readings == 7 and len(drought.drought) == 7

    # A plan, followed on its event stream, then read with its rounds.
    queued = module(gen, "api.plans.create_plan").sync_detailed(
        client=client,
        field_id=field.id,
        body=models.PlanCreate(
            start=[0, 2],
            target=[6, 11],
            rounds=2,
            colony=models.ColonySettings(ants=20, iterations=10),
        ),
    )
    plan = parsed(queued, 202, "PlanRead")
    assert queued.headers["location"] == f"/api/plans/{plan.id}" and 0 <= plan.seed < 2**31
    events = follow(server.url + f"/api/jobs/{plan.job.id}/events")
    assert {name for name, _ in events} == {"progress", "end"} and events[-1][0] == "end"
    jobs = [models.JobRead.from_dict(data) for _, data in events]
    assert all(undeclared(j) == [] for j in jobs)
    assert jobs[-1].state == models.JobState.DONE and jobs[-1].done == jobs[-1].total == 20
    read = module(gen, "api.plans.read_plan").sync_detailed(client=client, plan_id=plan.id)
    done = parsed(read, 200, "PlanRead")
    assert done.status == models.PlanStatus.DONE and len(done.results) == 2
    for number, result in enumerate(done.results, start=1):
        assert result.round_ == number and result.path[0] == [0, 2] and result.path[-1] == [6, 11]
        # Round 1 has nothing to gather: it ends once its best is the shortest route.
        ran = len(result.convergence)
        assert ran == 10 or (number == 1 and ran < 10 and result.ratio == pytest.approx(1.0))
        assert result.drive is not None
        assert result.litres == pytest.approx(sum(s.litres for s in result.irrigation), rel=1e-3)
    plans = module(gen, "api.plans.list_plans").sync_detailed(client=client, field_id=field.id)
    listed = parsed(plans, 200, "PagePlanRead")
    assert [p.id for p in listed.items] == [plan.id] and listed.items[0].results is None

    # What the rover would be sent, and the mission file.
    preview = module(gen, "api.missions.preview_mission").sync_detailed(
        client=client, plan_id=plan.id, number=1
    )
    mission = parsed(preview, 200, "MissionPreview")
    assert mission.distance_m > 0 and mission.litres == pytest.approx(done.results[0].drive.litres)
    export = module(gen, "api.missions.export_round").sync_detailed(
        client=client, plan_id=plan.id, number=1, format_=models.ExportRoundFormat.PLAN
    )
    assert export.status_code == 200 and export.headers["content-type"] == "application/json"
    assert json.loads(export.content)["fileType"] == "Plan"
    state = module(gen, "api.rover.rover_state").sync_detailed(client=client)
    assert parsed(state, 200, "RoverStateRead").connected is False

    # Errors: each in the one error body, with the status the contract declares.
    missing = module(gen, "api.fields.read_field").sync_detailed(client=client, field_id=10**6)
    assert parsed(missing, 404, "ErrorBody").type_ == "not_found"
    bad = module(gen, "api.plans.create_plan").sync_detailed(
        client=client, field_id=field.id, body=models.PlanCreate(start=[2, 4], target=[6, 11])
    )
    assert parsed(bad, 422, "ErrorBody").type_ == "bad_cell"
    invalid = module(gen, "api.plans.create_plan").sync_detailed(
        client=client,
        field_id=field.id,
        body=models.PlanCreate(start=[0, 2], target=[6, 11], rounds=21),
    )
    body = parsed(invalid, 422, "ErrorBody")
    assert body.type_ == "invalid_input" and body.errors[0].loc == ["body", "rounds"]
    stranger = gen.AuthenticatedClient(
        base_url=server.url, token="wrong", raise_on_unexpected_status=True
    )
    request.addfinalizer(lambda: stranger.get_httpx_client().close())
    refused = module(gen, "api.fields.update_field").sync_detailed(
        client=stranger, field_id=field.id, body=models.FieldUpdate(name="mine now")
    )
    assert parsed(refused, 401, "ErrorBody").type_ == "unauthorized"
    cancel = module(gen, "api.jobs.cancel_job").sync_detailed(client=client, job_id=plan.job.id)
    assert parsed(cancel, 409, "ErrorBody").type_ == "conflict"


def follow(url: str) -> list[tuple[str, dict[str, Any]]]:
    """The events of a server-sent event stream until it ends, as (name, data)."""
    events: list[tuple[str, dict[str, Any]]] = []
    with httpx.stream("GET", url, timeout=120) as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        name = None
        for line in stream.iter_lines():
            if line.startswith("event: "):
                name = line.removeprefix("event: ")
            elif line.startswith("data: "):
                assert name is not None
                events.append((name, json.loads(line.removeprefix("data: "))))
    return events
