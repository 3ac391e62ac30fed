"""Plans: create, compare, list, get, delete, CSV export."""

from __future__ import annotations

import numpy as np
from fastapi.testclient import TestClient
from helpers import assert_arrays_close

from api.support import DEMO1, plan_body
from planner.demonstration import RECORDER_HEADER, parse_joint_angles, read_demonstration
from planner.robot import JOINT_LOWER, JOINT_UPPER, TABLE_Z_M
from planner.se3 import pose_from_xyz_yaw

# The CSV resamples the path at 100 Hz; its first and last rows are path points exactly.
CSV_ATOL = 1e-9


def _create(client: TestClient, **overrides: object) -> dict:
    r = client.post("/api/plans", json=plan_body(**overrides))
    assert r.status_code == 201, r.text
    return r.json()


def test_create_plan_returns_report_path_and_links(shared_client: TestClient) -> None:
    plan = _create(shared_client)
    report = plan["report"]
    assert plan["method"] == "cframe"
    assert plan["demonstration_id"] == 1
    assert plan["scene_url"] == f"/scene?plan={plan['id']}"
    assert plan["csv_url"] == f"/api/plans/{plan['id']}/csv"
    assert isinstance(report["reached_goal"], bool) and report["message"]
    q = np.asarray(plan["path"]["q"])
    assert q.shape == (report["path_steps"], 7)
    assert np.all(q >= JOINT_LOWER - 1e-6) and np.all(q <= JOINT_UPPER + 1e-6)
    assert report["tilt_threshold_deg"] == 40.0
    # The instance is the one requested: the passive on the table at (x, y, yaw).
    assert_arrays_close(
        plan["instance"]["T_world_passive"], pose_from_xyz_yaw(0.84, 0.30, TABLE_Z_M, 0.0)
    )
    assert plan["request"]["primary"] == {"preset": "tomato_soup_can"}


def test_get_plan_is_what_create_returned(shared_client: TestClient) -> None:
    created = _create(shared_client, method="baseline")
    r = shared_client.get(f"/api/plans/{created['id']}")
    assert r.status_code == 200
    assert r.json() == created
    short = shared_client.get(f"/api/plans/{created['id']}", params={"include_path": "false"})
    assert short.status_code == 200
    assert short.json()["path"] is None
    assert short.json()["report"] == created["report"]


def test_options_reach_the_checks(shared_client: TestClient) -> None:
    plan = _create(shared_client, options={"tilt_threshold_deg": 70.0})
    assert plan["report"]["tilt_threshold_deg"] == 70.0


def test_container_by_dimensions(shared_client: TestClient) -> None:
    plan = _create(
        shared_client,
        primary={"a": 0.03, "b": 0.04, "n": 4, "h": 0.12},
        passive={"a": 0.09, "b": 0.07, "n": 2, "h": 0.05, "wall_m": 0.004},
    )
    assert plan["instance"]["primary"] == {
        "a": 0.03,
        "b": 0.04,
        "n": 4.0,
        "h": 0.12,
        "wall_m": 0.003,
    }
    assert plan["instance"]["passive"]["wall_m"] == 0.004


def test_kinematic_failure_is_a_normal_result(shared_client: TestClient) -> None:
    # Far corner of the workspace, ~1.33 m from the base: beyond a pour's reach.
    plan = _create(shared_client, passive_pose={"x": 1.08, "y": 0.783, "yaw": 0.0})
    assert plan["report"]["reached_goal"] is False
    assert plan["report"]["status"] != "converged"
    assert plan["report"]["message"]
    assert shared_client.get(f"/api/plans/{plan['id']}").status_code == 200


def test_rerouting_is_reported_and_can_be_turned_off(shared_client: TestClient) -> None:
    # In front and to the right: the direct baseline replay runs the wrist into its limits.
    where = {"passive_pose": {"x": 0.759, "y": -0.124, "yaw": 0.0}, "method": "baseline"}
    rerouted = _create(shared_client, **where)
    assert rerouted["report"]["reached_goal"] is True
    assert rerouted["report"]["rerouted"] is True and "re-routing" in rerouted["report"]["message"]
    assert rerouted["request"]["options"]["reroute"] is True

    direct = _create(shared_client, **where, options={"tilt_threshold_deg": 40.0, "reroute": False})
    assert direct["report"]["reached_goal"] is False
    assert direct["report"]["rerouted"] is False and direct["report"]["status"] == "joint_limit"
    assert direct["request"]["options"] == {
        "tilt_threshold_deg": 40.0,
        "reroute": False,
        "lip_rule": "demonstration",
        "candidate_search": True,
        "allow_non_pour": False,
    }

    usual = _create(shared_client)
    assert usual["report"]["reached_goal"] is True and usual["report"]["rerouted"] is False


def test_explicit_start_configuration(shared_client: TestClient) -> None:
    q0 = read_demonstration(DEMO1).recording.q_left[0]
    plan = _create(shared_client, q_start=[float(v) for v in q0])
    assert_arrays_close(plan["path"]["q"][0], q0, atol=1e-12)


def test_compare_plans_both_methods_and_stores_both(shared_client: TestClient) -> None:
    body = plan_body()
    del body["method"]
    r = shared_client.post("/api/plans/compare", json=body)
    assert r.status_code == 201, r.text
    result = r.json()
    assert result["cframe"]["method"] == "cframe"
    assert result["baseline"]["method"] == "baseline"
    assert result["cframe"]["id"] != result["baseline"]["id"]
    for method in ("cframe", "baseline"):
        got = shared_client.get(f"/api/plans/{result[method]['id']}").json()
        assert got["report"] == result[method]["report"]


def test_list_filter_paginate_and_delete(client: TestClient) -> None:
    ids = [_create(client, method=m)["id"] for m in ("cframe", "baseline", "cframe")]
    listed = client.get("/api/plans").json()
    assert [p["id"] for p in listed] == ids[::-1]  # newest first
    assert "path" not in listed[0] and listed[0]["report"]["path_steps"] > 0
    page = client.get("/api/plans", params={"limit": 1, "offset": 1}).json()
    assert [p["id"] for p in page] == [ids[1]]
    assert client.get("/api/plans", params={"demonstration_id": 2}).json() == []
    assert len(client.get("/api/plans", params={"demonstration_id": 1}).json()) == 3

    r = client.delete(f"/api/plans/{ids[0]}")
    assert r.status_code == 200 and r.json()["id"] == ids[0]
    assert client.get(f"/api/plans/{ids[0]}").status_code == 404
    assert client.delete(f"/api/plans/{ids[0]}").status_code == 404
    assert [p["id"] for p in client.get("/api/plans").json()] == ids[:0:-1]
    assert client.get("/api/demonstrations/1").json()["plan_count"] == 2


def test_csv_export_parses_back_and_follows_the_path(shared_client: TestClient) -> None:
    plan = _create(shared_client)
    r = shared_client.get(plan["csv_url"])
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    assert "attachment" in r.headers["content-disposition"]
    assert f"plan_{plan['id']}.csv" in r.headers["content-disposition"]
    assert r.text.splitlines()[0] == ",".join(RECORDER_HEADER)

    recording = parse_joint_angles(r.text, min_rows=2)
    q = np.asarray(plan["path"]["q"])
    assert_arrays_close(recording.q_left[0], q[0], atol=CSV_ATOL)
    assert_arrays_close(recording.q_left[-1], q[-1], atol=CSV_ATOL)
    assert recording.time_s[0] == 0.0
    assert np.allclose(np.diff(recording.time_s)[:-1], 0.01)  # 100 Hz (the last step may be short)
    demo = read_demonstration(DEMO1).recording
    assert np.all(recording.gripper_left == demo.gripper_left[0])
    assert_arrays_close(recording.q_right, np.repeat(demo.q_right[:1], recording.n_rows, axis=0))


def test_plan_for_an_uploaded_demonstration(client: TestClient) -> None:
    from api.support import demo_files

    demo_id = client.post(
        "/api/demonstrations", files=demo_files(), data={"name": "upload"}
    ).json()["id"]
    plan = _create(client, demonstration_id=demo_id)
    assert plan["demonstration_id"] == demo_id
    assert client.get(f"/api/plans/{plan['id']}/csv").status_code == 200


def test_csv_of_a_failed_plan_answers_409_unless_forced(shared_client: TestClient) -> None:
    # The baseline with a tall can as the passive: the held soup can runs into it.
    plan = _create(
        shared_client,
        method="baseline",
        passive={"preset": "master_chef_can"},
        passive_pose={"x": 0.85, "y": 0.3, "yaw": 0.0},
    )
    report = plan["report"]
    assert report["collision_free"] is False
    assert "hits the passive" in report["export_refusal"]
    r = shared_client.get(plan["csv_url"])
    assert r.status_code == 409
    assert report["export_refusal"] in r.json()["detail"]
    assert "force=true" in r.json()["detail"]

    forced = shared_client.get(plan["csv_url"], params={"force": "true"})
    assert forced.status_code == 200
    assert forced.headers["x-motion-transfer-unchecked"] == report["export_refusal"]
    assert f"plan_{plan['id']}.UNCHECKED.csv" in forced.headers["content-disposition"]
    assert forced.text.splitlines()[0] == ",".join(RECORDER_HEADER)


def test_passing_plan_has_no_refusal_and_one_clock_with_its_csv(shared_client: TestClient) -> None:
    plan = _create(shared_client)
    assert plan["report"]["export_refusal"] is None
    recording = parse_joint_angles(shared_client.get(plan["csv_url"]).text, min_rows=2)
    timing = plan["timing"]
    assert timing["duration_s"] == recording.time_s[-1] - recording.time_s[0]
    assert timing["peak_velocity_fraction"] <= 1.0 and timing["peak_acceleration_fraction"] <= 1.0
    row_t = np.asarray(plan["path"]["time_s"])
    assert row_t[0] > recording.time_s[0] and row_t[-1] < recording.time_s[-1]
    forced = shared_client.get(plan["csv_url"], params={"force": "true"})
    assert "x-motion-transfer-unchecked" not in forced.headers
    assert forced.text == shared_client.get(plan["csv_url"]).text


def test_csv_speed_fraction_is_checked_and_scales_the_clock(shared_client: TestClient) -> None:
    plan = _create(shared_client)
    default = parse_joint_angles(shared_client.get(plan["csv_url"]).text, min_rows=2)
    fast = shared_client.get(plan["csv_url"], params={"speed_fraction": 1.0})
    assert fast.status_code == 200
    assert parse_joint_angles(fast.text, min_rows=2).n_rows < default.n_rows
    for bad in ("0", "1.5", "fast"):
        r = shared_client.get(plan["csv_url"], params={"speed_fraction": bad})
        assert r.status_code == 422, bad
        assert "speed_fraction" in r.json()["detail"]
