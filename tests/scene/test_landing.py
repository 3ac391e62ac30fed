"""The landing page served at ``/``: what it says, and that every link on it resolves."""

from __future__ import annotations

import re
import socket
import warnings
from collections.abc import Iterator
from html.parser import HTMLParser
from urllib.parse import urlsplit

import httpx
import pytest

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

from app.api.main import create_app

from .conftest import scene_settings


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []
        self.iframes: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if name in ("href", "src") and value:
                self.urls.append(value)
                if tag == "iframe":
                    self.iframes.append(value)


def _links(html: str) -> _Links:
    parser = _Links()
    parser.feed(html)
    return parser


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def without_scene(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = scene_settings(tmp_path_factory.mktemp("landing"), scene_enabled=False)
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.fixture(scope="module")
def with_scene(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TestClient, int]]:
    port = _free_port()
    settings = scene_settings(tmp_path_factory.mktemp("landing-scene"), viser_port=port)
    with TestClient(create_app(settings)) as client:
        yield client, port


def test_landing_page_says_what_the_tool_is(without_scene: TestClient) -> None:
    r = without_scene.get("/")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    text = r.text
    assert "<title>motion-transfer" in text
    for phrase in ("Baxter", "C-frames", "demonstration", "REST API"):
        assert phrase in text
    links = _links(text)
    assert "/docs" in links.urls and "/scene" in links.urls
    assert links.iframes == ["/scene"]  # the scene, embedded


def test_every_local_link_resolves(without_scene: TestClient) -> None:
    links = _links(without_scene.get("/").text)
    local = sorted({u for u in links.urls if not urlsplit(u).netloc and u != "/scene"})
    assert local, "no local links found"
    for url in local:
        r = without_scene.get(url)
        assert r.status_code == 200, (url, r.status_code)
    assert without_scene.get("/style.css").headers["content-type"].startswith("text/css")
    js = without_scene.get("/landing.js")
    assert "javascript" in js.headers["content-type"]


def test_scene_link_without_the_scene_is_a_clear_404(without_scene: TestClient) -> None:
    r = without_scene.get("/scene", follow_redirects=False)
    assert r.status_code == 404
    assert "scene" in r.text


def test_scene_link_reaches_the_viser_server(with_scene: tuple[TestClient, int]) -> None:
    client, port = with_scene
    r = client.get("/scene", follow_redirects=False)
    assert r.status_code == 307
    target = urlsplit(r.headers["location"])
    assert target.port == port and target.path == "/"
    page = httpx.get(f"http://127.0.0.1:{port}/", timeout=10.0)
    assert page.status_code == 200 and "<html" in page.text.lower()


def test_the_landing_page_has_an_icon_not_a_404(without_scene: TestClient) -> None:
    page = without_scene.get("/").text
    icon = re.search(r'<link rel="icon"[^>]*href="([^"]+)"', page)
    assert icon is not None, "no <link rel=icon>: the browser would ask for /favicon.ico"
    r = without_scene.get(icon.group(1))
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("image/svg+xml")
    assert "<svg" in r.text
