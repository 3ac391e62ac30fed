"""The API side of issue 10/11: lip rule and candidate search options, the recorded-path
checks of a demonstration, and the refusal to plan from a recording that is not a pour."""

from __future__ import annotations

from fastapi.testclient import TestClient

from api.support import DEMO1, demo_files, plan_body
from planner.demonstration import format_object_pose, parse_object_pose


def test_lip_rule_and_search_reach_the_planner(shared_client: TestClient) -> None:
    default = shared_client.post("/api/plans", json=plan_body())
    assert default.status_code == 201, default.text
    report = default.json()["report"]
    assert report["lip_rule"] == "demonstration"
    assert report["candidates_tried"] >= 1 and report["lip_label"]
    assert report["passive_heading"] in ("from_shoulder", "towards_primary", "demonstration")
    paper = shared_client.post(
        "/api/plans",
        json=plan_body(options={"lip_rule": "paper", "candidate_search": False}),
    )
    assert paper.status_code == 201, paper.text
    assert paper.json()["report"]["lip_rule"] == "paper"
    assert paper.json()["report"]["candidates_tried"] == 1
    assert paper.json()["request"]["options"]["lip_rule"] == "paper"


def test_unknown_lip_rule_is_a_422_naming_the_field(shared_client: TestClient) -> None:
    r = shared_client.post("/api/plans", json=plan_body(options={"lip_rule": "sideways"}))
    assert r.status_code == 422
    assert "lip_rule" in r.text


def test_demonstration_resource_reports_the_recorded_pour(shared_client: TestClient) -> None:
    body = shared_client.get("/api/demonstrations/1").json()
    recorded = body["recorded"]
    assert recorded["pours_in"] and recorded["collision_free"] and recorded["table_collision_free"]
    first, last = recorded["pour_rows"]
    assert body["guiding"]["rows"][0] <= first < last <= body["guiding"]["rows"][-1]
    assert 95.0 <= recorded["max_tilt_deg"] <= 118.0
    assert body["warnings"] == []


def test_pour_far_from_the_recorded_passive_is_flagged_and_refused(client: TestClient) -> None:
    T = parse_object_pose((DEMO1 / "object_poses.csv").read_text()).copy()
    T[0, 3] -= 0.1
    T[1, 3] -= 0.99  # a metre from where the pour happened
    files = demo_files(object_poses=format_object_pose(T))
    up = client.post("/api/demonstrations", data={"name": "moved-bowl"}, files=files)
    assert up.status_code == 201, up.text
    demo = up.json()
    assert len(demo["warnings"]) == 1 and "object_poses.csv" in demo["warnings"][0]
    assert client.get(f"/api/demonstrations/{demo['id']}").json()["warnings"] == demo["warnings"]
    passive = {"x": 0.82, "y": -0.1, "yaw": 0.0}
    refused = client.post(
        "/api/plans", json=plan_body(demonstration_id=demo["id"], passive_pose=passive)
    )
    assert refused.status_code == 422
    assert "allow_non_pour" in refused.json()["detail"] or "allow_non_pour" in refused.text
    forced = client.post(
        "/api/plans",
        json=plan_body(
            demonstration_id=demo["id"], passive_pose=passive, options={"allow_non_pour": True}
        ),
    )
    assert forced.status_code == 201, forced.text
