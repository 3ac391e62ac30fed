"""The 3D scene in the browser (viser), one module per concern.

- :mod:`~app.scene.server` — the viser server and its tabs (:func:`start_scene`)
- :mod:`~app.scene.table` — what every tab shares: table, floor, workspace, lights
- :mod:`~app.scene.session` — one tab: what ties its controllers and its drawing together
- :mod:`~app.scene.tab` — what a controller may use of its tab (a protocol)
- :mod:`~app.scene.panel` — the control panel's widgets, one class per folder
- :mod:`~app.scene.controllers` — one controller per panel folder (``bind(folder, tab)``)
- :mod:`~app.scene.state` — the tab's immutable snapshot (:class:`ClientState`)
- :mod:`~app.scene.drawing` — the tab's 3D nodes; :mod:`~app.scene.held` — the held object;
  :mod:`~app.scene.paths` — tool paths and guiding poses; :mod:`~app.scene.preview` — the
  C-frames and guiding poses shown before a plan
- :mod:`~app.scene.containers` — the containers' controls and meshes
- :mod:`~app.scene.robot` — the Baxter drawing; :mod:`~app.scene.ik` — the start gizmo's IK
- :mod:`~app.scene.planning` — plans in the pool, stored on **Save**
- :mod:`~app.scene.plan_view` — a stored plan as the scene draws it;
  :mod:`~app.scene.verdict` — its verdict table; :mod:`~app.scene.plot` — the tilt plot
- :mod:`~app.scene.replay` — the replay clock
- :mod:`~app.scene.feasibility_map` — the map's cells; :mod:`~app.scene.coverage` — the
  library's coverage map; :mod:`~app.scene.upload` — uploads
- :mod:`~app.scene.page_query` — the tab's ``?plan=`` query
- :mod:`~app.scene.viser_private` — the one use of viser's private API (version-pinned)
- :mod:`~app.scene.software_gl` — the page's script for software-rendered WebGL (no
  multisampling there)
- :mod:`~app.scene.camera` — camera presets; :mod:`~app.scene.style` — the colours;
  :mod:`~app.scene.handles` — viser handle helpers

Conventions: world = Baxter's ``base`` frame, +Z up, metres and radians inside (container
sizes are shown in cm), quaternions (w, x, y, z), ``T_a_b`` = pose of b in a.
"""

from __future__ import annotations

from app.scene.server import SceneHandle, ScenePortInUseError, start_scene
from app.scene.state import ClientState
from app.scene.table import FLOOR_Z_M

__all__ = ["FLOOR_Z_M", "ClientState", "SceneHandle", "ScenePortInUseError", "start_scene"]
