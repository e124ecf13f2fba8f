"""The layers' boundaries, read from the source: what may import what.

`planner/` is a numerical library and knows nothing of the web or SQL; the app uses the
planner through its API (`planner.__all__`) and the modules the planner's docstring names
public. `app/bench.py` is the exception it names: the benchmark times the internals.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parents[1]
PUBLIC = {
    "planner",
    "planner.vehicle",
    "planner.route",
    "planner.clearance",
    "planner.dubins",
    "planner.maps",
    "planner.season",
    "planner.balance",
    "planner.day",
}


def imports(folder: str) -> list[tuple[Path, str, list[str]]]:
    """(file, module, names) for every import statement under ``folder``."""
    found = []
    for path in sorted((ROOT / folder).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found += [(path, alias.name, []) for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                found.append((path, node.module, [a.name for a in node.names]))
    return found


def test_the_planner_imports_nothing_of_the_web_or_sql() -> None:
    banned = ("app", "fastapi", "starlette", "sqlalchemy", "pydantic", "uvicorn", "mavsdk")
    bad = [
        f"{p.relative_to(ROOT)}: {m}" for p, m, _ in imports("planner") if m.split(".")[0] in banned
    ]
    assert bad == []


def test_the_app_uses_the_planners_api_and_public_modules_only() -> None:
    import planner

    bad = []
    for path, module, names in imports("app"):
        if path.name == "bench.py" or not (module == "planner" or module.startswith("planner.")):
            continue
        if module not in PUBLIC:
            bad.append(f"{path.relative_to(ROOT)}: {module}")
        elif module == "planner":
            bad += [
                f"{path.relative_to(ROOT)}: planner.{n}" for n in names if n not in planner.__all__
            ]
    assert bad == []


def test_errors_are_plain_python() -> None:
    # Services and every planning worker import app.errors: FastAPI stays out of it.
    found = imports("app")
    assert any(m.startswith("fastapi") for _, m, _ in found)  # the scan sees FastAPI at all
    errors = [m for p, m, _ in found if p == ROOT / "app" / "errors.py"]
    assert errors and not [m for m in errors if m.split(".")[0] in ("fastapi", "starlette")]
