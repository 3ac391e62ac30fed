"""Read the tab's own URL query (``?plan=<id>``) from the server side."""

from __future__ import annotations

import json
import uuid

import viser

from app.scene.viser_private import LOCAL_STORAGE_PREFIX, run_javascript

__all__ = ["read_page_query"]


def read_page_query(client: viser.ClientHandle, key: str, timeout_s: float) -> str | None:
    """Value of ``?key=`` in the tab's own URL, or ``None``.

    viser does not pass the page URL to the server (its websocket URL drops the query), so a
    one-line script copies the value into the tab's localStorage under a key unique to this
    connection, which the server then reads through viser's localStorage API (the script and
    the key's prefix are viser internals: :mod:`app.scene.viser_private`).
    """
    token = f"motion-transfer-query-{uuid.uuid4().hex}"
    script = (
        "try { localStorage.setItem("
        f"{json.dumps(LOCAL_STORAGE_PREFIX + token)}, "
        f"new URLSearchParams(window.location.search).get({json.dumps(key)}) ?? ''"
        "); } catch (e) {}"
    )
    run_javascript(client, script)
    try:
        value = client.local_storage.get_item(token, timeout=timeout_s)
    except (RuntimeError, TimeoutError):
        return None
    client.local_storage.remove_item(token)
    return value or None
