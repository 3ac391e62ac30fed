"""Helpers of the study tests: tiny configs, CSV rows as comparable multisets."""

from __future__ import annotations

import csv
import json
from collections import Counter
from pathlib import Path
from typing import Any

from planner.study import Study, load_study, run_experiment

REPO = Path(__file__).resolve().parents[2]
PAPER_CONFIG = REPO / "assets" / "experiments" / "paper.json"
DEMO1 = REPO / "assets" / "demonstrations" / "demo1_soup_can_bowl"
# Columns that legitimately differ between two runs of the same instances.
TIMING_COLUMNS = ("planning_time_s",)
FLOAT_COLUMNS = ("max_tilt_outside_deg", "lip_angle_deg", "lift_m")


def tiny_config_dict(**changes: Any) -> dict[str, Any]:
    """The paper config cut to 2 groups × 2 n values × 1 instance."""
    data = json.loads(PAPER_CONFIG.read_text(encoding="utf-8"))
    data.update(
        name="tiny",
        n_values=[2.0, 4.0],
        instances_per_n=1,
        max_attempts=4,
        passive_categories=["fat_short"],
        primary_categories=["fat_short", "thin_tall"],
    )
    data.update(changes)
    return data


def many_config_dict(**changes: Any) -> dict[str, Any]:
    """Shipped demonstrations #1 and #2 (a glob) × both lip rules, 1 group × 1 instance."""
    data = tiny_config_dict(n_values=[2.0], primary_categories=["fat_short"], max_attempts=3)
    del data["demonstration"]
    data.update(
        demonstrations=["assets/demonstrations/demo[12]_*"], lip_rules=["paper", "demonstration"]
    )
    data.update(changes)
    return data


def write_config(folder: Path, data: dict[str, Any], name: str = "config.json") -> Path:
    path = folder / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def run_study(
    folder: Path, data: dict[str, Any], name: str, workers: int, instances: int
) -> tuple[Study, Path]:
    """The study of config ``data`` (written to ``folder/name``) run into
    ``folder/results.csv`` with ``workers`` processes, uninterrupted, all of its
    ``instances`` written."""
    study = load_study(write_config(folder, data, name))
    results = folder / "results.csv"
    summary = run_experiment(study, results, workers=workers, progress=False)
    assert summary.complete and not summary.interrupted
    assert summary.written == study.instance_count == instances
    return study, results


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _cell_key(column: str, text: str) -> str:
    # Floats from two processes can differ in the last bit (numpy picks SIMD kernels by
    # memory alignment); 10 significant digits is far below any physical meaning.
    if column in FLOAT_COLUMNS and text:
        return f"{float(text):.10g}"
    return text


def comparable(rows: list[dict[str, str]]) -> Counter[tuple[tuple[str, str], ...]]:
    """Rows as a multiset, without the timing columns."""
    return Counter(
        tuple((k, _cell_key(k, v)) for k, v in sorted(r.items()) if k not in TIMING_COLUMNS)
        for r in rows
    )


def copy_demo(target: Path, source: Path = DEMO1) -> Path:
    target.mkdir(parents=True)
    for f in source.iterdir():
        (target / f.name).write_bytes(f.read_bytes())
    return target


SCOOP_CONFIG = REPO / "assets" / "experiments" / "scoop.json"


def tiny_scoop_config_dict(**changes: Any) -> dict[str, Any]:
    """The scoop config cut to 1 passive category × 2 tools × 1 n value × 1 instance."""
    data = json.loads(SCOOP_CONFIG.read_text(encoding="utf-8"))
    data.pop("$schema", None)
    data.update(
        name="tiny scoop",
        n_values=[2.0],
        instances_per_n=1,
        max_attempts=3,
        candidate_search=False,
        passive_categories=["fat_short"],
    )
    data["tools"] = {k: data["tools"][k] for k in ("spoon", "cup")}
    data.update(changes)
    return data
