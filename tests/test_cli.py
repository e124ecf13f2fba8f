"""The ``fieldant`` command line, run as a user runs it."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main


def fieldant(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_plan_json_has_the_documented_shape() -> None:
    done = fieldant("plan", "farm", "--rounds", "2", "--ants", "20", "--iterations", "10", "--json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["field"] == {"rows": 40, "cols": 40}
    assert doc["algorithm"] == "bayes" and 0 <= doc["seed"] < 2**31  # random, reported
    assert doc["rounds"] == 2
    r1, r2 = doc["results"]
    assert r1["round"] == 1 and r2["round"] == 2
    assert r1["path"][0] == [0, 2] and r1["path"][-1] == [39, 38]
    assert r1["ratio"] == pytest.approx(r1["length"] / r1["optimal_length"], rel=1e-5)
    assert 0 < r1["coverage"] <= r1["total_coverage"] <= r2["total_coverage"] <= 1
    # Round 1 has nothing to gather: it ends once its best is the shortest route.
    ran = len(r1["convergence"])
    assert ran == 10 or (ran < 10 and r1["ratio"] == pytest.approx(1.0))
    assert len(r2["convergence"]) == 10
    assert set(r1["convergence"][0]) == {"iteration", "best", "mean", "arrived"}
    for key in ("litres", "refills", "iterations_to_converge", "seconds"):
        assert key in r1


def test_plan_human_output_shows_table_and_route(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "strip.txt"
    path.write_text("S.....\n.####.\n.....T\n")
    assert main(["plan", str(path), "--ants", "10", "--iterations", "5", "--cell-size", "2"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"strip: 3x6 cells of 2 m, bayes, seed \d+\n", out)  # the random one
    assert "round 1:" in out and "S*****" in out.replace(".", "*") and "T" in out
    lines = out.splitlines()
    assert lines[1].split()[:4] == ["round", "driven", "m", "minutes"]
    assert lines[2].split()[5] == "14.0"  # route m: 7 steps of 2 m along the top and down


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "nowhere"], "map 'nowhere' is not a file, a bundled map or a map family"),
        (["plan", "farm", "--start", "0,0"], "start (0, 0) is on water"),
        (["plan", "farm", "--start", "x"], "expected ROW,COL like 3,7"),
        (["plan", "farm", "--ants", "0"], "argument --ants: expected 1..1000, got 0"),
        (["plan", "farm", "--rounds", "21"], "argument --rounds: expected 1..20, got 21"),
        (["plan", "farm", "--algorithm", "greedy"], "invalid choice: 'greedy'"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
    ],
)
def test_bad_input_exits_2_with_one_line(args: list[str], message: str) -> None:
    done = fieldant(*args)
    assert done.returncode == 2
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr


def test_a_bad_setting_stops_serve_with_one_line_naming_its_variable(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "app.cli", "serve", "--port", "0"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env={**os.environ, "FIELDANT_ROVER_KEEP_OUT_M": "-1", "FIELDANT_DATA_DIR": str(tmp_path)},
    )
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    expected = "setting FIELDANT_ROVER_KEEP_OUT_M: Input should be greater than 0 (got '-1')"
    assert expected in lines[0]


def test_unreachable_target_and_broken_map_file(tmp_path: Path) -> None:
    walled = tmp_path / "walled.txt"
    walled.write_text("S#.\n##.\n..T\n")
    done = fieldant("plan", str(walled))
    assert done.returncode == 2 and "cannot be reached from start (0, 0)" in done.stderr
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 20)
    done = fieldant("plan", str(broken))
    assert done.returncode == 2 and "not a readable image" in done.stderr
    assert len(done.stderr.splitlines()) == 1


def test_a_long_run_shows_progress_on_stderr() -> None:
    done = fieldant("plan", "double-maze", "--iterations", "800", "--patience", "0", "--json")
    assert done.returncode == 0
    assert "iteration " in done.stderr and "best length" in done.stderr
    json.loads(done.stdout)  # progress never leaks into the JSON


def test_simulate_a_season_against_its_baselines(tmp_path: Path) -> None:
    done = fieldant(
        "simulate",
        "farm",
        "--days",
        "4",
        "--ants",
        "10",
        "--iterations",
        "5",
        "--algorithm",
        "day",
        "--algorithm",
        "none",
        "--json",
        "--plots",
        str(tmp_path),
    )
    assert done.returncode == 0, done.stderr
    body = json.loads(done.stdout)
    assert set(body["algorithms"]) == {"day", "none"}
    day, none = (body["algorithms"][a] for a in ("day", "none"))
    assert len(day["days"]) == 4 and none["totals"]["litres"] == 0
    assert day["totals"]["litres"] > 0 and day["totals"]["km"] > 0
    assert day["totals"]["stressed_cell_days"] <= none["totals"]["stressed_cell_days"]
    for name in ("stressed", "litres", "metres", "coverage"):
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = fieldant(
        "simulate", "farm", "--days", "2", "--algorithm", "uniform", "--algorithm", "full"
    )
    assert table.returncode == 0 and "stressed cell-days" in table.stdout
    uniform, full = (line.split() for line in table.stdout.splitlines()[2:4])
    assert uniform[0] == "uniform" and uniform[5] == "+0%" and full[5].startswith("+")
    assert "stressed cell-days: crop cells drier than" in table.stdout
    refused = fieldant("simulate", "farm", "--rover", "boat")
    assert refused.returncode == 2 and "invalid choice: 'boat'" in refused.stderr
    assert len(refused.stderr.splitlines()) == 1


def test_simulate_a_season_driven_by_the_simulated_rover() -> None:
    def totals(rover: str) -> dict[str, float]:
        quick = ["--days", "2", "--ants", "10", "--iterations", "5", "--algorithm", "bayes"]
        done = fieldant("simulate", "farm", *quick, "--rover", rover, "--json")
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)["algorithms"]["bayes"]["totals"]

    planned, driven = totals("none"), totals("sim")
    # The same plans, driven: about the planned water, and more metres (turns, refills).
    assert driven["litres"] == pytest.approx(planned["litres"], rel=0.25)
    assert driven["km"] > planned["km"]


@pytest.mark.slow
def test_bench_prints_its_four_tables_and_the_quality_targets(tmp_path: Path) -> None:
    """``fieldant bench`` as an engineer runs it (one seed, quick): a row for every map,
    ratios to the optimum that are ratios, and the quality targets (seeded, so the same on
    every machine; its speed targets are for the reader, not for a test)."""
    from app.bench import SCALE_MAPS
    from planner.maps import BENCHMARK_MAPS, FARM_MAPS

    out = tmp_path / "bench.md"
    done = fieldant("bench", "--quick", "--seeds", "1", "--markdown", str(out))
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert done.stdout.strip() == text.strip()
    tables: list[list[list[str]]] = []
    for block in re.split(r"\n\s*\n", text):
        lines = [ln for ln in block.splitlines() if ln.startswith("|") and "---" not in ln]
        if lines:
            tables.append([[c.strip() for c in ln.split("|")[1:-1]] for ln in lines[1:]])
    assert len(tables) == 4  # round 1, farm cruises, speed, farm scale
    round_one, farms, speed, scale = tables
    assert [row[0] for row in round_one] == list(BENCHMARK_MAPS)
    for row in round_one:
        optimal, *ratios = row[2:7]
        assert float(optimal) > 0 and all(1.0 <= float(r) < 2.0 for r in ratios), row
    assert {row[0].split()[0] for row in farms if row[0]} == set(FARM_MAPS)
    assert [(row[0], row[1]) for row in scale] == [(f, f"{n}x{n}") for f, n, _ in SCALE_MAPS]
    assert all(1.0 <= float(row[3]) < 1.1 for row in scale), scale
    assert len(speed) == 3
    assert re.search(r"Python [\d.]+, compiled [\d.]+: x\d+ faster", text)
    assert re.search(r"Targets: round 1 met; farm coverage met; speed \w+; farm scale \w+\.", text)


def test_sim_rover_help_shows_every_default() -> None:
    done = fieldant("sim-rover", "--help")
    assert done.returncode == 0, done.stderr
    text = " ".join(done.stdout.split())
    for shown in ("(default: udpout://127.0.0.1:14540)", "(default: 2000)", "(default: 1.0)"):
        assert shown in text, shown


def test_plan_leads_with_the_metres_the_rover_drives() -> None:
    done = fieldant("plan", "farm", "--ants", "20", "--iterations", "10", "--seed", "1")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[1].split()[:4] == ["round", "driven", "m", "minutes"]
    row = lines[2].split()
    driven, route = float(row[1]), float(row[5])
    refills = int(row[4])
    # The farm's tank needs refill trips: the drive is longer than the route it serves.
    assert refills > 0 and driven > route
    assert "refill trips included" in done.stdout
