"""A short run of the load measurement (`tests.load.run`): nothing fails, nothing is lost.

The numbers (throughput, percentiles) are the measurement's, printed here and written up
in the README; this test asserts only what must hold on any machine.
"""

from __future__ import annotations

import pytest

from tests.load.run import measure

pytestmark = pytest.mark.slow


def test_dashboards_sensors_plans_and_followers_at_once_all_succeed() -> None:
    rows = measure(seconds=8, readers=10, uploaders=4, followers=4)
    print()
    for row in rows:
        print(row)
    reads = {r["phase"]: r for r in rows if r["request"] == "read"}
    probes = [r for r in rows if r["request"] == "probe"]
    assert len(probes) == 2 and all(p["failed"] == 0 and p["count"] > 20 for p in probes)
    assert reads["quiet"]["count"] >= 10 * 6 and reads["busy"]["count"] >= 10 * 6
    assert reads["quiet"]["failed"] == 0 and reads["busy"]["failed"] == 0
    uploads = [r for r in rows if r["request"] == "upload"]
    assert len(uploads) == 2 and all(u["count"] >= 4 and u["failed"] == 0 for u in uploads)
    follow = rows[-1]
    assert follow["failed"] == 0 and follow["events"] > 0
    # The plans ran beside the load (the followers' events are their progress), none failed.
    assert follow["job_errors"] == [] and follow["plans_ended"] == follow["plans_done"]
    # None lost; at most the uploads in flight when locust stopped (at the end of either
    # phase) stored without an answer.
    acknowledged, stored = follow["readings_acknowledged"], follow["readings_stored"]
    assert 0 < acknowledged <= stored <= acknowledged + 2 * 4 * 200
