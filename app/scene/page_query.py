"""Read the tab's own URL query (``?plan=<id>``) from the server side."""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable

import viser

from app.scene.viser_private import LOCAL_STORAGE_PREFIX, run_javascript

__all__ = ["read_page_query"]

# How long one request for the page's answer waits before it is sent again (the tab being
# still open) [s]. Not a limit on the page: a busy page answers whenever it gets to it.
ASK_AGAIN_S = 30.0
# What every page-query token starts with (bench/load.py spots a built session by it).
QUERY_TOKEN_PREFIX = "motion-transfer-query-"


def read_page_query(
    client: viser.ClientHandle, key: str, keep_waiting: Callable[[], bool]
) -> str | None:
    """Value of ``?key=`` in the tab's own URL, or ``None`` (no such query, or the tab went
    away before its page answered).

    viser does not pass the page URL to the server (its websocket URL drops the query), so a
    one-line script copies the value into the tab's localStorage under a key unique to this
    connection, which the server then reads through viser's localStorage API (the script and
    the key's prefix are viser internals: :mod:`app.scene.viser_private`).

    The page runs the script after the scene and the panel sent before it, which a loaded
    software-rendered page takes seconds to get through: this waits for the answer for as
    long as ``keep_waiting()`` holds (the tab is open), with no deadline of its own — a
    deadline dropped the linked plan of a page slower than it. Call it from a thread of its
    own, not from viser's callback pool.
    """
    token = f"{QUERY_TOKEN_PREFIX}{uuid.uuid4().hex}"
    script = (
        "try { localStorage.setItem("
        f"{json.dumps(LOCAL_STORAGE_PREFIX + token)}, "
        f"new URLSearchParams(window.location.search).get({json.dumps(key)}) ?? ''"
        "); } catch (e) {}"
    )
    run_javascript(client, script)
    while keep_waiting():
        try:
            value = client.local_storage.get_item(token, timeout=ASK_AGAIN_S)
        except TimeoutError:
            continue  # the page is still busy; a disconnect raises RuntimeError at once
        except RuntimeError:  # the tab disconnected, or its browser refuses localStorage
            return None
        client.local_storage.remove_item(token)
        return value or None
    return None
