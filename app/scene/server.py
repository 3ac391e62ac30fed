"""The scene's server: a viser server in the API's process, planning through the same service.

``start_scene(service, settings)`` starts it on ``settings.viser_port`` (called from the app
lifespan) and returns a :class:`SceneHandle`. What every tab shares — the table, the floor,
the lights, the camera's first view — lives on the server's scene; everything a user can
change is per tab (:class:`~app.scene.session.SceneSession`). At most ``max_scene_tabs``
tabs have a session; one more is told in its page that the scene is full (and the handshake
refuses websockets past twice that, :func:`app.security.handshake_check`).

Conventions: world = Baxter's ``base`` frame, +Z up, metres and radians inside (container
sizes are shown in cm), quaternions (w, x, y, z), ``T_a_b`` = pose of b in a.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import logging
import threading
from collections.abc import Mapping

import viser

from app.errors import ScenePortInUseError
from app.net import port_is_free
from app.scene.robot import load_baxter_urdf
from app.scene.session import SceneSession
from app.scene.software_gl import PAGE_SCRIPT
from app.scene.state import ClientState
from app.scene.table import add_shared_geometry
from app.scene.viser_private import serve_hooks
from app.security import handshake_check
from app.service import PlanningService
from app.settings import Settings

__all__ = ["SceneHandle", "ScenePortInUseError", "start_scene"]

log = logging.getLogger(__name__)

# How often the tabs' pickers look for new demonstrations [s] (an id list from SQLite): every
# picker lists one uploaded elsewhere (e.g. over REST) within this, plus the refresh itself,
# which the README promises under 2 s.
DEMO_POLL_S = 1.0
TRIM_DELAY_S = 1.0  # after the last of a batch of closed tabs, their heap is given back [s]
FULL_MESSAGE = (
    "**The 3D scene is full**: {tabs} tabs are open, the most this server takes "
    "(`MOTION_TRANSFER_MAX_SCENE_TABS`). Close one of them, then reload this page."
)


class SceneHandle:
    """The running scene.

    Attributes:
        server: The viser server.
        url: Where a browser opens the scene.
    """

    def __init__(
        self, server: viser.ViserServer, url: str, service: PlanningService, max_tabs: int = 16
    ) -> None:
        self.server = server
        self.url = url
        self._service = service
        self._max_tabs = max_tabs
        self._lock = threading.Lock()
        self._sessions: dict[int, SceneSession] = {}
        self._building = 0  # sessions being built (they count towards max_tabs)
        self._stopped = threading.Event()
        self._trim_timer: threading.Timer | None = None
        self._demo_ids = self._stored_demo_ids()
        # Uploads through the API (or another tab) appear in every open tab's picker.
        self._watcher = threading.Thread(
            target=self._watch_demonstrations, name="scene-demo-watch", daemon=True
        )
        self._watcher.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def clients(self) -> Mapping[int, ClientState]:
        """A snapshot of every connected tab's state, by viser client id."""
        with self._lock:
            return {cid: session.state for cid, session in self._sessions.items()}

    def session(self, client_id: int) -> SceneSession:
        """The live session of a tab (raises ``KeyError`` once it is gone)."""
        with self._lock:
            return self._sessions[client_id]

    def stop(self) -> None:
        """Close every tab's session and stop the server (idempotent)."""
        with self._lock:
            if self._stopped.is_set():
                return
            self._stopped.set()
            sessions = list(self._sessions.values())
            self._sessions.clear()
            if self._trim_timer is not None:
                self._trim_timer.cancel()
        for session in sessions:
            session.close()
        self.server.stop()

    def _connect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            full = len(self._sessions) + self._building >= self._max_tabs
            self._building += 0 if full else 1
        if full:
            log.warning("3D scene: full (%d tabs), told a new tab so", self._max_tabs)
            # The tab may be gone already: nothing to tell then.
            with contextlib.suppress(Exception), client.gui.add_modal("Scene full"):
                client.gui.add_markdown(FULL_MESSAGE.format(tabs=self._max_tabs))
            return
        try:
            self._build(client)
        finally:
            with self._lock:
                self._building -= 1

    def _build(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        try:
            session = SceneSession(
                client,
                self._service,
                connected=lambda: cid in self.server.get_clients(),
                demonstrations_changed=self.refresh_demonstrations,
            )
        except Exception:
            if cid not in self.server.get_clients():
                return  # the tab closed while its scene was being built
            log.exception("building the scene for client %s failed", cid)
            return
        with self._lock:
            if not self._stopped.is_set():
                self._sessions[cid] = session
        # viser forgets a client before it calls the disconnect callbacks: a tab that went
        # while its session was built is either found here or by _disconnect, never by
        # neither (nor kept for ever).
        if cid not in self.server.get_clients() or self._stopped.is_set():
            self._drop(cid, session)

    def refresh_demonstrations(self) -> None:
        """List the stored demonstrations in every tab's picker."""
        self._demo_ids = self._stored_demo_ids()
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            try:
                session.refresh_demonstrations()
            except Exception:  # a tab closing meanwhile
                log.debug("refreshing the picker of client %s failed", session.client.client_id)

    def _stored_demo_ids(self) -> tuple[int, ...]:
        return tuple(r.id for r in self._service.storage.list_demonstrations())

    def _watch_demonstrations(self) -> None:
        while not self._stopped.wait(DEMO_POLL_S):
            try:
                ids = self._stored_demo_ids()
            except Exception:  # the storage is closing with the server
                continue
            if ids != self._demo_ids:
                self.refresh_demonstrations()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self._sessions.pop(client.client_id, None)
        if session is not None:
            self._close(session)

    def _drop(self, cid: int, session: SceneSession) -> None:
        """Close ``session`` unless _disconnect (or stop) took it already."""
        with self._lock:
            mine = self._sessions.get(cid) is session
            if mine:
                del self._sessions[cid]
        if mine or self._stopped.is_set():
            self._close(session)

    def _close(self, session: SceneSession) -> None:
        session.close()
        # Once per batch of closes (tabs often close together): trimming takes the heap's
        # lock and walks it, a few ms a time.
        with self._lock:
            if self._trim_timer is not None:
                self._trim_timer.cancel()
            self._trim_timer = threading.Timer(TRIM_DELAY_S, _return_freed_memory)
            self._trim_timer.daemon = True
            self._trim_timer.start()


def _return_freed_memory() -> None:
    """Hand the heap a closed tab freed back to the system (glibc's ``malloc_trim``).

    glibc keeps freed memory in its per-thread arenas, and viser builds each tab from its
    thread pool: without this, the RSS of the first cycle of tabs stayed after they closed
    (``make load``'s scene soak: 848 MiB with 16 tabs open and 10 s after they closed)."""
    with contextlib.suppress(OSError, AttributeError):  # not glibc: nothing to do
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def _browser_host(host: str) -> str:
    if host in ("", "0.0.0.0", "::"):
        return "127.0.0.1"
    return f"[{host}]" if ":" in host else host


def start_scene(service: PlanningService, settings: Settings) -> SceneHandle:
    """Start the scene on ``settings.host``:``settings.viser_port`` (0 picks a free port).

    Raises:
        ScenePortInUseError: The port is taken (viser itself would quietly use the next one).
    """
    host, port = settings.host, settings.viser_port
    if port != 0 and not port_is_free(host, port):
        raise ScenePortInUseError(
            errno.EADDRINUSE,
            f"the 3D scene cannot listen on {host}:{port}: the port is in use "
            "(choose another with --viser-port)",
        )
    # The Baxter meshes take ~5 s CPU to load and slim: start now so the first tab does not wait.
    threading.Thread(target=load_baxter_urdf, name="scene-urdf-load", daemon=True).start()
    # Host and Origin checks of app.security; the page's software-WebGL settings.
    with serve_hooks(check=handshake_check(settings), head_script=PAGE_SCRIPT):
        server = viser.ViserServer(host=host, port=port, label="motion-transfer", verbose=False)
    if port != 0 and server.get_port() != port:  # lost a race for the port
        server.stop()
        raise ScenePortInUseError(errno.EADDRINUSE, f"the 3D scene cannot listen on {host}:{port}")
    url = f"http://{_browser_host(host)}:{server.get_port()}"
    handle = SceneHandle(server, url, service, settings.max_scene_tabs)
    server.on_client_connect(handle._connect)
    server.on_client_disconnect(handle._disconnect)
    server.gui.configure_theme(
        control_width="medium", show_share_button=False, brand_color=(37, 99, 235)
    )
    server.gui.set_panel_label("motion-transfer")
    add_shared_geometry(server)  # broadcast state: tabs that connect later get it too
    log.info("3D scene listening at %s", url)
    return handle
