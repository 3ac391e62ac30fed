"""Regenerate the README's screenshot of the scene mid-replay (not a test).

    .venv/bin/python tests/scene/readme_screenshot.py [assets/screenshots/scene.png]

Starts the scene on a temporary data directory, plans a soup can poured into a tall coffee
can with both methods side by side (the baseline's path hits the can: drawn red), stops the
replay at the C-frame plan's largest tilt and saves the page as seen by Debian chromium.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.scene import start_scene
from app.service import PlanningService
from scene.conftest import CHROMIUM, CHROMIUM_ARGS, REPO, VIEWPORT, ScenePage, scene_settings


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "assets" / "screenshots" / "scene.png"
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as data:
        service = PlanningService(scene_settings(Path(data)))
        scene = start_scene(service, service.settings)
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(
                    executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS
                )
                page = browser.new_page(viewport=VIEWPORT)
                tab = ScenePage(page, scene).open()
                tab.choose("Primary preset", "Tomato soup can (YCB 005)")
                tab.choose("Passive preset", "Master Chef coffee can (YCB 002)")
                tab.set_number("Passive x [m]", 0.86)
                tab.set_number("Passive y [m]", 0.24)
                tab.choose("Method", "Both side by side")
                tab.wait_state(lambda s: s.method == "both", "both methods")
                tab.button("Plan").click()
                state = tab.wait_state(lambda s: len(s.plans) == 2, "both plans")
                view = state.plans["cframe"]
                step = int(np.argmax(view.tilt_deg))
                tab.set_number("Replay step", step)
                tab.wait_state(lambda s: s.replay_step == step, "the pour")
                camera = scene.server.get_clients()[tab.client_id].camera
                camera.position = (1.6, -0.55, 0.45)
                camera.look_at = (0.76, 0.3, 0.0)
                for close in page.locator(".mantine-Notification-closeButton").all():
                    close.click()  # the "software WebGL" notice of the headless browser
                page.wait_for_timeout(6000)  # SwiftShader: let the frame settle
                out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(out))
                browser.close()
        finally:
            scene.stop()
            service.close()
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
