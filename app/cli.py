"""The ``fieldant`` command line: ``plan`` a cruise, ``serve``, ``bench`` the planner,
``backup`` and ``restore`` the database.

Bad input exits with code 2 and one line on stderr saying what is wrong.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from pydantic import ValidationError

from app.limits import LIMITS, random_seed
from planner import Cell, ColonyParams, FieldGrid, PlannerError, PlanParams, drought_truth, plan
from planner.maps import BENCHMARK_MAPS, FARM_MAPS, bundled_map, bundled_maps, generate
from planner.season import ALGORITHMS as SEASON_ROUTINES


class UsageError(Exception):
    """Bad command-line input; printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _cell(text: str) -> Cell:
    try:
        r, c = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROW,COL like 3,7, got {text!r}") from None
    return (r, c)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _bounded(lo: int, hi: int) -> Callable[[str], int]:
    def whole(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected {lo}..{hi}, got {value}")
        return value

    return whole


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fieldant", description="Precision-irrigation planning for farm rovers.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("plan", help="plan irrigation cruises on a map")
    p.add_argument(
        "map",
        help="a map file (text, PNG/JPEG, JSON), a bundled map "
        f"({', '.join(bundled_maps()) or 'none'}) or a generated family "
        f"({', '.join([*BENCHMARK_MAPS, *FARM_MAPS])})",
    )
    p.add_argument("--start", type=_cell, help="start cell ROW,COL (default: the map's S)")
    p.add_argument("--target", type=_cell, help="target cell ROW,COL (default: the map's T)")
    # The same limits and defaults as the API's plan request (app.limits).
    p.add_argument(
        "--rounds", type=_bounded(1, LIMITS.rounds), default=1, help="cruises to plan (default 1)"
    )
    p.add_argument(
        "--ants", type=_bounded(1, LIMITS.ants), default=100, help="ants an iteration (default 100)"
    )
    p.add_argument(
        "--iterations", type=_bounded(1, LIMITS.iterations), default=100, help="default 100"
    )
    p.add_argument(
        "--patience",
        type=_bounded(0, LIMITS.iterations),
        default=30,
        help="end a round once its best route has not improved for this many iterations "
        "(default 30; 0 runs every iteration)",
    )
    p.add_argument(
        "--seed", type=_bounded(0, LIMITS.seed), help="seed (default: a random one, printed)"
    )
    p.add_argument(
        "--simulate-readings",
        action="store_true",
        help="give later rounds the readings a simulated sensor takes along earlier rounds "
        "(without it, round N knows what the service knows: nothing is measured before a "
        "cruise is driven)",
    )
    p.add_argument("--algorithm", choices=["bayes", "classic"], default="bayes")
    p.add_argument("--cell-size", type=_positive_float, help="cell edge in metres")
    p.add_argument("--size", type=_cell, help="grid ROWS,COLS an image is scaled to")
    p.add_argument("--json", action="store_true", help="print one JSON object")

    m = sub.add_parser(
        "simulate", help="a season on a map: FieldAnt's irrigation day against the baselines"
    )
    m.add_argument("map", help="a map file, a bundled map or a generated family (as plan)")
    m.add_argument("--days", type=_bounded(1, 365), default=30, help="days (default 30)")
    m.add_argument(
        "--algorithm",
        choices=list(SEASON_ROUTINES),
        action="append",
        help="simulate this routine (repeat for more; default day, uniform, full, none, "
        "classic and oracle, on the same weather): day = FieldAnt's irrigation day, "
        "uniform = the farmer's ET replacement, full = a full root zone daily, oracle = "
        "knows the truth, bayes/classic = one colony cruise a day start to target",
    )
    m.add_argument("--seed", type=_bounded(0, LIMITS.seed), default=0, help="default 0")
    m.add_argument(
        "--rover",
        choices=["none", "sim"],
        default="none",
        help="sim: the simulated rover drives each colony cruise, and its track waters the field",
    )
    m.add_argument(
        "--probes",
        type=_bounded(0, 10_000),
        default=10,
        help="fixed probes on crop cells, each read every morning (default 10)",
    )
    m.add_argument("--start", type=_cell, help="start cell ROW,COL (default: the map's S)")
    m.add_argument("--target", type=_cell, help="target cell ROW,COL (default: the map's T)")
    m.add_argument(
        "--ants", type=_bounded(1, LIMITS.ants), default=30, help="ants a cruise (default 30)"
    )
    m.add_argument(
        "--iterations",
        type=_bounded(1, LIMITS.iterations),
        default=30,
        help="colony iterations a cruise (default 30)",
    )
    m.add_argument("--cell-size", type=_positive_float, help="cell edge in metres")
    m.add_argument("--size", type=_cell, help="grid ROWS,COLS an image is scaled to")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    m.add_argument("--plots", type=Path, help="write PNG plots of the daily series here")

    s = sub.add_parser("serve", help="run the web service and dashboard")
    s.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    s.add_argument("--port", type=int, default=8000, help="port (default 8000)")

    sub.add_parser("sim-rover", help="run a simulated PX4 rover (see fieldant sim-rover -h)")
    sub.add_parser("sim-sensor", help="a simulated drought sensor for PX4 SITL (see -h)")

    k = sub.add_parser("backup", help="copy the database consistently (the server may run)")
    k.add_argument("path", type=Path, help="the new backup file")
    r = sub.add_parser("restore", help="replace the database with a backup (server stopped)")
    r.add_argument("path", type=Path, help="a file written by fieldant backup")

    b = sub.add_parser("bench", help="benchmark the planner on every benchmark map")
    b.add_argument("--quick", action="store_true", help="fewer seeds and smaller runs")
    b.add_argument("--seeds", type=int, help="seeds per map (default 5, quick 2)")
    b.add_argument("--markdown", type=Path, help="also write the tables to this file")
    return parser


def _load(args: argparse.Namespace) -> FieldGrid:
    source = str(args.map)
    if Path(source).exists():
        from planner import load_map

        field = load_map(source, shape=args.size, cell_size=args.cell_size)
    elif source in bundled_maps():
        field = bundled_map(source)
    elif source in BENCHMARK_MAPS or source in FARM_MAPS:
        field = generate(source, seed=args.seed)
    else:
        raise UsageError(f"map {source!r} is not a file, a bundled map or a map family")
    if args.cell_size is not None and field.cell_size != args.cell_size:
        field = FieldGrid(field.terrain, args.cell_size, field.start, field.target, field.name)
    return field


class _Progress:
    """Progress on stderr once a run has taken more than a second, at most once a second."""

    def __init__(self) -> None:
        self.began = time.monotonic()
        self.shown = 0.0

    def __call__(self, done: int, total: int, best: float) -> None:
        now = time.monotonic()
        if now - self.began > 1.0 and now - self.shown > 1.0:
            self.shown = now
            sys.stderr.write(f"\riteration {done}/{total}, best length {best:.2f}   ")
            sys.stderr.flush()

    def finish(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


def _plan(args: argparse.Namespace) -> int:
    from app.report import plan_to_dict, round_table, route_picture

    if args.seed is None:  # the map families are generated from it too
        args.seed = random_seed()

    field = _load(args)
    start = args.start or field.start
    target = args.target or field.target
    if start is None or target is None:
        raise UsageError("give --start and --target (the map marks no S or T)")
    colony = ColonyParams(ants=args.ants, iterations=args.iterations, patience=args.patience)
    params = PlanParams(colony=colony)
    progress = _Progress()
    result = plan(
        field,
        start,
        target,
        rounds=args.rounds,
        algorithm=args.algorithm,
        params=params,
        seed=args.seed,
        truth=drought_truth(field, args.seed) if args.simulate_readings else None,
        callback=progress,
    )
    progress.finish()
    if args.json:
        print(json.dumps(plan_to_dict(field, result)))
        return 0
    print(
        f"{field.name or args.map}: {field.shape[0]}x{field.shape[1]} cells of "
        f"{field.cell_size:g} m, {args.algorithm}, seed {args.seed}"
    )
    print(round_table(field, result))
    for r in result.rounds:
        print(f"\nround {r.round}:")
        print(route_picture(field, r))
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from app.season import ALGORITHMS, render, run_season, write_plots

    field = _load(args)
    start = args.start or field.start
    target = args.target or field.target
    if start is None or target is None:
        raise UsageError("give --start and --target (the map marks no S or T)")
    runs = run_season(
        field,
        field.check_cell(start, "start"),
        field.check_cell(target, "target"),
        algorithms=tuple(dict.fromkeys(args.algorithm or ALGORITHMS)),
        days=args.days,
        seed=args.seed,
        colony=ColonyParams(ants=args.ants, iterations=args.iterations),
        rover=args.rover,
        probes=args.probes,
    )
    name = field.name or args.map
    crop_cells = int(field.crop.sum())
    print(render(name, runs, as_json=args.json, seed=args.seed, crop_cells=crop_cells))
    if args.plots is not None:
        for path in write_plots(runs, args.plots, name):
            print(f"wrote {path}", file=sys.stderr)
    return 0


def _backup(command: str, path: Path) -> int:
    from app.backup import BackupError, backup, restore
    from app.config import get_settings

    url = get_settings().sqlalchemy_url
    try:
        if command == "backup":
            size = backup(url, path)
            print(f"backed up {url} to {path} ({size} bytes)")
        else:
            revision = restore(url, path)
            print(f"restored {path} (schema {revision}) into {url}, migrated to the current schema")
    except BackupError as exc:
        raise UsageError(str(exc)) from None
    return 0


def _settings_problem(exc: ValidationError) -> str:
    """The first bad setting in the words an operator sets it with (its variable)."""
    first = exc.errors()[0]
    name = "FIELDANT_" + "_".join(str(part) for part in first["loc"]).upper()
    return f"setting {name}: {first['msg']} (got {first.get('input')!r})"


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list[:1] == ["sim-rover"]:
        from app.rover.sim import main as sim_main

        return sim_main(args_list[1:])
    if args_list[:1] == ["sim-sensor"]:
        from app.rover.sim.sensor import main as sensor_main

        return sensor_main(args_list[1:])
    try:
        args = build_parser().parse_args(argv)
        if args.command == "plan":
            return _plan(args)
        if args.command == "simulate":
            return _simulate(args)
        if args.command == "serve":
            from app.serve import TokenError, serve

            try:
                return serve(host=args.host, port=args.port)
            except TokenError as exc:
                raise UsageError(str(exc)) from None
        if args.command in ("backup", "restore"):
            return _backup(args.command, args.path)
        from app.bench import run_bench

        return run_bench(quick=args.quick, seeds=args.seeds, markdown=args.markdown)
    except (UsageError, PlannerError) as exc:
        print(f"fieldant: error: {exc}", file=sys.stderr)
        return 2
    except ValidationError as exc:
        if exc.title != "Settings":
            raise
        print(f"fieldant: error: {_settings_problem(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head`: not an error of ours
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("fieldant: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
