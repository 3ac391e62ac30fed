"""Demonstrations: list, get (guiding poses and C-frames), upload, delete."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient
from helpers import assert_arrays_close

from api.support import DEMO1, DEMO_DIR, demo_files, plan_body
from planner.demonstration import read_demonstration
from planner.document import pose_to_dict
from planner.transfer import prepare_demonstration

POSE_ATOL = 1e-9


def test_shipped_demonstrations_are_builtin(shared_client: TestClient) -> None:
    r = shared_client.get("/api/demonstrations")
    assert r.status_code == 200
    demos = r.json()
    shipped = sorted(p.name for p in DEMO_DIR.iterdir() if p.is_dir())
    assert [d["name"] for d in demos] == shipped
    assert all(d["builtin"] for d in demos)
    first = demos[0]
    recording = read_demonstration(DEMO1).recording
    assert first["rows"] == recording.n_rows
    assert math.isclose(first["duration_s"], recording.duration_s)


def test_get_demonstration_matches_an_independent_preparation(
    shared_client: TestClient,
) -> None:
    r = shared_client.get("/api/demonstrations/1")
    assert r.status_code == 200
    body = r.json()
    expected = prepare_demonstration(read_demonstration(DEMO1))
    guiding = body["guiding"]
    assert guiding["rows"] == [int(v) for v in expected.guiding.rows]
    assert len(guiding["T_world_gripper"]) == len(expected.guiding.rows)
    for got, T in zip(guiding["T_world_gripper"], expected.guiding.T_world_gripper, strict=True):
        want = pose_to_dict(T)
        assert_arrays_close(got["position"], want["position"], atol=POSE_ATOL)
        assert_arrays_close(got["wxyz"], want["wxyz"], atol=POSE_ATOL)
        assert math.isclose(float(np.linalg.norm(got["wxyz"])), 1.0, abs_tol=1e-9)
    cf = body["cframes"]
    for key in ("T_primary_cframe", "T_passive_cframe"):
        want = pose_to_dict(getattr(expected.cframes, key))
        assert_arrays_close(cf[key]["position"], want["position"], atol=POSE_ATOL)
    assert body["builtin"] is True
    assert body["plan_count"] == 0
    assert len(body["q_start"]) == 7


def test_upload_get_and_delete(client: TestClient) -> None:
    r = client.post("/api/demonstrations", files=demo_files(), data={"name": "my pour"})
    assert r.status_code == 201, r.text
    created = r.json()
    assert created["name"] == "my pour" and created["builtin"] is False
    assert len(created["guiding"]["T_world_gripper"]) >= 2
    demo_id = created["id"]
    assert [d["name"] for d in client.get("/api/demonstrations").json()][-1] == "my pour"
    assert client.get(f"/api/demonstrations/{demo_id}").json()["guiding"] == created["guiding"]

    r = client.delete(f"/api/demonstrations/{demo_id}")
    assert r.status_code == 200
    assert r.json() == {"deleted": True, "id": demo_id, "plans_deleted": 0}
    assert client.get(f"/api/demonstrations/{demo_id}").status_code == 404
    assert client.delete(f"/api/demonstrations/{demo_id}").status_code == 404


def test_upload_with_task_as_a_text_field(client: TestClient) -> None:
    files = demo_files(with_task=False)
    task = '{"primary": {"a": 0.04, "b": 0.04, "n": 2, "h": 0.12}, "description": "wide can"}'
    r = client.post("/api/demonstrations", files=files, data={"name": "wide", "task": task})
    assert r.status_code == 201, r.text
    assert r.json()["primary"]["a"] == 0.04
    assert r.json()["description"] == "wide can"


def test_upload_without_task_uses_the_default_task(client: TestClient) -> None:
    r = client.post(
        "/api/demonstrations", files=demo_files(with_task=False), data={"name": "no task"}
    )
    assert r.status_code == 201, r.text
    assert r.json()["passive"]["a"] == 0.08


def test_duplicate_name_is_a_conflict(client: TestClient) -> None:
    r = client.post("/api/demonstrations", files=demo_files(), data={"name": "demo1_soup_can_bowl"})
    assert r.status_code == 409
    assert "already exists" in r.json()["detail"]


def test_builtin_demonstration_cannot_be_deleted(client: TestClient) -> None:
    r = client.delete("/api/demonstrations/1")
    assert r.status_code == 409
    assert "built in" in r.json()["detail"]
    assert client.get("/api/demonstrations/1").status_code == 200


def test_demonstration_with_plans_needs_cascade(client: TestClient) -> None:
    demo_id = client.post(
        "/api/demonstrations", files=demo_files(), data={"name": "to delete"}
    ).json()["id"]
    plan = client.post("/api/plans", json=plan_body(demonstration_id=demo_id, method="baseline"))
    assert plan.status_code == 201, plan.text
    plan_id = plan.json()["id"]

    r = client.delete(f"/api/demonstrations/{demo_id}")
    assert r.status_code == 409
    assert "cascade=true" in r.json()["detail"]
    assert client.get(f"/api/plans/{plan_id}").status_code == 200

    r = client.delete(f"/api/demonstrations/{demo_id}", params={"cascade": "true"})
    assert r.status_code == 200
    assert r.json()["plans_deleted"] == 1
    assert client.get(f"/api/plans/{plan_id}").status_code == 404


@pytest.mark.parametrize("name", ["", "   ", "x" * 201])
def test_bad_names_are_rejected(client: TestClient, name: str) -> None:
    r = client.post("/api/demonstrations", files=demo_files(), data={"name": name})
    assert r.status_code == 422
    assert "name" in r.json()["detail"]


GEOMETRY_TXT = (
    '{"source": {"a": 0.0325, "b": 0.0325, "n": 2, "height": 0.11},\n'
    ' "destination": {"a": 0.075, "b": 0.07, "n": 2.5, "height": 0.06}}\n'
)


def test_upload_with_the_labs_geometry_txt(client: TestClient) -> None:
    files = demo_files(with_task=False)
    files["geometry"] = ("geometry.txt", GEOMETRY_TXT, "text/plain")
    r = client.post("/api/demonstrations", files=files, data={"name": "lab folder"})
    assert r.status_code == 201, r.text
    body = r.json()
    assert (body["primary"]["a"], body["primary"]["h"]) == (0.0325, 0.11)
    passive = body["passive"]
    assert (passive["a"], passive["b"], passive["n"], passive["h"]) == (0.075, 0.07, 2.5, 0.06)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('{"source": {"a": 0.03, "b": 0.03, "n": 2}}', "source.height"),
        ("not json", "not valid JSON"),
        (GEOMETRY_TXT.replace("0.075", "-0.075"), "destination.a"),
    ],
)
def test_a_bad_geometry_txt_is_a_422_naming_the_key(
    client: TestClient, text: str, words: str
) -> None:
    files = demo_files(with_task=False)
    files["geometry"] = ("geometry.txt", text, "text/plain")
    r = client.post("/api/demonstrations", files=files, data={"name": "bad lab folder"})
    assert r.status_code == 422, r.text
    assert "geometry.txt" in r.json()["detail"] and words in r.json()["detail"]
    assert "bad lab folder" not in [d["name"] for d in client.get("/api/demonstrations").json()]


def test_task_and_geometry_together_are_refused(client: TestClient) -> None:
    files = demo_files()
    files["geometry"] = ("geometry.txt", GEOMETRY_TXT, "text/plain")
    r = client.post("/api/demonstrations", files=files, data={"name": "both"})
    assert r.status_code in (400, 422) and "not both" in r.json()["detail"]


def test_an_upload_is_graded_and_the_grade_is_stored(client: TestClient) -> None:
    r = client.post("/api/demonstrations", files=demo_files(), data={"name": "graded"})
    assert r.status_code == 201, r.text
    quality = r.json()["quality"]
    assert quality["grade"] == "good"
    assert quality["probes"] > 0 and quality["passed"] >= 0.75 * quality["probes"]
    assert quality["summary"].startswith(f"good: {quality['passed']} of {quality['probes']}")
    demo_id = r.json()["id"]
    assert client.get(f"/api/demonstrations/{demo_id}").json()["quality"] == quality
    assert all("quality" not in d for d in client.get("/api/demonstrations").json())
    # Stored with the demonstration: a restart reads it back instead of probing again.
    service = client.app.state.service  # type: ignore[attr-defined]
    stored = service.storage.demonstration_quality(demo_id)
    assert stored is not None and '"grade": "good"' in stored


def test_a_shipped_demonstration_is_graded_on_first_read(shared_client: TestClient) -> None:
    first = shared_client.get("/api/demonstrations/1").json()["quality"]
    quality = first
    deadline = time.monotonic() + 60.0
    while quality is None and time.monotonic() < deadline:  # probed in the background
        time.sleep(0.1)
        quality = shared_client.get("/api/demonstrations/1").json()["quality"]
    assert quality is not None and quality["grade"] == "good"
    assert quality["reasons"] == [] or all(isinstance(x, str) for x in quality["reasons"])
