"""The scene's one use of viser's private API (app.scene.viser_private) still holds: the pinned
version is the installed one, another version fails at import with what to do, a queued script
reaches a tab's websocket, the localStorage prefix is the browser client's, and a script put in
the page's head is served (plain and gzip) and runs before viser's canvas is made."""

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
    serve_hooks,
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


def test_the_page_gets_the_head_script_plain_and_gzipped() -> None:
    import httpx

    script = "window.__headScriptTest = 7;"
    with serve_hooks(head_script=script):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    plain_server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        base = f"http://127.0.0.1:{server.get_port()}"
        for encoding in ("identity", "gzip"):  # httpx checks Content-Length and un-gzips
            for path in ("/", "/index.html", "/?fixedDpr=1"):
                page = httpx.get(base + path, headers={"Accept-Encoding": encoding})
                assert page.status_code == 200
                assert page.text.count(f"<script>{script}</script>") == 1, (encoding, path)
                assert page.text.index("<script>") == page.text.index("<head>") + len("<head>")
        assert httpx.get(base + "/no-such-file.js").status_code == 404
        # A server built outside the block is left as viser serves it.
        other = httpx.get(f"http://127.0.0.1:{plain_server.get_port()}/")
        assert other.status_code == 200 and script not in other.text
    finally:
        server.stop()
        plain_server.stop()


def test_one_hook_checks_every_request_first_and_puts_the_script_in_the_page() -> None:
    """The handshake's check and the page script are one chained hook: a request the check
    refuses gets the check's response (the page server never sees it), the rest get viser's
    page with the script; the check sees the websocket's handshake too."""
    import httpx
    from websockets.datastructures import Headers
    from websockets.http11 import Response
    from websockets.sync.client import connect
    from websockets.typing import Subprotocol

    seen: list[str] = []

    def check(connection: object, request: Any) -> Any:
        seen.append(request.path)
        if request.path.startswith("/refused"):
            return Response(418, "Teapot", Headers([("Content-Length", "2")]), b"no")
        return None

    script = "window.__chained = 1;"
    with serve_hooks(check=check, head_script=script):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        base = f"http://127.0.0.1:{server.get_port()}"
        refused = httpx.get(base + "/refused")
        assert (refused.status_code, refused.text) == (418, "no")
        page = httpx.get(base + "/")
        assert page.status_code == 200 and page.text.count(f"<script>{script}</script>") == 1
        protocol = Subprotocol(f"viser-v{viser.__version__}")
        with connect(base.replace("http", "ws") + "/?ws=1", subprotocols=[protocol]):
            pass
        assert seen == ["/refused", "/", "/?ws=1"]  # the websocket's handshake too
    finally:
        server.stop()


@pytest.mark.browser
def test_software_webgl_pages_draw_without_multisampling(browser: Any) -> None:
    """The scene's page script, before viser's canvas is made: SwiftShader (the test
    browser) is recognised, the scene's WebGL context has no multisampling, and its pixel
    ratio is fixed (viser's ``?fixedDpr``) at the software one unless the address gives one."""
    from app.scene.software_gl import PAGE_SCRIPT, SOFTWARE_DPR

    with serve_hooks(head_script=PAGE_SCRIPT):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    context = browser.new_context()
    try:
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{server.get_port()}/")
        found = page.evaluate("window.motionTransferWebGL")
        assert found["software"] is True and "SwiftShader" in found["renderer"]
        page.wait_for_selector("canvas", timeout=CONNECT_TIMEOUT_S * 1000)
        attributes = page.evaluate(
            """() => [...document.querySelectorAll("canvas")]
                .map((c) => c.getContext("webgl2"))
                .filter((gl) => gl !== null)
                .map((gl) => gl.getContextAttributes().antialias)"""
        )
        assert attributes and not any(attributes), attributes
        assert found["fixedDpr"] == SOFTWARE_DPR and f"fixedDpr={SOFTWARE_DPR}" in page.url
        canvas_widths = """() => [...document.querySelectorAll("canvas")]
            .filter((c) => c.getContext("webgl2") !== null)
            .map((c) => [c.width, c.clientWidth])"""
        page.wait_for_function(f"({canvas_widths})().some(([w, css]) => w > 0 && css > 0)")
        width, css = max(page.evaluate(canvas_widths))  # the scene's (others: 0 wide)
        assert width == pytest.approx(SOFTWARE_DPR * css, abs=1)
        # The address's own ratio is kept, as are its other parameters.
        page.goto(f"http://127.0.0.1:{server.get_port()}/?plan=3&fixedDpr=1")
        assert page.evaluate("window.motionTransferWebGL.fixedDpr") == 1
        assert "plan=3" in page.url and "fixedDpr=1" in page.url
    finally:
        context.close()
        server.stop()


def test_a_urdf_drawings_joint_frames_and_meshes_are_read(tmp_path: Path) -> None:
    import yourdfpy
    from viser.extras import ViserUrdf

    from app.scene.viser_private import urdf_joint_frames, urdf_meshes

    box = '<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>'
    (tmp_path / "two.urdf").write_text(
        f"""<robot name="two">
          <link name="base">{box}</link><link name="left_arm">{box}</link>
          <joint name="left_j" type="revolute"><parent link="base"/><child link="left_arm"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        </robot>""",
        encoding="utf-8",
    )
    urdf = yourdfpy.URDF.load(str(tmp_path / "two.urdf"))
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        drawing = ViserUrdf(server, urdf, root_node_name="/two")
        ((joint, frame),) = urdf_joint_frames(drawing)
        assert joint.name == "left_j" and joint.child == "left_arm"
        frame.position = (0.0, 0.0, 0.5)  # a frame handle: what RobotDrawing.show sets
        meshes = urdf_meshes(drawing)
        assert len(meshes) == 2 and any("left_arm" in m.name for m in meshes)
    finally:
        server.stop()
