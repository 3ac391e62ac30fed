"""Every class of bad input is a 4xx with a message a person can act on; never a 500."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient

from api.support import DEMO1, demo_files, plan_body

JSON = {"content-type": "application/json"}


def _post_raw(client: TestClient, text: str, path: str = "/api/plans") -> Any:
    return client.post(path, content=text, headers=JSON)


def _raw_body(body: dict[str, Any] | None = None, **overrides: str) -> str:
    """``body`` as JSON text, with values replaced by raw JSON tokens (``NaN``…)."""
    marker = {}
    body = body or plan_body()
    for dotted, token in overrides.items():
        *parents, leaf = dotted.split(".")
        node = body
        for key in parents:
            node = node[key]
        node[leaf] = f"@@{dotted}@@"
        marker[f'"@@{dotted}@@"'] = token
    text = json.dumps(body)
    for quoted, token in marker.items():
        text = text.replace(quoted, token)
    return text


# ------------------------------------------------------------------ geometry


@pytest.mark.parametrize(
    ("container", "field"),
    [
        ({"a": 0.001, "b": 0.03, "n": 2, "h": 0.1}, "a"),
        ({"a": 0.03, "b": 0.03, "n": 2, "h": 5.0}, "h"),
        ({"a": 0.03, "b": 0.03, "n": 100, "h": 0.1}, "n"),
        ({"a": 0.03, "b": -0.03, "n": 2, "h": 0.1}, "b"),
        ({"a": 0.03, "b": 0.03, "n": 2}, "h"),
    ],
)
def test_out_of_range_geometry(
    shared_client: TestClient, container: dict[str, float], field: str
) -> None:
    r = shared_client.post("/api/plans", json=plan_body(primary=container))
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert detail.startswith(f"primary.{field}: "), detail


def test_wall_thicker_than_the_container_allows(shared_client: TestClient) -> None:
    # The cross-field rule wall_m ≤ min(a, b)/2, checked by the request model: the message
    # names the container it is about.
    for key in ("primary", "passive"):
        r = shared_client.post(
            "/api/plans",
            json=plan_body(**{key: {"a": 0.02, "b": 0.03, "n": 2, "h": 0.1, "wall_m": 0.2}}),
        )
        assert r.status_code == 422
        detail = r.json()["detail"]
        assert detail.startswith(f"{key}: "), detail
        assert "wall_m = 0.2 m" in detail and "min(a, b)/2 = 0.01 m" in detail


def test_unknown_preset_lists_the_choices(shared_client: TestClient) -> None:
    r = shared_client.post("/api/plans", json=plan_body(passive={"preset": "teapot"}))
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert "teapot" in detail and "bowl" in detail


def test_unknown_method_and_extra_keys(shared_client: TestClient) -> None:
    r = shared_client.post("/api/plans", json=plan_body(method="magic"))
    assert r.status_code == 422 and "method" in r.json()["detail"]
    r = shared_client.post("/api/plans", json=plan_body(colour="red"))
    assert r.status_code == 422 and "colour" in r.json()["detail"]


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
@pytest.mark.parametrize(
    "field",
    ["passive_pose.x", "passive_pose.yaw", "primary.a", "options.tilt_threshold_deg"],
)
def test_non_finite_numbers(shared_client: TestClient, field: str, token: str) -> None:
    body = plan_body(primary={"a": 0.03, "b": 0.03, "n": 2, "h": 0.1})
    text = _raw_body(body, **{field: token})
    r = _post_raw(shared_client, text)
    assert r.status_code == 422, r.text
    assert "finite" in r.json()["detail"]


def test_non_finite_start_configuration(shared_client: TestClient) -> None:
    text = json.dumps(plan_body()).replace(
        '"options"', '"q_start": [0, 0, 0, NaN, 0, 0, 0], "options"'
    )
    r = _post_raw(shared_client, text)
    assert r.status_code == 422
    assert "q_start" in r.json()["detail"]


def test_start_configuration_outside_the_joint_limits(shared_client: TestClient) -> None:
    r = shared_client.post("/api/plans", json=plan_body(q_start=[0, 0, 0, -1.0, 0, 0, 0]))
    assert r.status_code == 422
    assert "joint limits" in r.json()["detail"]


@pytest.mark.parametrize(
    ("pose", "field"),
    [
        ({"x": 1.5, "y": 0.3}, "x"),
        ({"x": 0.5, "y": 0.3}, "x"),
        ({"x": 0.85, "y": -0.5}, "y"),
        ({"x": 0.85, "y": 0.9}, "y"),
    ],
)
def test_pose_off_the_table(shared_client: TestClient, pose: dict, field: str) -> None:
    r = shared_client.post("/api/plans", json=plan_body(passive_pose=pose))
    assert r.status_code == 422
    assert f"passive_pose.{field}" in r.json()["detail"]


def test_validation_errors_carry_fields(shared_client: TestClient) -> None:
    r = shared_client.post("/api/plans", json={"demonstration_id": 1})
    assert r.status_code == 422
    body = r.json()
    missing = {tuple(e["loc"][1:]) for e in body["errors"]}
    assert {("primary",), ("passive",), ("passive_pose",)} <= missing
    assert "passive_pose: Field required" in body["detail"]


@pytest.mark.parametrize("text", ["{", "[]", '"x"', "null", "", '{"demonstration_id": 1,}'])
def test_malformed_json(shared_client: TestClient, text: str) -> None:
    r = _post_raw(shared_client, text)
    assert r.status_code == 422
    assert r.json()["detail"]


# ------------------------------------------------------------------ unknown ids


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("GET", "/api/demonstrations/999"),
        ("DELETE", "/api/demonstrations/999"),
        ("GET", "/api/plans/999"),
        ("DELETE", "/api/plans/999"),
        ("GET", "/api/plans/999/csv"),
    ],
)
def test_unknown_ids(shared_client: TestClient, method: str, path: str) -> None:
    r = shared_client.request(method, path)
    assert r.status_code == 404
    assert "999 not found" in r.json()["detail"]


def test_plan_for_an_unknown_demonstration(shared_client: TestClient) -> None:
    r = shared_client.post("/api/plans", json=plan_body(demonstration_id=999))
    assert r.status_code == 404
    assert "demonstration 999" in r.json()["detail"]


@pytest.mark.parametrize("value", ["0", str(10**30)])
def test_ids_out_of_range_are_422(shared_client: TestClient, value: str) -> None:
    assert shared_client.get(f"/api/plans/{value}").status_code == 422
    assert shared_client.get(f"/api/demonstrations/{value}").status_code == 422


@pytest.mark.parametrize("value", ["-1", "abc", "1.5"])
def test_ids_that_are_not_numbers_match_no_route(shared_client: TestClient, value: str) -> None:
    # Ids are digits in the path itself, so /api/plans/compare never reads as an id.
    assert shared_client.get(f"/api/plans/{value}").status_code == 404
    assert shared_client.get(f"/api/demonstrations/{value}").status_code == 404
    r = shared_client.get("/api/plans/compare")
    assert r.status_code == 405
    assert r.headers["allow"] == "POST"


# ------------------------------------------------------------------ uploads


def _lines(name: str) -> list[str]:
    return (DEMO1 / name).read_text().splitlines()


def _joined(lines: list[str]) -> str:
    return "\n".join(lines) + "\n"


def _bad_header() -> dict:
    lines = _lines("joint_angles.csv")
    lines[0] = lines[0].replace("left_e0", "left_elbow")
    return {"joint_angles": _joined(lines)}


def _with_cell(line: int, column: int, value: str) -> dict:
    """``joint_angles.csv`` with one cell replaced."""
    lines = _lines("joint_angles.csv")
    cells = lines[line].split(",")
    cells[column] = value
    lines[line] = ",".join(cells)
    return {"joint_angles": _joined(lines)}


def _bad_cell() -> dict:
    return _with_cell(7, 3, "oops")


def _nan_cell() -> dict:
    return _with_cell(4, 2, "nan")


def _short_row() -> dict:
    lines = _lines("joint_angles.csv")
    lines[10] = ",".join(lines[10].split(",")[:-2])
    return {"joint_angles": _joined(lines)}


def _bad_pose() -> dict:
    lines = _lines("object_poses.csv")
    lines[1] = "1,2,3"
    return {"object_poses": _joined(lines)}


@pytest.mark.parametrize(
    ("make", "where"),
    [
        (_bad_header, "joint_angles.csv:1"),
        (_bad_cell, "joint_angles.csv:8"),
        (_nan_cell, "joint_angles.csv:5"),
        (_short_row, "joint_angles.csv:11"),
        (_bad_pose, "object_poses.csv:2"),
        (lambda: {"task": '{"primary": {"a": 0.03,}}'}, "task.json:1"),
        (lambda: {"task": '{"primary": {"a": -1}}'}, "task.json"),
        (lambda: {"task": '{"handle": 1}'}, "task.json"),
        (lambda: {"joint_angles": ""}, "joint_angles.csv"),
        (lambda: {"joint_angles": b"\xff\xfe\x00garbage"}, "joint_angles.csv"),
    ],
)
def test_malformed_upload_names_file_and_line(
    client: TestClient, make: Callable[[], dict], where: str
) -> None:
    r = client.post("/api/demonstrations", files=demo_files(**make()), data={"name": "bad"})
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith(where), r.json()["detail"]
    assert client.get("/api/demonstrations").json()[-1]["name"] != "bad"


def test_upload_missing_a_file(client: TestClient) -> None:
    files = demo_files()
    del files["object_poses"]
    r = client.post("/api/demonstrations", files=files, data={"name": "x"})
    assert r.status_code == 422
    assert "object_poses" in r.json()["detail"]


def test_oversized_upload_file(app_factory: Callable[..., TestClient]) -> None:
    # One file over the per-file limit while the whole body is within the body limit.
    size = (DEMO1 / "joint_angles.csv").stat().st_size
    client = app_factory(max_upload_bytes=size - 1)
    r = client.post("/api/demonstrations", files=demo_files(), data={"name": "big"})
    assert r.status_code == 413
    assert r.json()["detail"].startswith(f"joint_angles.csv ({size} bytes) is larger than")


def test_oversized_request_body_is_refused_before_reading(
    app_factory: Callable[..., TestClient],
) -> None:
    client = app_factory(max_upload_bytes=1024)
    r = client.post("/api/plans", content=b"x" * 200_000, headers=JSON)
    assert r.status_code == 413
    assert "request body" in r.json()["detail"]


def test_oversized_chunked_body(app_factory: Callable[..., TestClient]) -> None:
    client = app_factory(max_upload_bytes=1024)

    def chunks() -> Any:
        for _ in range(100):
            yield b" " * 4096

    r = client.post("/api/plans", content=chunks(), headers=JSON)
    assert r.status_code == 413


# ------------------------------------------------------------------ content types


@pytest.mark.parametrize(
    ("path", "kwargs"),
    [
        (
            "/api/plans",
            {"content": "demonstration_id=1", "headers": {"content-type": "text/plain"}},
        ),
        ("/api/plans", {"data": {"demonstration_id": "1"}}),
        (
            "/api/plans/compare",
            {"content": "<xml/>", "headers": {"content-type": "application/xml"}},
        ),
        ("/api/plans", {"content": json.dumps(plan_body())}),
        ("/api/demonstrations", {"json": {"name": "x"}}),
        ("/api/demonstrations", {"content": "x", "headers": {"content-type": "text/csv"}}),
    ],
)
def test_wrong_content_type_is_415(shared_client: TestClient, path: str, kwargs: dict) -> None:
    r = shared_client.post(path, **kwargs)
    assert r.status_code == 415, r.text
    assert "content type" in r.json()["detail"]


def test_json_with_charset_is_accepted(shared_client: TestClient) -> None:
    r = shared_client.post(
        "/api/plans",
        content=json.dumps(plan_body(method="baseline")),
        headers={"content-type": "application/json; charset=utf-8"},
    )
    assert r.status_code == 201, r.text


def test_wrong_method_is_405(shared_client: TestClient) -> None:
    assert shared_client.put("/api/plans/1").status_code == 405


DEEP = 100_000


def test_deeply_nested_json_body_is_422(shared_client: TestClient) -> None:
    for text in (
        "[" * DEEP + "]" * DEEP,
        '{"options": ' + '{"a": ' * DEEP + "1" + "}" * DEEP + "}",
    ):
        r = _post_raw(shared_client, text)
        assert r.status_code == 422, r.text
        assert r.json()["detail"] == (
            f"body: JSON nested {DEEP if text[0] == '[' else DEEP + 1} levels deep; "
            "at most 32 are accepted"
        )
    # Brackets inside strings are text, not nesting.
    r = _post_raw(shared_client, _raw_body(method='"' + "[" * 100 + '"'))
    assert r.status_code == 422 and "method" in r.json()["detail"]


def test_deeply_nested_task_json_is_422_naming_the_file(client: TestClient) -> None:
    deep = "[" * DEEP + "]" * DEEP  # 200 kB: a form field may hold it
    for task in (deep, ("task.json", deep, "application/json")):
        files = demo_files(with_task=False)
        data = {"name": "deep"}
        if isinstance(task, str):
            data["task"] = task
        else:
            files["task"] = task
        r = client.post("/api/demonstrations", files=files, data=data)
        assert r.status_code == 422, r.text
        assert r.json()["detail"].startswith("task.json: JSON nested 100000 levels deep")
    assert [d["name"] for d in client.get("/api/demonstrations").json() if not d["builtin"]] == []


@pytest.mark.parametrize(
    "name", ["nul\x00byte", "bell\x07", "esc\x1b[31mred", "rtl\u202eabc", "a\u2028b"]
)
def test_names_with_control_or_invisible_characters_are_422(client: TestClient, name: str) -> None:
    r = client.post("/api/demonstrations", files=demo_files(), data={"name": name})
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith("name: may not contain control or invisible characters")


def test_printable_unicode_names_are_fine(client: TestClient) -> None:
    r = client.post(
        "/api/demonstrations", files=demo_files(), data={"name": "  Schöpfkelle → Ø 🥣 "}
    )
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "Schöpfkelle → Ø 🥣"


def test_a_playback_too_slow_to_be_finite_is_422(shared_client: TestClient) -> None:
    plan = shared_client.post("/api/plans", json=plan_body(method="baseline")).json()
    for value in ("1e-300", "0.001"):
        r = shared_client.get(f"/api/plans/{plan['id']}/csv?force=true&speed_fraction={value}")
        assert r.status_code == 422, r.text
        assert "speed_fraction" in r.json()["detail"]


# ------------------------------------------------------------------ statuses of issue 23


def test_a_text_field_over_the_file_limit_is_413_like_a_file(
    app_factory: Callable[..., TestClient],
) -> None:
    client = app_factory(max_upload_bytes=2 * 2**20)
    files = demo_files(with_task=False)
    task = (DEMO1 / "task.json").read_text()
    padded = task[:-1].rstrip().rstrip("}") + "}" + " " * (2 * 2**20) + "}"  # 2 MiB + a bit
    r = client.post("/api/demonstrations", files=files, data={"name": "big", "task": padded})
    assert r.status_code == 413, r.text
    assert r.json()["detail"] == "a form field is larger than the limit of 2 MiB"
    # Over Starlette's own 1 MiB default but within the file limit: read like a file.
    roomy = task + " " * (3 * 2**20 // 2)
    r = client.post("/api/demonstrations", files=files, data={"name": "roomy", "task": roomy})
    assert r.status_code == 201, r.text


def test_a_5000_digit_integer_is_422(shared_client: TestClient) -> None:
    for body in (_raw_body(demonstration_id="1" * 5000), _raw_body(**{"options.x": "9" * 5000})):
        r = _post_raw(shared_client, body)
        assert r.status_code == 422, r.text
        assert r.json()["detail"] == "body: a number with 5000 digits; at most 4300 are accepted"
    # Digits inside a string are text.
    r = _post_raw(shared_client, _raw_body(method='"' + "1" * 5000 + '"'))
    assert r.status_code == 422 and "method" in r.json()["detail"]


def test_a_5000_digit_integer_in_task_json_is_422_naming_the_file(client: TestClient) -> None:
    task = '{"primary": {"a": ' + "1" * 5000 + "}}"
    r = client.post(
        "/api/demonstrations",
        files=demo_files(with_task=False),
        data={"name": "digits", "task": task},
    )
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith("task.json: a number with 5000 digits")


@pytest.mark.parametrize("coding", ["gzip", "deflate", "br, gzip"])
def test_a_compressed_body_is_415(shared_client: TestClient, coding: str) -> None:
    import gzip

    body = gzip.compress(json.dumps(plan_body()).encode())
    r = shared_client.post("/api/plans", content=body, headers={**JSON, "content-encoding": coding})
    assert r.status_code == 415, r.text
    assert "content encoding" in r.json()["detail"]
    r = shared_client.post(
        "/api/plans",
        content=json.dumps(plan_body()),
        headers={**JSON, "content-encoding": "identity"},
    )
    assert r.status_code == 201, r.text


def test_an_integral_float_is_the_integer_json_schema_says_it_is(
    shared_client: TestClient,
) -> None:
    r = _post_raw(shared_client, _raw_body(demonstration_id="1.0"))
    assert r.status_code == 201, r.text
    assert r.json()["demonstration_id"] == 1
    r = _post_raw(shared_client, _raw_body(demonstration_id="96941.0"))
    assert r.status_code == 404  # an integer, not a validation error: no such demonstration
    for token in ("1.5", "true", '"1"', "1e300"):
        r = _post_raw(shared_client, _raw_body(demonstration_id=token))
        assert r.status_code == 422, (token, r.text)
        assert "demonstration_id" in r.json()["detail"]


def test_a_doubled_host_or_origin_is_400(shared_client: TestClient) -> None:
    for headers in (
        [("host", "testserver"), ("host", "testserver")],
        [("origin", "http://testserver"), ("origin", "http://attacker.example")],
    ):
        r = shared_client.post("/api/plans", json=plan_body(), headers=headers)
        assert r.status_code == 400, r.text
        assert "more than one" in r.json()["detail"]
