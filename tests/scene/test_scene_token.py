"""With ``MOTION_TRANSFER_TOKEN`` set, the scene (page and websocket, through which a tab
plans, saves and uploads) needs the token's cookie; the scene's tabs are capped; its uploads
obey the API's limits. A real viser server and a bare websocket client."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import viser
import zstandard
from websockets.exceptions import InvalidStatus
from websockets.sync.client import ClientConnection, connect

from app.scene import SceneHandle, start_scene
from app.scene.upload import PendingUpload
from app.scene.viser_private import camera_message
from app.security import SCENE_COOKIE
from app.service import PlanningService
from planner.errors import DemonstrationFormatError
from scene.conftest import scene_settings, wait_until

SUBPROTOCOL = f"viser-v{viser.__version__}"
TOKEN = "s3cret-token"
ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"


@pytest.fixture(scope="module")
def token_scene(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SceneHandle]:
    data = tmp_path_factory.mktemp("token-scene")
    service = PlanningService(scene_settings(Path(data), token=TOKEN, max_scene_tabs=2))
    handle = start_scene(service, service.settings)
    yield handle
    handle.stop()
    service.close()


def _open(scene: SceneHandle, cookie: str | None = None) -> ClientConnection:
    """A bare tab: the websocket, and the camera message a browser sends first (viser builds
    the tab's session on it)."""
    headers = {} if cookie is None else {"Cookie": cookie}
    ws = connect(
        f"ws://127.0.0.1:{scene.port}/",
        subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
        additional_headers=headers,
        open_timeout=10,
        max_size=None,  # the scene's first message is over websockets' 1 MiB default
    )
    ws.send(camera_message())
    return ws


def _told_full(ws: ClientConnection) -> bool:
    """Whether the scene says it is full in what the tab receives (until it goes quiet).

    viser sends zstd frames of msgpack (``viser/infra/_infra.py``): the text is in the frame.
    """
    while True:
        try:
            message = ws.recv(timeout=5)
        except TimeoutError:
            return False
        assert isinstance(message, bytes)
        start = message.find(ZSTD_MAGIC)
        if start >= 0:
            text = zstandard.ZstdDecompressor().decompressobj().decompress(message[start:])
            if b"scene is full" in text:
                return True


def _cookie(scene: SceneHandle) -> str:
    """The cookie the page sets for the right token (as a browser would keep it)."""
    r = httpx.get(f"http://127.0.0.1:{scene.port}/?token={TOKEN}&plan=7")
    assert r.status_code == 303
    assert r.headers["location"] == "/?plan=7"  # the token leaves the address bar
    set_cookie = r.headers["set-cookie"]
    assert "HttpOnly" in set_cookie and "SameSite=Strict" in set_cookie
    assert TOKEN not in set_cookie  # an HMAC of it, not the token
    return set_cookie.split(";", 1)[0]


def test_without_the_token_no_websocket_and_a_form_for_the_page(token_scene: SceneHandle) -> None:
    with pytest.raises(InvalidStatus) as refused:
        _open(token_scene)
    assert refused.value.response.status_code == 401
    with pytest.raises(InvalidStatus) as forged:
        _open(token_scene, f"{SCENE_COOKIE}=not-the-hmac")
    assert forged.value.response.status_code == 401
    page = httpx.get(f"http://127.0.0.1:{token_scene.port}/?plan=3")
    assert page.status_code == 401
    assert 'name="token"' in page.text and 'name="plan" value="3"' in page.text
    wrong = httpx.get(f"http://127.0.0.1:{token_scene.port}/?token=guess")
    assert wrong.status_code == 401 and "Wrong token" in wrong.text
    assert token_scene.clients == {}  # no session was built for anyone


def test_the_token_cookie_opens_the_page_and_the_websocket(token_scene: SceneHandle) -> None:
    cookie = _cookie(token_scene)
    page = httpx.get(f"http://127.0.0.1:{token_scene.port}/", headers={"Cookie": cookie})
    assert page.status_code == 200 and "<html" in page.text.lower()
    with _open(token_scene, cookie) as ws:
        assert isinstance(ws.recv(timeout=10), bytes)
        wait_until(lambda: len(token_scene.clients) == 1, what="the tab's session")
    wait_until(lambda: not token_scene.clients, what="the session closed with the socket")


def test_tabs_past_the_cap_get_no_session_and_sockets_past_twice_are_refused(
    token_scene: SceneHandle,
) -> None:
    cookie = _cookie(token_scene)
    sockets = [_open(token_scene, cookie) for _ in range(4)]  # 2 tabs + 2 told it is full
    try:
        told = [_told_full(ws) for ws in sockets]
        assert sorted(told) == [False, False, True, True]  # in the page of the two past the cap
        wait_until(lambda: len(token_scene.clients) == 2, what="two sessions")
        with pytest.raises(InvalidStatus) as refused:
            _open(token_scene, cookie)
        assert refused.value.response.status_code == 503
        page = httpx.get(f"http://127.0.0.1:{token_scene.port}/", headers={"Cookie": cookie})
        assert page.status_code == 503 and "full" in page.text
        assert len(token_scene.clients) == 2
    finally:
        for ws in sockets:
            ws.close()
    wait_until(lambda: not token_scene.clients, what="every session closed")
    with _open(token_scene, cookie) as ws:  # room again
        ws.recv(timeout=10)
        wait_until(lambda: len(token_scene.clients) == 1, what="a session again")


def test_scene_uploads_have_the_api_file_limit(token_scene: SceneHandle) -> None:
    limit = token_scene._service.settings.max_upload_bytes
    assert limit == 5 * 1024 * 1024
    header = b"time,left_s0\n"
    with pytest.raises(DemonstrationFormatError, match=f"larger than {limit} bytes"):
        PendingUpload().add("joint_angles.csv", header + b"0" * limit, limit)
