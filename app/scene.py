"""The 3D scene: a viser server in the API's process, planning through the same service.

``start_scene(service, settings)`` starts it on ``settings.viser_port`` (called from the app
lifespan) and returns a :class:`SceneHandle`. What every tab shares — the table, the floor,
the lights, the camera's first view — lives on the server's scene; everything a user can
change is per tab (:class:`~app.scene_client.SceneSession`).

Conventions: world = Baxter's ``base`` frame, +Z up, metres and radians inside (container
sizes are shown in cm), quaternions (w, x, y, z), ``T_a_b`` = pose of b in a.
"""

from __future__ import annotations

import errno
import logging
import threading
from collections.abc import Mapping

import numpy as np
import viser

from app.errors import ScenePortInUseError
from app.net import port_is_free
from app.scene_client import ClientState, SceneSession
from app.scene_robot import load_baxter_urdf
from app.security import guard_viser_handshake
from app.service import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, PlanningService
from app.settings import Settings
from planner.robot import TABLE_Z_M

__all__ = ["FLOOR_Z_M", "SceneHandle", "ScenePortInUseError", "start_scene"]

log = logging.getLogger(__name__)

FLOOR_Z_M = -0.924  # bottom of Baxter's pedestal in base [m]
TABLE_X_M = (0.45, 1.30)
TABLE_Y_M = (-0.50, 1.05)
TABLE_THICKNESS_M = 0.04
TABLE_RGB = (214, 190, 160)
LEG_RGB = (120, 104, 88)
WORKSPACE_RGB = (150, 120, 90)


class SceneHandle:
    """The running scene.

    Attributes:
        server: The viser server.
        url: Where a browser opens the scene.
    """

    def __init__(self, server: viser.ViserServer, url: str, service: PlanningService) -> None:
        self.server = server
        self.url = url
        self._service = service
        self._lock = threading.Lock()
        self._sessions: dict[int, SceneSession] = {}
        self._gone: set[int] = set()  # disconnected before their session was built
        self._stopped = False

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
            if self._stopped:
                return
            self._stopped = True
            sessions = list(self._sessions.values())
            self._sessions.clear()
        for session in sessions:
            session.close()
        self.server.stop()

    def _connect(self, client: viser.ClientHandle) -> None:
        try:
            cid = client.client_id
            session = SceneSession(
                client, self._service, connected=lambda: cid in self.server.get_clients()
            )
        except Exception:
            if client.client_id not in self.server.get_clients():
                return  # the tab closed while its scene was being built
            log.exception("building the scene for client %s failed", client.client_id)
            return
        with self._lock:
            gone = self._stopped or client.client_id in self._gone
            self._gone.discard(client.client_id)
            if not gone:
                self._sessions[client.client_id] = session
        if gone:
            session.close()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self._sessions.pop(client.client_id, None)
            if session is None:
                self._gone.add(client.client_id)
        if session is not None:
            session.close()


def _browser_host(host: str) -> str:
    if host in ("", "0.0.0.0", "::"):
        return "127.0.0.1"
    return f"[{host}]" if ":" in host else host


def _add_shared_geometry(server: viser.ViserServer) -> None:
    """Table, floor, workspace outline, lights and first camera view, the same for every tab."""
    sc = server.scene
    sc.set_up_direction("+z")
    # No environment map: image-based lighting costs ~50× the frame time under software
    # WebGL (the test browser), and a hemisphere + two directional lights read as well.
    sc.configure_environment_map(None)
    sc.configure_default_lights(enabled=False)
    sc.add_light_hemisphere("/lights/sky", sky_color=(255, 255, 255), ground_color=(90, 80, 70))
    # A directional light shines from its node's position towards the world origin.
    sc.add_light_directional("/lights/key", intensity=2.2, position=(2.0, -2.0, 3.0))
    sc.add_light_directional("/lights/fill", intensity=0.8, position=(-1.0, 2.0, 2.0))
    sc.add_grid(
        "/floor",
        width=6.0,
        height=6.0,
        position=(0.0, 0.0, FLOOR_Z_M),
        cell_color=(210, 210, 210),
        section_color=(180, 180, 180),
    )
    (x0, x1), (y0, y1) = TABLE_X_M, TABLE_Y_M
    centre = ((x0 + x1) / 2, (y0 + y1) / 2, TABLE_Z_M - TABLE_THICKNESS_M / 2)
    sc.add_box(
        "/table/top",
        color=TABLE_RGB,
        dimensions=(x1 - x0, y1 - y0, TABLE_THICKNESS_M),
        position=centre,
    )
    leg_h = TABLE_Z_M - TABLE_THICKNESS_M - FLOOR_Z_M
    for i, (lx, ly) in enumerate(
        [
            (x0 + 0.05, y0 + 0.05),
            (x0 + 0.05, y1 - 0.05),
            (x1 - 0.05, y0 + 0.05),
            (x1 - 0.05, y1 - 0.05),
        ]
    ):
        sc.add_box(
            f"/table/leg{i}",
            color=LEG_RGB,
            dimensions=(0.05, 0.05, leg_h),
            position=(lx, ly, FLOOR_Z_M + leg_h / 2),
        )
    # Where the passive may stand (the service rejects anything outside).
    (wx0, wx1), (wy0, wy1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    z = TABLE_Z_M + 0.001
    corners = np.array([[wx0, wy0, z], [wx1, wy0, z], [wx1, wy1, z], [wx0, wy1, z]])
    sc.add_line_segments(
        "/table/workspace",
        points=np.stack([corners, np.roll(corners, -1, axis=0)], axis=1),
        colors=WORKSPACE_RGB,
        thickness=2.0,
        thickness_units="screen",
    )
    # From the front right of the table: the arm, the held container and the passive in view.
    server.initial_camera.position = (2.05, -0.95, 0.75)
    server.initial_camera.look_at = (0.62, 0.3, -0.02)
    server.initial_camera.up = (0.0, 0.0, 1.0)
    server.initial_camera.fov = np.radians(55.0)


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
    # The Baxter meshes take ~1.5 s to load: start now so the first tab does not wait.
    threading.Thread(target=load_baxter_urdf, name="scene-urdf-load", daemon=True).start()
    with guard_viser_handshake(settings):  # Host and Origin checks of app.security
        server = viser.ViserServer(host=host, port=port, label="motion-transfer", verbose=False)
    if port != 0 and server.get_port() != port:  # lost a race for the port
        server.stop()
        raise ScenePortInUseError(errno.EADDRINUSE, f"the 3D scene cannot listen on {host}:{port}")
    url = f"http://{_browser_host(host)}:{server.get_port()}"
    handle = SceneHandle(server, url, service)
    server.on_client_connect(handle._connect)
    server.on_client_disconnect(handle._disconnect)
    server.gui.configure_theme(
        control_width="large", show_share_button=False, brand_color=(37, 99, 235)
    )
    server.gui.set_panel_label("motion-transfer")
    _add_shared_geometry(server)  # broadcast state: tabs that connect later get it too
    log.info("3D scene listening at %s", url)
    return handle
