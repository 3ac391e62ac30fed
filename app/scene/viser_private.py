"""The one place the scene uses viser's private API, pinned to the viser version it was tested on.

viser offers no public way to run a script in one tab, and it keeps the tab's URL query to
itself, so the scene reaches past its public API here:

- :func:`run_javascript` queues viser's internal ``RunJavascriptMessage`` on one client's
  websocket (``client._websock_connection``);
- :func:`camera_message` encodes viser's internal ``ViewerCameraMessage``, the first message a
  browser tab sends, for clients without a browser (the token test, ``make load``'s soak);
- :data:`LOCAL_STORAGE_PREFIX` is the prefix viser's browser client puts before every key of
  ``client.local_storage`` (a script that writes there directly must use it);
- :func:`serve_hooks` puts a check in front of every request to viser's websockets server (the
  handshake guard of :mod:`app.security`) and a script at the top of the page viser serves
  (its ``index.html``), both through the ``process_request`` hook viser passes to
  ``websockets.asyncio.server.serve``;
- :func:`urdf_joint_frames` and :func:`urdf_meshes` read a ``ViserUrdf``'s joint frames and
  mesh handles (its ``_joint_map_values``, ``_joint_frames``, ``_meshes``), to send only the
  frames that moved and to hide links.

All are internals of viser :data:`TESTED_VISER_VERSION`, the version pinned in
``pyproject.toml``. Importing this module under any other viser raises
an :class:`UntestedViserError` that says what to do; ``tests/scene/test_viser_private.py`` checks
that the internals still behave as relied on.
"""

from __future__ import annotations

import contextlib
import gzip
import threading
from collections.abc import Callable, Iterator
from typing import Any

import viser

__all__ = [
    "LOCAL_STORAGE_PREFIX",
    "TESTED_VISER_VERSION",
    "UntestedViserError",
    "camera_message",
    "check_viser_version",
    "run_javascript",
    "serve_hooks",
    "urdf_joint_frames",
    "urdf_meshes",
]

TESTED_VISER_VERSION = "1.1.1"
LOCAL_STORAGE_PREFIX = "viser-user:"  # viser/client/src/MessageHandler.tsx, LOCAL_STORAGE_PREFIX


class UntestedViserError(ImportError):
    """The installed viser is not the version whose internals this module was tested on."""


def check_viser_version(version: str) -> None:
    """Raise :class:`UntestedViserError` unless ``version`` is :data:`TESTED_VISER_VERSION`."""
    if version != TESTED_VISER_VERSION:
        raise UntestedViserError(
            f"the 3D scene uses private parts of viser {TESTED_VISER_VERSION} "
            f"(app/scene/viser_private.py) but viser {version} is installed: install "
            f"viser=={TESTED_VISER_VERSION} (as pinned in pyproject.toml), or check "
            "run_javascript and LOCAL_STORAGE_PREFIX against the new viser, then raise "
            "TESTED_VISER_VERSION and the pin together"
        )


check_viser_version(viser.__version__)

# Imported after the check: under another viser the message may be gone or renamed.
from viser._messages import RunJavascriptMessage  # noqa: E402
from viser.extras import ViserUrdf  # noqa: E402


def urdf_joint_frames(drawing: ViserUrdf) -> list[tuple[Any, viser.SceneNodeHandle]]:
    """The (URDF joint, its frame handle) pairs of ``drawing``, in URDF joint order."""
    return list(zip(drawing._joint_map_values, drawing._joint_frames, strict=True))


def urdf_meshes(drawing: ViserUrdf) -> list[viser.SceneNodeHandle]:
    """The mesh handles of ``drawing``, named by their chain of links from the base."""
    return list(drawing._meshes)


def run_javascript(client: viser.ClientHandle, source: str) -> None:
    """Run ``source`` once in the tab of ``client`` (nothing is returned to the server)."""
    client._websock_connection.queue_message(RunJavascriptMessage(source=source))


def camera_message() -> bytes:
    """The first message a browser tab sends (its camera, msgpack as on viser's wire), which
    makes viser build the tab: what a client without a browser sends to open a session."""
    import msgspec
    from viser._messages import ViewerCameraMessage

    message = ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0),
        position=(2.0, 0.0, 1.0),
        fov=1.0,
        near=0.01,
        far=100.0,
        image_height=900,
        image_width=1400,
        look_at=(0.8, 0.2, 0.0),
        up_direction=(0.0, 0.0, 1.0),
    )
    return msgspec.msgpack.encode(message.as_serializable_dict())


ProcessRequest = Callable[[Any, Any], Any]  # (connection, request) → a response or None
_SERVE_LOCK = threading.Lock()


@contextlib.contextmanager
def serve_hooks(check: ProcessRequest | None = None, head_script: str = "") -> Iterator[None]:
    """While a ``viser.ViserServer`` is built inside this block, every request to its
    websockets server (page files and the websocket's handshake) goes first to ``check``
    (a response refuses it, ``None`` lets it through: e.g. :func:`app.security.handshake_check`),
    then to viser's page server; and its page (``/``, ``/index.html``) gets
    ``<script>head_script</script>`` first in its ``<head>`` (run before viser's client creates
    its WebGL canvas). Other files and websockets are left alone.

    viser 1.1.1 starts ``websockets.asyncio.server.serve`` in its own thread, with its page
    server as ``process_request``, and returns once it listens: ``serve`` is patched exactly
    while that call is made, once, under one lock (hooks do not nest).
    """
    import websockets.asyncio.server as ws_server
    from websockets.datastructures import Headers
    from websockets.http11 import Response

    tag = f"<script>{head_script}</script>".encode()
    original_serve = ws_server.serve
    pages: dict[bytes, bytes] = {}  # viser's payload (plain or gzip) → with the script

    def with_script(payload: bytes, gzipped: bool) -> bytes:
        if payload not in pages:
            html = gzip.decompress(payload) if gzipped else payload
            head = html.find(b"<head>")
            at = head + len(b"<head>") if head >= 0 else 0
            html = html[:at] + tag + html[at:]
            pages[payload] = gzip.compress(html) if gzipped else html
        return pages[payload]

    def page(inner: ProcessRequest | None, connection: Any, request: Any) -> Any:
        response = inner(connection, request) if inner is not None else None
        path = request.path.partition("?")[0]
        if (
            not head_script
            or response is None
            or response.status_code != 200
            or path not in ("/", "/index.html")
        ):
            return response
        gzipped = response.headers.get("Content-Encoding") == "gzip"
        body = with_script(bytes(response.body), gzipped)
        headers = Headers(
            [(k, v) for k, v in response.headers.raw_items() if k.lower() != "content-length"]
        )
        headers["Content-Length"] = str(len(body))
        return Response(response.status_code, response.reason_phrase, headers, body)

    def serve(*args: Any, **kwargs: Any) -> Any:
        inner = kwargs.get("process_request")

        def process_request(connection: Any, request: Any) -> Any:
            refused = check(connection, request) if check is not None else None
            return refused if refused is not None else page(inner, connection, request)

        kwargs["process_request"] = process_request
        return original_serve(*args, **kwargs)

    with _SERVE_LOCK:
        ws_server.serve = serve  # type: ignore[misc, assignment]
        try:
            yield
        finally:
            ws_server.serve = original_serve  # type: ignore[misc, assignment]
