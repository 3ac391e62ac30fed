"""The 3D scene in the browser (viser), one module per concern.

- :mod:`~app.scene.server` — the viser server and its tabs (:func:`start_scene`)
- :mod:`~app.scene.table` — what every tab shares: table, floor, workspace, lights
- :mod:`~app.scene.session` — one tab: its state, its controls' callbacks, its drawing
- :mod:`~app.scene.state` — the tab's immutable snapshot (:class:`ClientState`)
- :mod:`~app.scene.panel` — the control panel's widgets
- :mod:`~app.scene.containers` — the containers' controls and meshes
- :mod:`~app.scene.robot` — the Baxter drawing; :mod:`~app.scene.ik` — the start gizmo's IK
- :mod:`~app.scene.plan_view` — a stored plan as the scene draws it;
  :mod:`~app.scene.verdict` — its verdict table; :mod:`~app.scene.plot` — the tilt plot
- :mod:`~app.scene.replay` — the replay clock
- :mod:`~app.scene.page_query` — the tab's ``?plan=`` query
- :mod:`~app.scene.style` — the colours; :mod:`~app.scene.handles` — viser handle helpers

Conventions: world = Baxter's ``base`` frame, +Z up, metres and radians inside (container
sizes are shown in cm), quaternions (w, x, y, z), ``T_a_b`` = pose of b in a.
"""

from __future__ import annotations

from app.scene.server import SceneHandle, ScenePortInUseError, start_scene
from app.scene.state import ClientState
from app.scene.table import FLOOR_Z_M

__all__ = ["FLOOR_Z_M", "ClientState", "SceneHandle", "ScenePortInUseError", "start_scene"]
