"""/docs and /redoc work offline, and the OpenAPI request examples succeed as shown."""

from __future__ import annotations

import re
from typing import Any

import pytest
from fastapi.testclient import TestClient

ASSET = re.compile(r"""(?:src|href)\s*=\s*["']([^"']+)["']|url\(\s*['"]?([^'")]+)""")
JS_URL = re.compile(r"""(?:url|openapi_url|spec-url)\s*[:=]\s*['"]([^'"]+)['"]""")


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_docs_pages_reference_no_other_host(shared_client: TestClient, page: str) -> None:
    r = shared_client.get(page)
    assert r.status_code == 200
    html = r.text
    assert "cdn." not in html and "fonts.googleapis" not in html
    links = [a or b for a, b in ASSET.findall(html)] + JS_URL.findall(html)
    assert links, "the page loads nothing?"
    for link in links:
        assert link.startswith("/") and not link.startswith("//"), link
        assert shared_client.get(link).status_code == 200, link  # packaged, served here


def _examples(schema: dict[str, Any], spec: dict[str, Any]) -> list[dict[str, Any]]:
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[1]
        schema = spec["components"]["schemas"][name]
    return list(schema.get("examples", []))


def test_every_request_example_succeeds_as_shown(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    sent = 0
    for path, operations in spec["paths"].items():
        for method, op in operations.items():
            content = op.get("requestBody", {}).get("content", {})
            if "application/json" not in content:
                continue
            examples = _examples(content["application/json"]["schema"], spec)
            assert examples, f"{method.upper()} {path} shows no example"
            for example in examples:
                r = client.request(method, path, json=example)
                assert 200 <= r.status_code < 300, (path, example, r.text)
                sent += 1
    assert sent >= 4  # two for POST /api/plans, two for /api/plans/compare


def test_the_limits_are_in_the_openapi_description(shared_client: TestClient) -> None:
    text = shared_client.get("/openapi.json").json()["info"]["description"]
    for fact in ("5 MiB", "tracker steps per recorded row", "1024 MiB", "MOTION_TRANSFER_TOKEN"):
        assert fact in text
