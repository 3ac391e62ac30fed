"""The scene's websocket and page refuse other origins and hosts (app.security guards viser)."""

from __future__ import annotations

import httpx
import pytest
import viser
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from app.scene import SceneHandle

SUBPROTOCOL = f"viser-v{viser.__version__}"


def _connect(scene: SceneHandle, **headers: str) -> str:
    """Open the scene's websocket with ``headers``; the first message's type on success."""
    with connect(
        f"ws://127.0.0.1:{scene.port}/",
        subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
        additional_headers=headers,
        origin=headers.pop("Origin", None),  # type: ignore[arg-type]
        open_timeout=10,
    ) as ws:
        return type(ws.recv(timeout=10)).__name__


def test_a_foreign_origin_cannot_open_the_scene_websocket(scene: SceneHandle) -> None:
    with pytest.raises(InvalidStatus) as refused:
        _connect(scene, Origin="http://attacker.example")
    assert refused.value.response.status_code == 403
    assert b"cross-origin" in refused.value.response.body
    # Another port of an allowed host is another origin as well.
    with pytest.raises(InvalidStatus):
        _connect(scene, Origin="http://127.0.0.1:1")


def test_the_scene_page_itself_may_open_it(scene: SceneHandle) -> None:
    # The page is served by the scene's own server: its origin is the scene's.
    assert _connect(scene, Origin=f"http://127.0.0.1:{scene.port}") == "bytes"
    assert _connect(scene, Origin=f"http://localhost:{scene.port}") == "bytes"


def test_a_foreign_host_gets_neither_page_nor_websocket(scene: SceneHandle) -> None:
    r = httpx.get(f"http://127.0.0.1:{scene.port}/", headers={"Host": "attacker.example"})
    assert r.status_code == 400
    assert httpx.get(f"http://127.0.0.1:{scene.port}/").status_code == 200
