"""Tests for planner.presets: the YCB presets of assets/objects.json and container specs."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from planner.containers import Container
from planner.errors import ContainerError, InvalidInputError, PlannerError, UnknownPresetError
from planner.presets import OBJECTS_PATH, _read_presets, get_preset, load_presets, parse_container

NAMES = [
    "tomato_soup_can",
    "potted_meat_can",
    "master_chef_can",
    "chips_can",
    "cracker_box",
    "sugar_box",
    "bowl",
    "plate",
    "pitcher",
    "skillet",
]

# REFERENCE §5 dimensions [cm]: footprint (x range, y range) and height range. Round objects
# give the diameter for both; a, b must be half of them, h within the height range.
REFERENCE_CM = {
    "tomato_soup_can": ((6.4, 6.7), (6.4, 6.7), (10.0, 10.2)),
    "potted_meat_can": ((10.2, 10.2), (5.9, 5.9), (8.4, 8.4)),
    "master_chef_can": ((10.2, 10.2), (10.2, 10.2), (14.0, 14.0)),
    "chips_can": ((7.5, 7.9), (7.5, 7.9), (24.2, 24.2)),
    "cracker_box": ((16.4, 16.4), (7.2, 7.2), (21.4, 21.4)),
    "sugar_box": ((8.7, 8.7), (3.9, 3.9), (17.0, 17.0)),
    "bowl": ((15.9, 15.9), (15.9, 15.9), (5.3, 5.3)),
    "plate": ((25.8, 25.8), (25.8, 25.8), (2.4, 2.4)),
}
BOXES = {"potted_meat_can", "cracker_box", "sugar_box"}


def within(value_m: float, range_cm: tuple[float, float], scale: float) -> bool:
    lo, hi = range_cm
    return scale * lo / 100.0 - 1e-9 <= value_m <= scale * hi / 100.0 + 1e-9


def test_all_ten_presets_load() -> None:
    presets = load_presets()
    assert sorted(presets) == sorted(NAMES)
    for name, preset in presets.items():
        assert preset.name == name
        assert isinstance(preset.container, Container)
        assert preset.role in ("primary", "passive", "either")
        assert preset.display_name and preset.source


@pytest.mark.parametrize("name", sorted(REFERENCE_CM))
def test_preset_sizes_match_the_reference(name: str) -> None:
    c = get_preset(name).container
    x_cm, y_cm, h_cm = REFERENCE_CM[name]
    assert within(c.a, x_cm, 0.5), (name, c.a)
    assert within(c.b, y_cm, 0.5), (name, c.b)
    assert within(c.h, h_cm, 1.0), (name, c.h)
    if name in BOXES:
        assert c.n >= 8.0
    else:
        assert c.n == 2.0


def test_soup_can_and_bowl_numbers() -> None:
    can = get_preset("tomato_soup_can").container
    assert can.a == pytest.approx(0.033, abs=0.0005)
    assert can.h == pytest.approx(0.101, abs=0.001)
    assert get_preset("bowl").role == "passive"


def test_estimated_presets_say_so() -> None:
    for name in ("pitcher", "skillet"):
        assert "estimate" in get_preset(name).source
    assert get_preset("pitcher").container.h == pytest.approx(0.24)
    assert get_preset("skillet").container.a == pytest.approx(0.135)


def test_asset_file_is_the_source_of_truth() -> None:
    raw = json.loads(OBJECTS_PATH.read_text(encoding="utf-8"))["objects"]
    for name, entry in raw.items():
        c = get_preset(name).container
        assert (c.a, c.b, c.n, c.h) == (entry["a"], entry["b"], entry["n"], entry["h"])


def test_load_presets_returns_a_fresh_mapping() -> None:
    load_presets().pop("bowl")
    assert "bowl" in load_presets()


def test_unknown_preset_lists_the_choices() -> None:
    with pytest.raises(UnknownPresetError) as info:
        get_preset("teapot")
    assert isinstance(info.value, InvalidInputError)
    assert info.value.choices == sorted(NAMES)
    for name in NAMES:
        assert name in str(info.value)


def test_parse_container_numbers_and_names() -> None:
    assert parse_container("0.03,0.03,2,0.1") == Container(0.03, 0.03, 2.0, 0.1)
    assert parse_container(" 0.05 , 0.02, 8 ,0.12 ") == Container(0.05, 0.02, 8.0, 0.12)
    assert parse_container("bowl") == get_preset("bowl").container
    assert parse_container(" plate ") == get_preset("plate").container


@pytest.mark.parametrize(
    ("spec", "error", "match"),
    [
        ("0.03,0.03,2", InvalidInputError, "has 3 values; expected 4"),
        ("0.03,0.03,2,0.1,0.2", InvalidInputError, "has 5 values"),
        ("0.03,abc,2,0.1", InvalidInputError, "b = 'abc' is not a number"),
        ("0.03,,2,0.1", InvalidInputError, "b = '' is not a number"),
        ("0.03,0.03,2,5", ContainerError, "container h = 5.0 m"),
        ("nan,0.03,2,0.1", ContainerError, "finite"),
        ("teapot", UnknownPresetError, "choose one of"),
    ],
)
def test_parse_container_rejects_bad_specs(spec: str, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        parse_container(spec)


BAD_OBJECTS: list[tuple[str, Callable[[dict[str, Any]], None], str]] = [
    ("missing role", lambda d: d["objects"]["bowl"].pop("role"), "'objects.bowl.role' is missing"),
    (
        "unknown role",
        lambda d: d["objects"]["bowl"].update(role="lid"),
        "'objects.bowl.role' must be one of 'primary', 'passive', 'either', got 'lid'",
    ),
    (
        "string size",
        lambda d: d["objects"]["bowl"].update(a="big"),
        "'objects.bowl.a' must be a finite number, got 'big'",
    ),
    (
        "misspelt key",
        lambda d: d["objects"]["bowl"].update(wal_m=0.01),
        "unknown key(s) 'objects.bowl.wal_m' in 'objects.bowl'; allowed: display_name, a,",
    ),
    (
        "size out of range",
        lambda d: d["objects"]["bowl"].update(h=5),
        "bad value in 'objects.bowl': container h = 5.0 m",
    ),
    ("no presets", lambda d: d.update(objects={}), "'objects' must be a non-empty object"),
]


@pytest.mark.parametrize(
    ("change", "message"), [c[1:] for c in BAD_OBJECTS], ids=[c[0] for c in BAD_OBJECTS]
)
def test_a_broken_objects_file_names_file_key_and_problem(
    change: Callable[[dict[str, Any]], None], message: str, tmp_path: Path
) -> None:
    data = json.loads(OBJECTS_PATH.read_text(encoding="utf-8"))
    change(data)
    path = tmp_path / "objects.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(PlannerError) as info:
        _read_presets(path)
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)


def test_the_objects_file_is_read_once_for_containers_and_tools(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import planner.presets as presets

    reads: list[Path] = []

    def counted(path: Path) -> Any:
        reads.append(path)
        return _read_presets(path)

    monkeypatch.setattr(presets, "_read_presets", counted)
    presets._objects_file.cache_clear()
    try:
        assert "bowl" in presets.load_presets() and "spoon" in presets.load_tool_presets()
        assert presets.get_tool_preset("spoon").name == "spoon"
        assert reads == [OBJECTS_PATH]
    finally:
        presets._objects_file.cache_clear()  # the next test reads the real file again
