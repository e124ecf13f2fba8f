"""Schemathesis checks every operation's responses against the served OpenAPI document.

A real server (no rover link) with a field, a finished plan and a cruise; then the
`st` command line runs every check it has (status codes, bodies, headers and content
types against the schema, invalid data refused, valid data accepted, undeclared methods,
auth not ignored) with a bounded number of cases. ``tests/e2e/schemathesis.toml`` says
which answers are expected beyond the schema's and why.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.server import ROOT, running_server
from tests.waiting import wait_job

pytestmark = pytest.mark.slow

#: cases per operation and phase: ~2,000 requests in all, about half a minute in CI;
#: FIELDANT_SCHEMATHESIS_EXAMPLES=60 for the ~6,000 of docs/api.md
EXAMPLES = int(os.environ.get("FIELDANT_SCHEMATHESIS_EXAMPLES", "20"))

FIELD = ["~.cccccccccc", "~.cccccccccc", "~.cc####cccc", "~.cccccccccc", "~.====c====="]


def test_every_response_matches_the_schema(tmp_path: Path) -> None:
    env = {
        "FIELDANT_DEMO_FIELD": "false",
        "FIELDANT_ROVER_URL": "",
        "FIELDANT_MAX_PLAN_WORK": "2e7",  # what the fuzzer plans stays small
    }
    with running_server(tmp_path / "data", **env) as server, server.client() as api:
        field = api.post("/api/fields", json={"name": "fuzzed", "grid": FIELD}).json()
        plan = api.post(
            f"/api/fields/{field['id']}/plans",
            json={"start": [0, 2], "target": [4, 11], "rounds": 2, "colony": {"ants": 10}},
        ).json()
        assert wait_job(api, plan["job"]["id"])["state"] == "done"
        cruise = api.post(f"/api/plans/{plan['id']}/rounds/1/simulate").json()
        # The ids tests/e2e/schemathesis.toml hands the fuzzer.
        assert field["id"] == plan["id"] == plan["job"]["id"] == cruise["id"] == 1
        token = (server.data_dir / "api-token").read_text().strip()
        done = subprocess.run(
            [
                str(Path(sys.executable).with_name("st")),
                "--config-file",
                str(ROOT / "tests" / "e2e" / "schemathesis.toml"),
                "run",
                f"{server.url}/openapi.json",
                "--header",
                f"Authorization: Bearer {token}",
                "--checks",
                "all",
                "--max-examples",
                str(EXAMPLES),
                "--seed",
                "1",
                "--workers",
                "1",
                "--generation-database",
                "none",
                "--no-color",
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        print(done.stdout[-1500:])  # the summary, shown with -s
        assert done.returncode == 0, done.stdout[-6000:] + done.stderr[-2000:]
        assert "Internal Server Error" not in server.log.read_text()
