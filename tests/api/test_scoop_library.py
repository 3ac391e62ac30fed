"""Scooping and the library of demonstrations through the REST API: the task kind of a
demonstration (detected, declared), scoop plans and their checks, the wrong kind refused,
plans from a library, and library evaluations as background jobs."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from tasks.scoop_fixture import make_scoop

from api.support import demo_files, make_settings, plan_body
from app.api.main import create_app
from planner.demonstration import write_demonstration
from planner.robot import load_left_arm

SCOOP_POSE = {"x": 0.85, "y": 0.35, "yaw": 0.0}  # where make_scoop's bowl stands


@pytest.fixture(scope="module")
def scoop_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A scoop with its tool declared in task.json (its task not), and one without task.json."""
    arm = load_left_arm()
    root = tmp_path_factory.mktemp("scoops")
    with_tool, bare = root / "with_tool", root / "bare"
    write_demonstration(with_tool, make_scoop(arm))
    write_demonstration(bare, make_scoop(arm, declare_tool=False))
    (bare / "task.json").unlink()
    return {"with_tool": with_tool, "bare": bare}


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = make_settings(tmp_path_factory.mktemp("data"), plan_timeout_s=120.0)
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture(scope="module")
def scoop(api: TestClient, scoop_dirs: dict[str, Path]) -> dict[str, Any]:
    """The scoop uploaded with its task.json (tool declared, task detected)."""
    r = api.post(
        "/api/demonstrations", data={"name": "scoop"}, files=demo_files(scoop_dirs["with_tool"])
    )
    assert r.status_code == 201, r.text
    return dict(r.json())


def _scoop_plan(demo_id: int, **extra: Any) -> dict[str, Any]:
    return plan_body(
        **{
            "demonstration_id": demo_id,
            "primary": {"preset": "tomato_soup_can"},
            "passive": {"preset": "bowl"},
            "passive_pose": SCOOP_POSE,
            **extra,
        }
    )


# ------------------------------------------------------------------------------- task kinds


def test_a_scoop_upload_is_detected_with_its_evidence_and_declared_tool(
    api: TestClient, scoop: dict[str, Any]
) -> None:
    assert scoop["task"] == "scoop"
    rec = scoop["recognition"]
    assert rec["declared"] is False and rec["ambiguous"] is False
    assert rec["detected"] == "scoop"
    assert "below the passive's rim" in rec["evidence"] or "went" in rec["evidence"]
    assert rec["description"].startswith("scoop (detected: ")
    tool = scoop["tool"]
    assert tool["estimated"] is False and tool["shape"] == "spoon"
    assert tool["description"].startswith("spoon: bowl")
    assert scoop["warnings"] == []
    # The list and the detail say the same; the shipped ones are pours without a tool.
    listed = {d["id"]: d for d in api.get("/api/demonstrations").json()}
    assert listed[scoop["id"]]["task"] == "scoop"
    assert listed[scoop["id"]]["tool"]["description"] == tool["description"]
    assert listed[1]["task"] == "pour" and listed[1]["tool"] is None
    assert listed[1]["recognition"]["detected"] == "pour"
    detail = api.get(f"/api/demonstrations/{scoop['id']}").json()
    assert detail["recognition"] == rec


def test_an_upload_declares_the_task_with_the_task_field_and_the_tool_is_estimated(
    api: TestClient, scoop_dirs: dict[str, Path]
) -> None:
    files = demo_files(scoop_dirs["bare"], with_task=False)
    r = api.post(
        "/api/demonstrations", data={"name": "declared scoop", "task": "scoop"}, files=files
    )
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["task"] == "scoop"
    assert body["recognition"]["declared"] is True
    assert body["recognition"]["description"].startswith("scoop (declared; the recording: ")
    assert body["tool"]["estimated"] is True
    assert "(estimated" in body["tool"]["description"]


def test_task_kind_beside_a_task_json_declares_it_and_a_contradiction_is_422(
    api: TestClient, scoop_dirs: dict[str, Path]
) -> None:
    folder = scoop_dirs["with_tool"]
    r = api.post(
        "/api/demonstrations",
        data={"name": "declared with tool", "task_kind": "scoop"},
        files=demo_files(folder),
    )
    assert r.status_code == 201, r.text
    assert r.json()["recognition"]["declared"] is True
    assert r.json()["tool"]["estimated"] is False
    text = json.dumps({**json.loads((folder / "task.json").read_text()), "task": "pour"})
    r = api.post(
        "/api/demonstrations",
        data={"name": "contradiction", "task_kind": "scoop"},
        files=demo_files(folder, task=text),
    )
    assert r.status_code == 422
    assert "declares task 'pour', but the upload declares 'scoop'" in r.json()["detail"]


def test_a_scoop_plan_reports_the_scoop_checks_and_exports_only_when_they_pass(
    api: TestClient, scoop: dict[str, Any]
) -> None:
    r = api.post("/api/plans", json=_scoop_plan(scoop["id"], tool={"preset": "spoon"}))
    assert r.status_code == 201, r.text
    report = r.json()["report"]
    assert report["task"] == "scoop"
    assert report["tool"].startswith("spoon")
    assert report["tool_estimated"] is False
    assert report["level_tolerance_deg"] > 0
    assert report["tip_enters"] is True and report["tip_depth_m"] > 0
    scoop_passed = (
        report["reached_goal"]
        and report["collision_free"]
        and report["table_collision_free"]
        and report["tip_enters"]
        and report["carried_level"]
    )
    assert (report["export_refusal"] is None) == scoop_passed
    csv = api.get(f"/api/plans/{r.json()['id']}/csv")
    assert csv.status_code == (200 if scoop_passed else 409)
    # Into a cup too small for the spoon, the scoop reaches its poses but fails its checks:
    # the CSV is refused with the scoop's reason, unless forced.
    small = {"a": 0.03, "b": 0.03, "n": 2.0, "h": 0.03}
    body = _scoop_plan(scoop["id"], passive=small, method="baseline")
    failed = api.post("/api/plans", json=body).json()
    assert failed["report"]["reached_goal"] is True
    assert failed["report"]["tip_enters"] is False
    refusal = failed["report"]["export_refusal"]
    assert "its tip does not reach the contents" in refusal
    csv = api.get(f"/api/plans/{failed['id']}/csv")
    assert csv.status_code == 409
    assert "its tip does not reach the contents" in csv.json()["detail"]
    forced = api.get(f"/api/plans/{failed['id']}/csv", params={"force": "true"})
    assert forced.status_code == 200
    assert "its tip does not reach" in forced.headers["x-motion-transfer-unchecked"]


def test_a_plan_of_the_wrong_kind_is_422_with_the_kinds_message(
    api: TestClient, scoop: dict[str, Any]
) -> None:
    # A scoop planned as a pour: refused with the pour's words and the recognition's
    # evidence. (A pour declared a scoop is planned as one: the planner's recognition does
    # not rule a scoop out from a pour's signature, a longer tool could reach the contents.)
    for path in ("/api/plans", "/api/plans/compare"):
        body = _scoop_plan(scoop["id"], task="pour")
        if path.endswith("compare"):
            del body["method"]
        r = api.post(path, json=body)
        assert r.status_code == 422, r.text
        detail = r.json()["detail"]
        assert "is not a pour into its passive" in detail
        assert "declared a pour, but the recording looks like a scoop" in detail
    feasibility = {
        "demonstration_id": scoop["id"],
        "primary": {"preset": "tomato_soup_can"},
        "passive": {"preset": "bowl"},
        "grid": {"nx": 1, "ny": 1},
        "task": "pour",
    }
    r = api.post("/api/feasibility", json=feasibility)
    assert r.status_code == 422
    assert "is not a pour into its passive" in r.json()["detail"]
    # Undeclared, the same recording is mapped as the scoop it is.
    del feasibility["task"]
    r = api.post("/api/feasibility", json={**feasibility, "tool": {"preset": "spoon"}})
    assert r.status_code == 200, r.text
    (cell,) = r.json()["cells"]
    assert cell["report"]["task"] == "scoop"
    assert cell["report"]["tool"].startswith("spoon")


def test_a_bad_tool_is_422_naming_it(api: TestClient, scoop: dict[str, Any]) -> None:
    r = api.post("/api/plans", json=_scoop_plan(scoop["id"], tool={"preset": "fork"}))
    assert r.status_code == 422
    assert "tool.preset" in r.json()["detail"]
    r = api.post("/api/plans", json=_scoop_plan(scoop["id"], tool={"handle_length_m": 2.0}))
    assert r.status_code == 422
    assert "tool.handle_length_m" in r.json()["detail"]


# ------------------------------------------------------------------------------- library


def _library_plan(ids: list[int], **extra: Any) -> dict[str, Any]:
    body = plan_body(demonstration_ids=ids, **extra)
    del body["demonstration_id"]
    return body


def test_a_library_plan_names_the_recording_used_and_the_attempts(api: TestClient) -> None:
    r = api.post("/api/plans", json=_library_plan([3, 1], budget={"max_recordings": 2}))
    assert r.status_code == 201, r.text
    plan = r.json()
    attempts = plan["library"]["attempts"]
    assert sorted(a["demonstration_id"] for a in attempts) == [1, 3]
    assert [a["rank"] for a in attempts] == [0, 1]
    (taken,) = [a for a in attempts if a["taken"]]
    assert plan["demonstration_id"] == taken["demonstration_id"]
    assert plan["demonstration"] == taken["demonstration"]
    assert taken["outcome"] in ("passed", "failed")
    for a in attempts:
        assert a["reason"]
        if not a["taken"]:
            assert a["outcome"] in ("not_tried", "failed", "error")
    assert plan["library"]["passed"] == (plan["report"]["export_refusal"] is None)
    assert plan["request"]["demonstration_ids"] == [3, 1]
    # Stored under the recording used, and read back with its attempts.
    again = api.get(f"/api/plans/{plan['id']}", params={"include_path": "false"}).json()
    assert again["library"] == plan["library"]
    used = api.get("/api/plans", params={"demonstration_id": taken["demonstration_id"]}).json()
    assert plan["id"] in [p["id"] for p in used]


def test_a_library_compare_plans_both_methods_from_the_library(api: TestClient) -> None:
    body = _library_plan([1, 3])
    del body["method"]
    r = api.post("/api/plans/compare", json=body)
    assert r.status_code == 201, r.text
    for method in ("cframe", "baseline"):
        plan = r.json()[method]
        assert plan["method"] == method
        assert plan["demonstration_id"] in (1, 3)
        assert any(a["taken"] for a in plan["library"]["attempts"])


def test_a_library_of_mixed_kinds_is_422_naming_the_kinds(
    api: TestClient, scoop: dict[str, Any]
) -> None:
    r = api.post("/api/plans", json=_library_plan([1, scoop["id"]]))
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert "one task kind only" in detail
    assert "pour: demo1_soup_can_bowl" in detail and "scoop: scoop" in detail


def test_a_library_with_an_unknown_id_is_404_naming_it(api: TestClient) -> None:
    r = api.post("/api/plans", json=_library_plan([1, 987654]))
    assert r.status_code == 404
    assert "demonstration 987654 not found" in r.json()["detail"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"demonstration_ids": [1, 3]}, "exactly one of demonstration_id and demonstration_ids"),
        ({"demonstration_id": None}, "exactly one of demonstration_id and demonstration_ids"),
        ({"demonstration_id": None, "demonstration_ids": [1, 1]}, "a demonstration twice"),
        ({"demonstration_id": None, "demonstration_ids": []}, "demonstration_ids"),
        ({"budget": {"max_recordings": 2}}, "budget applies to a library plan"),
        (
            {"demonstration_id": None, "demonstration_ids": [1], "budget": {"max_plans": 0}},
            "budget.max_plans",
        ),
    ],
)
def test_a_plan_names_exactly_one_source(
    api: TestClient, change: dict[str, Any], message: str
) -> None:
    body = {k: v for k, v in {**plan_body(), **change}.items() if v is not None}
    r = api.post("/api/plans", json=body)
    assert r.status_code == 422, r.text
    assert message in r.json()["detail"]


# ------------------------------------------------------------------------------- evaluations

EVALUATION = {
    "demonstration_ids": [1, 3],
    "primary": {"preset": "tomato_soup_can"},
    "passive": {"preset": "bowl"},
    "regions": {"nx": 2, "ny": 2},
    "instances_per_region": 1,
}
REGION_KEYS = {"x_range", "y_range", "instances", "passed", "p_hat", "p_lower", "confidence"}


def _wait(api: TestClient, url: str, timeout_s: float = 600.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    seen: list[int] = []
    while time.monotonic() < deadline:
        body = api.get(url).json()
        seen.append(body["progress"]["done"])
        if body["status"] != "running":
            assert seen == sorted(seen), "progress went backwards"
            return dict(body)
        time.sleep(0.2)
    raise AssertionError(f"{url} still running after {timeout_s} s")


def test_an_evaluation_runs_in_the_background_and_ends_with_its_coverage(
    api: TestClient,
) -> None:
    r = api.post("/api/library/evaluations", json=EVALUATION)
    assert r.status_code == 202, r.text
    started = r.json()
    assert r.headers["location"] == f"/api/library/evaluations/{started['id']}"
    assert started["progress"]["total"] == 4
    assert started["request"]["demonstration_ids"] == [1, 3]
    body = _wait(api, r.headers["location"])
    assert body["status"] == "done", body["error"]
    assert body["progress"] == {"done": 4, "total": 4}
    coverage = body["coverage"]
    assert coverage["library"] == ["demo1_soup_can_bowl", "demo3_soup_can_bowl_side_left"]
    assert len(coverage["regions"]) == 4
    for region in coverage["regions"]:
        assert set(region) >= REGION_KEYS
        assert "demonstrations" in region
        assert region["instances"] == 1
        assert 0.0 <= region["p_lower"] <= (region["p_hat"] or 0.0) <= 1.0
    nxt = coverage["next_demonstration"]
    assert set(nxt["bowl_pose"]) == {"x", "y", "yaw"}
    assert "index" in nxt["region"]
    assert coverage["complete"] is True


def test_an_evaluation_is_cancelled_and_unknown_ones_are_404(api: TestClient) -> None:
    big = {**EVALUATION, "regions": {"nx": 8, "ny": 8}, "instances_per_region": 4}
    r = api.post("/api/library/evaluations", json=big)
    assert r.status_code == 202, r.text
    url = r.headers["location"]
    cancelled = api.delete(url)
    assert cancelled.status_code == 200
    assert cancelled.json()["status"] == "cancelled"
    assert cancelled.json()["progress"]["done"] < 256
    assert cancelled.json()["coverage"] is None
    assert api.get(url).status_code == 404  # cancelled and forgotten
    assert api.get("/api/library/evaluations/999999").status_code == 404
    assert api.delete("/api/library/evaluations/999999").status_code == 404


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"regions": {"nx": 9, "ny": 2}}, "regions.nx"),
        ({"instances_per_region": 17}, "instances_per_region"),
        ({"demonstration_ids": [1, 2, 3, 4, 1]}, "a demonstration twice"),
        ({"demonstration_ids": list(range(1, 10))}, "demonstration_ids"),
        ({"yaw_range_deg": [10.0, -10.0]}, "yaw_range_deg"),
    ],
)
def test_an_evaluation_out_of_bounds_is_422(
    api: TestClient, change: dict[str, Any], message: str
) -> None:
    r = api.post("/api/library/evaluations", json={**EVALUATION, **change})
    assert r.status_code == 422
    assert message in r.json()["detail"]


def test_an_evaluation_of_mixed_kinds_is_422_and_unknown_ids_404(
    api: TestClient, scoop: dict[str, Any]
) -> None:
    r = api.post(
        "/api/library/evaluations", json={**EVALUATION, "demonstration_ids": [1, scoop["id"]]}
    )
    assert r.status_code == 422
    assert "one task kind only" in r.json()["detail"]
    r = api.post("/api/library/evaluations", json={**EVALUATION, "demonstration_ids": [1, 424242]})
    assert r.status_code == 404
    assert "424242" in r.json()["detail"]


def test_evaluations_at_once_are_bounded(tmp_path: Path) -> None:
    settings = make_settings(tmp_path / "data", max_evaluations=1, evaluation_max_instances=256)
    with TestClient(create_app(settings)) as c:
        too_many = {**EVALUATION, "regions": {"nx": 8, "ny": 8}, "instances_per_region": 5}
        r = c.post("/api/library/evaluations", json=too_many)
        assert r.status_code == 422
        assert "at most 256 instances on this server" in r.json()["detail"]
        big = {**EVALUATION, "regions": {"nx": 8, "ny": 8}, "instances_per_region": 4}
        first = c.post("/api/library/evaluations", json=big)
        assert first.status_code == 202, first.text
        second = c.post("/api/library/evaluations", json=EVALUATION)
        assert second.status_code == 503
        assert "1 library evaluation(s) are running" in second.json()["detail"]
        assert second.headers["retry-after"]
        c.delete(first.headers["location"])
        third = c.post("/api/library/evaluations", json=EVALUATION)
        assert third.status_code == 202, third.text
        c.delete(third.headers["location"])


def test_library_plans_and_evaluations_run_in_worker_processes(tmp_path: Path) -> None:
    """The worker-process entry points (the default executor): a library plan and a tiny
    evaluation, as in the threads above."""
    settings = make_settings(tmp_path / "data", executor="process", workers=2)
    with TestClient(create_app(settings)) as c:
        r = c.post("/api/plans", json=_library_plan([3, 1]))
        assert r.status_code == 201, r.text
        plan = r.json()
        (taken,) = [a for a in plan["library"]["attempts"] if a["taken"]]
        assert plan["demonstration_id"] == taken["demonstration_id"]
        one_region = {**EVALUATION, "regions": {"nx": 1, "ny": 2}}
        r = c.post("/api/library/evaluations", json=one_region)
        assert r.status_code == 202, r.text
        body = _wait(c, r.headers["location"])
        assert body["status"] == "done", body["error"]
        assert [g["instances"] for g in body["coverage"]["regions"]] == [1, 1]
