"""``motion-transfer library evaluate`` and ``plan --library``: bad input is one line and exit
status 2; the parser's written-out defaults are the planner's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli import main
from app.cli.library import DEFAULTS
from planner.library.bounds import BoundMethod
from planner.library.config import DEFAULT_CONFIDENCE
from planner.library.plan import LibraryBudget
from planner.library.sampling import DEFAULT_SIZE_SPREAD, DEFAULT_YAW_RANGE_DEG

EVALUATE = ["library", "evaluate", "demo1_soup_can_bowl", "--primary", "chips_can"]


def test_parser_defaults_are_the_planners() -> None:
    budget = LibraryBudget()
    assert {
        "confidence": DEFAULT_CONFIDENCE,
        "bound": BoundMethod.CLOPPER_PEARSON.value,
        "bounds": tuple(m.value for m in BoundMethod),
        "size_spread": DEFAULT_SIZE_SPREAD,
        "yaw_range_deg": DEFAULT_YAW_RANGE_DEG,
        "max_recordings": budget.max_recordings,
        "max_plans": budget.max_plans,
    } == DEFAULTS


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["library", "evaluate", "nowhere/*", "--primary", "bowl", "--passive", "bowl"],
            "matches no demonstration folder",
        ),
        ([*EVALUATE, "--passive", "bowl", "--regions", "4by4"], "regions must be NXxNY"),
        ([*EVALUATE, "--passive", "bowl", "--regions", "0x4"], "grid nx"),
        ([*EVALUATE, "--passive", "bowl", "--confidence", "1.5"], "confidence"),
        ([*EVALUATE, "--passive", "bowl", "--yaw-range", "10"], "--yaw-range"),
        ([*EVALUATE, "--passive", "bowl", "--yaw-range", "20,10"], "yaw range"),
        ([*EVALUATE, "--passive", "bowl", "--size-spread", "0.9"], "size spread"),
        ([*EVALUATE, "--passive", "teapot"], "teapot"),
        ([*EVALUATE, "--passive", "bowl", "--instances-per-region", "0"], "instances per region"),
        ([*EVALUATE, "--passive", "bowl", "--max-recordings", "0"], "max_recordings"),
        ([*EVALUATE, "--passive", "bowl", "--backend", "local", "--address", "x:1"], "address"),
        (
            ["plan", "--library", "demo1_soup_can_bowl", "--primary", "bowl", "--passive", "bowl"],
            "--library needs --x, --y",
        ),
        (["plan", "demo1_soup_can_bowl", "--library", "demo1_soup_can_bowl"], "one of the two"),
        (["plan"], "one of the two"),
        (["plan", "demo1_soup_can_bowl", "--coverage", "c.json"], "--coverage"),
        (
            [
                "plan",
                "--library",
                "demo1_soup_can_bowl",
                "--primary",
                "bowl",
                "--passive",
                "bowl",
                "--x",
                "0.9",
                "--y",
                "0",
                "--method",
                "both",
            ],
            "one --method",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main([*args, "--out", str(tmp_path / "out")] if args[0] == "library" else args)
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("motion-transfer: error:") and err.count("\n") == 1, err
    assert message in err


def test_plan_from_a_library_names_the_recording_it_used(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    code = main(
        [
            "plan",
            "--library",
            "demo1_soup_can_bowl",
            "demo3_soup_can_bowl_side_left",
            "--primary",
            "tomato_soup_can",
            "--passive",
            "bowl",
            "--x",
            "0.8",
            "--y",
            "0.3",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    doc = json.loads(out.read_text())
    attempts = doc["library"]["attempts"]
    assert doc["demonstration"] in {"demo1_soup_can_bowl", "demo3_soup_can_bowl_side_left"}
    assert [a["taken"] for a in attempts].count(True) == 1
    taken = next(a for a in attempts if a["taken"])
    assert taken["demonstration"] == doc["demonstration"]
    assert (doc["report"]["export_refusal"] is None) == doc["library"]["passed"]
    assert doc["library"]["passed"] == (taken["outcome"] == "passed")


def test_plan_from_a_library_times_its_plan_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The JSON's timing and its library section come from one TOPP-RA of the plan (the
    library document is given the timing), and without --out nothing is timed."""
    import planner.timing

    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", "")  # every timing computed
    timed: list[int] = []
    time_parametrize = planner.timing.time_parametrize

    def counted(q: object, speed: float = 0.3) -> planner.timing.Timing:
        timed.append(1)
        return time_parametrize(q, speed)  # type: ignore[arg-type]

    monkeypatch.setattr(planner.timing, "time_parametrize", counted)
    argv = ["plan", "--library", "demo1_soup_can_bowl", "--primary", "tomato_soup_can"]
    argv += ["--passive", "bowl", "--x", "0.8", "--y", "0.3"]
    assert main([*argv, "--out", str(tmp_path / "plan.json")]) in (0, 1)
    assert len(timed) == 1
    assert "library" in json.loads((tmp_path / "plan.json").read_text())
    assert main(argv) in (0, 1) and len(timed) == 1
