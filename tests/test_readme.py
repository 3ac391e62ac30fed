"""The README's "where things are" tables name every module of planner/ and app/."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def entries(folder: str) -> list[str]:
    """Top-level modules (``x.py``) and packages (``x/``) of a folder, as the README writes them."""
    out = []
    for path in sorted((ROOT / folder).iterdir()):
        if path.suffix == ".py" and path.name != "__init__.py":
            out.append(path.name)
        elif path.is_dir() and (path / "__init__.py").is_file():
            out.append(f"{path.name}/")
    return out


@pytest.mark.parametrize("folder", ["planner", "app", "examples"])
def test_every_module_is_in_the_readme(folder: str) -> None:
    missing = [name for name in entries(folder) if f"`{name}`" not in README]
    assert not missing, f"README.md does not mention these {folder}/ entries: {missing}"
