"""The scene's one use of viser's private API (app.scene.viser_private) still holds: the pinned
version is the installed one, another version fails at import with what to do, a queued script
reaches a tab's websocket, and the localStorage prefix is the browser client's."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
import viser

from app.scene.viser_private import (
    LOCAL_STORAGE_PREFIX,
    TESTED_VISER_VERSION,
    UntestedViserError,
    check_viser_version,
    run_javascript,
)

from .conftest import CONNECT_TIMEOUT_S

REPO = Path(__file__).resolve().parents[2]


def test_the_tested_viser_is_the_installed_and_the_pinned_one() -> None:
    assert viser.__version__ == TESTED_VISER_VERSION
    pins = re.findall(r'"viser==([^"]+)"', (REPO / "pyproject.toml").read_text(encoding="utf-8"))
    assert pins == [TESTED_VISER_VERSION]


def test_another_viser_is_refused_with_what_to_do() -> None:
    check_viser_version(TESTED_VISER_VERSION)
    with pytest.raises(UntestedViserError, match=r"viser 9\.9\.9 is installed.*viser==1\.1\.1"):
        check_viser_version("9.9.9")
    # At import: the module cannot be used under a viser it was not tested with.
    code = "import viser; viser.__version__ = '9.9.9'; import app.scene.viser_private"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert out.returncode != 0
    assert "UntestedViserError" in out.stderr and "viser 9.9.9 is installed" in out.stderr


def test_only_the_wrapper_touches_viser_internals() -> None:
    private = re.compile(r"viser\._|_websock_connection|_messages")
    users = sorted(
        str(path.relative_to(REPO))
        for path in (REPO / "app").rglob("*.py")
        if private.search(path.read_text(encoding="utf-8"))
    )
    assert users == ["app/scene/viser_private.py"]


def test_the_local_storage_prefix_is_the_browser_clients() -> None:
    source = Path(viser.__file__).parent / "client" / "src" / "MessageHandler.tsx"
    if not source.is_file():
        pytest.skip(f"viser's client source is not installed ({source})")
    (prefix,) = re.findall(
        r'LOCAL_STORAGE_PREFIX\s*=\s*"([^"]*)"', source.read_text(encoding="utf-8")
    )
    assert prefix == LOCAL_STORAGE_PREFIX


@pytest.mark.browser
def test_a_script_runs_in_its_tab_and_writes_where_viser_reads(browser: Any) -> None:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    connected: list[viser.ClientHandle] = []
    ready = threading.Event()

    def on_connect(client: viser.ClientHandle) -> None:
        connected.append(client)
        ready.set()

    server.on_client_connect(on_connect)
    context = browser.new_context()
    try:
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{server.get_port()}/")
        assert ready.wait(CONNECT_TIMEOUT_S), "the page did not connect"
        (client,) = connected
        run_javascript(client, "window.__viserPrivateTest = 41 + 1;")
        page.wait_for_function("window.__viserPrivateTest === 42", timeout=30_000)
        # A key written with the prefix is the key viser's localStorage API reads.
        key = f"viser-private-test-{time.time_ns()}"
        run_javascript(
            client, f"localStorage.setItem({json.dumps(LOCAL_STORAGE_PREFIX + key)}, 'v');"
        )
        assert client.local_storage.get_item(key, timeout=30.0) == "v"
    finally:
        context.close()
        server.stop()
