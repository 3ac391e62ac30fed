"""The headless browser the scene is checked and measured with (the browser tests, the README's
screenshots, ``bench/scene_bench.py``): Debian chromium driven by Playwright, WebGL rendered in
software by SwiftShader (what a machine without a usable GPU gets), at one window size.

Nothing here is imported by the running scene.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["CHROMIUM", "CHROMIUM_ARGS", "VIEWPORT", "control_row_xpath", "launch"]

CHROMIUM = Path("/usr/bin/chromium")  # Debian's package (apt-get install chromium)
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
VIEWPORT = {"width": 1400, "height": 900}  # [px]


def launch(playwright: Any) -> Any:
    """A headless :data:`CHROMIUM` (a Playwright ``Browser``) from a started Playwright."""
    return playwright.chromium.launch(
        executable_path=str(CHROMIUM), headless=True, args=list(CHROMIUM_ARGS)
    )


def control_row_xpath(label: str) -> str:
    """The XPath of a panel control's row (viser lays every control out as its label, then
    its input(s)), e.g. to find the number box beside a slider."""
    exact = f'normalize-space(text())="{label}"'
    return f'xpath=//label[{exact}]/ancestor::div[contains(@class,"mantine-Flex-root")][1]'
