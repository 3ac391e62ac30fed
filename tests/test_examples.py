"""The numbered examples run: each has a docstring and a ``main()`` that returns 0."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ARGS = {
    "01_plan_one_instance": [],
    "02_compare_methods": [],
    "03_small_study": ["--instances", "2", "--seed", "3"],
    "04_minimal_scene": ["--port", "0", "--seconds", "0.2"],
}


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_example_is_listed_numbered_and_documented() -> None:
    names = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    assert names == sorted(ARGS)
    for name in names:
        tree = ast.parse((EXAMPLES / f"{name}.py").read_text(encoding="utf-8"))
        assert ast.get_docstring(tree), name
        assert any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body), name


@pytest.mark.parametrize("name", sorted(ARGS))
def test_example_runs(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert load(name).main(ARGS[name]) == 0
    out = capsys.readouterr().out
    expected = {
        "01_plan_one_instance": "pours in          True",
        "02_compare_methods": "baseline",
        "03_small_study": "cframe    reached",
        "04_minimal_scene": "scene: http://127.0.0.1:",
    }[name]
    assert expected in out, out
