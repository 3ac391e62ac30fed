"""Fixtures of the scene tests: a real planning service on a temporary data directory, the
viser scene on a free port, and Debian chromium driven by Playwright with software WebGL.

Browser steps get generous timeouts: SwiftShader renders the Baxter's meshes on two cores.
"""

from __future__ import annotations

import logging
import os
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.scene import SceneHandle, start_scene
from app.scene.headless import CHROMIUM, VIEWPORT, control_row_xpath, launch
from app.scene.session import SceneSession
from app.scene.state import ClientState
from app.service import PlanningService
from app.settings import Settings

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "test-artifacts"
# Failure bounds, not speed checks: generous because CI machines are shared and a scene's
# first page load or plan can take tens of seconds on a busy one.
CONNECT_TIMEOUT_S = 120.0
STEP_TIMEOUT_S = 60.0


@pytest.fixture(autouse=True)
def _no_env_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    """Keep a developer's MOTION_TRANSFER_* variables out of the tests."""
    for key in list(os.environ):
        if key.startswith("MOTION_TRANSFER_"):
            monkeypatch.delenv(key)


def scene_settings(data_dir: Path, **overrides: Any) -> Settings:
    values: dict[str, Any] = {
        "data_dir": data_dir,
        "viser_port": 0,
        "workers": 1,
        "executor": "thread",  # the scene plans in its own threads; no worker processes
        "allowed_hosts": "testserver",  # Starlette's TestClient
        **overrides,
    }
    return Settings(**values)


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[PlanningService]:
    svc = PlanningService(scene_settings(tmp_path_factory.mktemp("scene-data")))
    yield svc
    svc.close()


@pytest.fixture(scope="module")
def scene(service: PlanningService) -> Iterator[SceneHandle]:
    handle = start_scene(service, service.settings)
    yield handle
    handle.stop()


def wait_until(
    predicate: Callable[[], Any], timeout_s: float = STEP_TIMEOUT_S, what: str = "condition"
) -> Any:
    """Poll ``predicate`` until it returns something truthy; that value is returned."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = launch(pw)
        yield b
        b.close()


@pytest.fixture
def context(browser: Any) -> Iterator[Any]:
    ctx = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    ctx.set_default_timeout(STEP_TIMEOUT_S * 1000)
    yield ctx
    ctx.close()


class ScenePage:
    """One browser tab on the scene, with the server-side session it is connected to."""

    def __init__(self, page: Any, scene: SceneHandle) -> None:
        self.page = page
        self.scene = scene
        self.client_id = -1

    def open(self, query: str = "") -> ScenePage:
        before = set(self.scene.clients)
        self.page.goto(f"{self.scene.url}/{query}")
        self.button("Plan").wait_for(timeout=CONNECT_TIMEOUT_S * 1000)
        new = wait_until(
            lambda: set(self.scene.clients) - before, CONNECT_TIMEOUT_S, "the tab's session"
        )
        (self.client_id,) = new
        return self

    @property
    def state(self) -> ClientState:
        return self.scene.clients[self.client_id]

    @property
    def session(self) -> SceneSession:
        return self.scene.session(self.client_id)

    def wait_state(self, predicate: Callable[[ClientState], Any], what: str) -> ClientState:
        """The tab's first state (polled) for which ``predicate`` holds."""

        def check() -> ClientState | None:
            state = self.state
            return state if predicate(state) else None

        result: ClientState = wait_until(check, STEP_TIMEOUT_S, what)
        return result

    # viser lays every control out as a row: the label, then its input(s).
    def _row(self, label: str) -> Any:
        return self.page.locator(control_row_xpath(label))

    def number_input(self, label: str) -> Any:
        """The number box beside a slider (typing there moves the slider)."""
        return self._row(label).locator("input.mantine-NumberInput-input")

    def set_number(self, label: str, value: float) -> None:
        box = self.number_input(label)
        box.fill(f"{value:g}")
        box.press("Enter")

    def set_text(self, label: str, value: str) -> None:
        box = self._row(label).locator("input.mantine-TextInput-input")
        box.fill(value)
        box.press("Enter")

    def choose(self, label: str, option: str) -> None:
        self._row(label).locator("input.mantine-Select-input").click()
        self.page.get_by_role("option", name=option, exact=True).click()

    def button(self, name: str) -> Any:
        return self.page.get_by_role("button", name=name, exact=True)

    def open_folder(self, title: str) -> None:
        self.page.get_by_text(title, exact=True).click()

    def verdict_cell(self, text: str) -> Any:
        return self.page.get_by_role("cell", name=text, exact=True)

    def verdict_column(self, title: str) -> Any:
        """The verdict table's column of a method (headed by its colour swatch and title)."""
        return self.page.get_by_role("columnheader", name=re.compile(rf"^\W*{re.escape(title)}$"))

    def canvas_size(self) -> tuple[float, float]:
        """The scene canvas's width and height on the page [CSS px] (the camera's
        ``image_width``/``image_height`` are its drawing buffer's: × the pixel ratio, which
        the page fixes below 1 on a software renderer)."""
        box = self.page.locator("canvas").first.bounding_box()
        assert box is not None, "the scene's canvas is not on the page"
        return float(box["width"]), float(box["height"])

    def pixel(self, point: Any) -> tuple[float, float]:
        """Where a world point (3,) [m] is on the page, from the tab's camera as it reports
        it (x right, y down from the canvas' top left) [CSS px]."""
        cam = self.scene.server.get_clients()[self.client_id].camera
        pos, target = np.asarray(cam.position), np.asarray(cam.look_at)
        forward = (target - pos) / np.linalg.norm(target - pos)
        right = np.cross(forward, np.asarray(cam.up_direction))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        d = np.asarray(point, dtype=float) - pos
        depth = d @ forward
        half = np.tan(cam.fov / 2.0)
        w, h = self.canvas_size()
        x_ndc = (d @ right) / (depth * half * (w / h))
        y_ndc = (d @ up) / (depth * half)
        return (x_ndc + 1.0) / 2.0 * w, (1.0 - y_ndc) / 2.0 * h

    def panel_left_px(self) -> float:
        """The left edge of viser's control panel on the page [px]."""
        box = self.page.get_by_text("motion-transfer", exact=True).first.bounding_box()
        assert box is not None, "the panel's title is not on the page"
        return float(box["x"])

    def screenshot(self, name: str) -> Path:
        ARTIFACTS.mkdir(exist_ok=True)
        path = ARTIFACTS / name
        self.page.screenshot(path=str(path))
        return path


@pytest.fixture
def open_tab(context: Any, scene: SceneHandle) -> Callable[..., ScenePage]:
    """``open_tab(query="")`` → a connected :class:`ScenePage` in a new tab."""

    def make(query: str = "") -> ScenePage:
        return ScenePage(context.new_page(), scene).open(query)

    return make


@pytest.fixture
def no_errors_logged(caplog: pytest.LogCaptureFixture) -> Iterator[None]:
    """Fail the test if anything (any thread) logs an error while it runs."""
    caplog.set_level(logging.WARNING)
    yield
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert not errors, "errors were logged: " + "; ".join(r.getMessage() for r in errors)


def plain(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip()
