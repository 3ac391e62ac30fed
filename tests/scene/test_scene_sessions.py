"""A tab's session: its ``?plan=`` query is read however slow its page is, and waiting for it
neither holds up the session nor viser's callback pool (a fake client for the first, a real
viser server and a bare websocket tab, which never answers, for the second); a tab that goes
while its session is being built leaves no session behind."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import viser
from websockets.sync.client import connect

import app.scene.page_query as page_query
import app.scene.server as scene_server
from app.scene import SceneHandle, start_scene
from app.scene.viser_private import camera_message
from app.service import PlanningService
from scene.conftest import CONNECT_TIMEOUT_S, STEP_TIMEOUT_S, scene_settings, wait_until


class _SlowPage:
    """A tab whose page answers the ``n_busy + 1``-th request for a key (the earlier ones
    time out, as when the page is still busy with the scene)."""

    def __init__(self, n_busy: int, answer: str | None) -> None:
        self.n_busy = n_busy
        self.answer = answer
        self.asked = 0
        self.removed: list[str] = []
        self.local_storage = self

    def get_item(self, key: str, timeout: float | None = None) -> str | None:
        self.asked += 1
        if self.asked <= self.n_busy:
            raise TimeoutError("the page did not answer yet")
        return self.answer

    def remove_item(self, key: str) -> None:
        self.removed.append(key)


@pytest.fixture
def no_script(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(page_query, "run_javascript", lambda client, source: None)


@pytest.mark.usefixtures("no_script")
def test_a_slow_page_s_answer_is_still_read() -> None:
    page = _SlowPage(n_busy=5, answer="7")
    fake: Any = page
    assert page_query.read_page_query(fake, "plan", keep_waiting=lambda: True) == "7"
    assert page.asked == 6
    assert len(page.removed) == 1  # the key is cleaned up in the page


@pytest.mark.usefixtures("no_script")
def test_no_query_and_a_closed_tab_give_none() -> None:
    fake: Any = _SlowPage(n_busy=0, answer="")
    assert page_query.read_page_query(fake, "plan", keep_waiting=lambda: True) is None
    page = _SlowPage(n_busy=1_000_000, answer="7")  # busy until the tab closes
    fake = page
    assert page_query.read_page_query(fake, "plan", keep_waiting=lambda: page.asked < 3) is None
    assert page.asked == 3


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SceneHandle]:
    service = PlanningService(scene_settings(Path(tmp_path_factory.mktemp("page-query"))))
    handle = start_scene(service, service.settings)
    yield handle
    handle.stop()
    service.close()


def _bare_tab(scene: SceneHandle) -> Any:
    ws = connect(
        f"ws://127.0.0.1:{scene.port}/",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        open_timeout=CONNECT_TIMEOUT_S,
        max_size=None,
    )
    ws.send(camera_message())
    return ws


def _query_threads(client_id: int) -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == f"scene-page-query-{client_id}"]


def test_the_session_does_not_wait_for_the_page(scene: SceneHandle) -> None:
    """A bare tab never answers the query: its session is complete all the same, the wait
    goes on in a thread of its own, and ends when the tab goes."""
    with _bare_tab(scene):
        (client_id,) = wait_until(lambda: set(scene.clients), what="the bare tab's session")
        assert _query_threads(client_id), "nothing waits for the page's ?plan="
        assert scene.clients[client_id].plans == {}
    wait_until(lambda: client_id not in scene.clients, what="the closed tab to be dropped")
    wait_until(lambda: not _query_threads(client_id), what="the wait for its page to end")


def test_a_tab_gone_while_its_session_is_built_leaves_none(
    scene: SceneHandle, monkeypatch: pytest.MonkeyPatch
) -> None:
    built, release, closed = threading.Event(), threading.Event(), threading.Event()

    class HeldSession(scene_server.SceneSession):  # type: ignore[misc]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            built.set()
            release.wait(timeout=STEP_TIMEOUT_S)  # the tab closes meanwhile

        def close(self) -> None:
            super().close()
            closed.set()

    monkeypatch.setattr(scene_server, "SceneSession", HeldSession)
    ws = _bare_tab(scene)
    assert built.wait(timeout=STEP_TIMEOUT_S)
    ws.close()
    wait_until(lambda: not scene.server.get_clients(), what="viser to drop the tab")
    release.set()
    assert closed.wait(timeout=STEP_TIMEOUT_S), "the session of the closed tab was not closed"
    assert scene.clients == {}
