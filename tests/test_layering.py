"""The import structure: ``planner/`` is the pure library, ``app/`` is layered, no circles.

Read statically from the source (every ``import``, including those inside functions and under
``TYPE_CHECKING``), so a circle or an upward import fails here even when no test happens to
import the modules in the order that would break.

``app/`` layers, lowest first; a module may import modules of its own layer or lower ones:

0. errors, net, settings, security (hosts, origins, token), connections (slow clients), lru — no
   other ``app`` module but settings
1. storage (all SQL), options (what a request may tune)
2. worker (planning off the event loop), pool (the bounded worker pool)
3. service (the one layer the REST routes and the scene call)
4. scene (viser)
5. api (FastAPI: main, deps, errors, schemas, convert, routes)
6. cli (one module per command group; ``serve`` starts the API)
"""

from __future__ import annotations

import ast
import fnmatch
import subprocess
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WEB = ("app", "fastapi", "starlette", "uvicorn", "viser")

APP_LAYERS: tuple[tuple[str, ...], ...] = (
    ("app", "app.errors", "app.net", "app.settings", "app.security", "app.connections", "app.lru"),
    ("app.storage", "app.options"),
    ("app.worker", "app.pool", "app.pool.*"),
    ("app.service", "app.service.*", "app.feasibility"),
    ("app.scene", "app.scene.*"),
    ("app.api", "app.api.*"),
    ("app.cli", "app.cli.*"),
)


def module_files(package: str) -> dict[str, Path]:
    """Every module of a top-level package (``app``, ``planner``) by dotted name."""
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imported_names(path: Path, module: str) -> Iterator[str]:
    """Dotted names imported anywhere in the file (``from a import b`` gives ``a`` and ``a.b``)."""
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            yield target
            yield from (f"{target}.{alias.name}" for alias in node.names)


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module → the modules of ``modules`` it imports (itself excluded)."""
    return {
        name: {t for t in imported_names(path, name) if t in modules and t != name}
        for name, path in modules.items()
    }


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def layer_of(module: str) -> int | None:
    for rank, patterns in enumerate(APP_LAYERS):
        if any(fnmatch.fnmatchcase(module, p) for p in patterns):
            return rank
    return None


def describe(edges: Iterable[tuple[str, str]]) -> str:
    return "; ".join(f"{a} imports {b}" for a, b in sorted(edges))


APP = module_files("app")
PLANNER = module_files("planner")


@pytest.mark.parametrize("package", ["app", "planner"])
def test_no_import_circles(package: str) -> None:
    graph = import_graph(module_files(package))
    found = circles(graph)
    detail = [
        f"{' ↔ '.join(c)} ({describe((a, b) for a in c for b in graph[a] if b in c)})"
        for c in found
    ]
    assert not found, "import circle(s): " + " | ".join(detail)


def test_every_app_module_has_a_layer() -> None:
    missing = sorted(m for m in APP if layer_of(m) is None)
    assert not missing, f"add these modules to APP_LAYERS in {Path(__file__).name}: {missing}"


def test_app_imports_point_down_the_layers() -> None:
    graph = import_graph(APP)
    upward = [
        (a, b)
        for a, targets in graph.items()
        for b in targets
        if (la := layer_of(a)) is not None and (lb := layer_of(b)) is not None and lb > la
    ]
    assert not upward, f"upward import(s) in app/: {describe(upward)}"


def test_sql_only_in_storage() -> None:
    users = sorted(
        name
        for name, path in APP.items()
        if any(t.split(".")[0] == "sqlite3" for t in imported_names(path, name))
    )
    assert users == ["app.storage"]


def test_api_schemas_are_built_from_the_planner_only() -> None:
    # Request and response models, separate from the service and the storage they describe.
    package = "app.api.schemas"
    modules = {n: p for n, p in APP.items() if n == package or n.startswith(package + ".")}
    assert len(modules) > 1, "app.api.schemas is a package of modules"
    inside = sorted(
        {
            target
            for name, path in modules.items()
            for target in imported_names(path, name)
            if target.startswith("app") and not target.startswith(package)
        }
    )
    assert inside == []


def test_planner_source_never_imports_app_fastapi_or_viser() -> None:
    bad = [
        (name, target)
        for name, path in PLANNER.items()
        for target in imported_names(path, name)
        if target.split(".")[0] in WEB
    ]
    assert not bad, describe(bad)


def test_importing_all_of_planner_loads_no_web_or_scene_code() -> None:
    modules = sorted(m for m in PLANNER if not m.endswith("__main__"))
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {WEB!r})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == "", f"planner imports {out.stdout.strip()}"


def test_the_checks_catch_a_circle_and_an_upward_import() -> None:
    graph = {"app.a": {"app.b"}, "app.b": {"app.c"}, "app.c": {"app.a"}, "app.d": {"app.a"}}
    assert circles(graph) == [["app.a", "app.b", "app.c"]]
    assert layer_of("app.storage") < layer_of("app.service") < layer_of("app.api.routes.plans")  # type: ignore[operator]
    assert layer_of("app.scene.session") == layer_of("app.scene") == layer_of("app.scene.robot")
    assert layer_of("app.made_up") is None
