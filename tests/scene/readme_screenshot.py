"""Regenerate the README's screenshots of the scene (not a test).

    .venv/bin/python tests/scene/readme_screenshot.py [assets/screenshots]

Starts the scene on a temporary data directory and saves, as Debian chromium sees them:

- ``scene.png``: a soup can poured into a tall coffee can with both methods side by side, the
  replay stopped where the baseline's container (on the second, translucent arm) is inside
  the coffee can: the can and that container drawn red, the "colliding" badge, the shaded
  stretch and the playhead on the tilt plot.
- ``feasibility_map.png``: the same task's C-frame feasibility map on a 12 × 12 grid, seen
  from the top preset.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.scene import start_scene
from app.scene.headless import VIEWPORT, launch
from app.service import PlanningService
from scene.conftest import REPO, ScenePage, scene_settings


def _settle(tab: ScenePage) -> None:
    for close in tab.page.locator(".mantine-Notification-closeButton").all():
        close.click()  # the "software WebGL" notice of the headless browser
    tab.page.wait_for_timeout(6000)  # SwiftShader: let the frame settle


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "assets" / "screenshots"
    out.mkdir(parents=True, exist_ok=True)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as data:
        service = PlanningService(scene_settings(Path(data)))
        scene = start_scene(service, service.settings)
        try:
            with sync_playwright() as pw:
                browser = launch(pw)
                page = browser.new_page(viewport=VIEWPORT)
                tab = ScenePage(page, scene).open()
                tab.choose("Primary preset", "Tomato soup can (YCB 005)")
                tab.choose("Passive preset", "Master Chef coffee can (YCB 002)")
                tab.wait_state(lambda s: s.passive.h > 0.13, "the coffee can")
                tab.set_number("Passive x [m]", 0.86)
                tab.wait_state(lambda s: abs(s.passive_xy_yaw[0] - 0.86) < 1e-9, "x")
                tab.set_number("Passive y [m]", 0.24)
                tab.wait_state(lambda s: abs(s.passive_xy_yaw[1] - 0.24) < 1e-9, "y")
                tab.choose("Method", "Both side by side")
                tab.wait_state(lambda s: s.method == "both", "both methods")
                tab.button("Plan").click()
                state = tab.wait_state(
                    lambda s: len(s.plans) == 2 and "pass" in s.status, "both plans"
                )
                cframe, baseline = state.plans["cframe"], state.plans["baseline"]
                # The C-frame row at which the baseline arm is deepest in its collision.
                hits = baseline.colliding_steps
                j = hits[len(hits) // 2]
                step = next(
                    (
                        k
                        for k in range(cframe.steps)
                        if baseline.step_at(float(cframe.time_s[k])) >= j
                    ),
                    cframe.steps // 2,
                )
                tab.set_number("Replay step", step)
                tab.wait_state(lambda s: s.replay_step == step and s.colliding, "the collision")
                page.get_by_text("Tilt of the held object").first.scroll_into_view_if_needed()
                _settle(tab)
                page.screenshot(path=str(out / "scene.png"))

                tab.open_folder("Feasibility map")
                tab.set_number("Map cells x", 12)
                tab.set_number("Map cells y", 12)
                page.get_by_label("Show feasibility map").check()
                tab.wait_state(lambda s: s.map_done and s.map_total == 144, "the map")
                tab.open_folder("View")
                tab.button("Top").click()
                _settle(tab)
                page.screenshot(path=str(out / "feasibility_map.png"))
                browser.close()
        finally:
            scene.stop()
            service.close()
    print(f"wrote {out / 'scene.png'} and {out / 'feasibility_map.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
