"""The lines and poses of one tab: each shown plan's tool path, and the guiding poses.

Tool paths are line segments in the method's colour, red on the segments that end at a row
where the held primary collides. Guiding poses are batched axes with a dot at each origin:
``/guiding/<method>`` for the transferred ones, ``/guiding/demo`` for the recorded ones. A
scoop's plan has a second line, its tool tip's path (``/path/<method>_tip``, the scooping
C-frame's origin, paler and thinner): where the tip goes into the contents and out.

A node drawn again is moved in place (its points set), not removed and added: the page then
keeps its material, where a new node makes it compile the shader again once the old one is
gone (0.2–0.9 s of the page's main thread a plan in software WebGL; bench/scene_bench.py's
JS profile) and costs a removal and a creation message.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import viser

from app.scene.handles import wxyz
from app.scene.plan_view import PlanView
from app.scene.style import COLLISION_RGB, METHOD_RGB

__all__ = ["DEMO_GUIDING", "TIP_PATH", "PathDrawing", "tip_rgb"]

DEMO_GUIDING = "/guiding/demo"  # the recorded poses' node
TIP_PATH = "tip"  # the name of a scoop's tip path beside its tool path


def tip_rgb(method: str) -> tuple[int, int, int]:
    """The colour of a scoop's tip path: the method's, halfway to white."""
    r, g, b = METHOD_RGB[method]
    return ((r + 255) // 2, (g + 255) // 2, (b + 255) // 2)


class PathDrawing:
    """Tool paths and guiding poses of one tab.

    Args:
        scene: The tab's scene.
        guiding_visible: Whether the guiding poses of a node name are shown now.
    """

    def __init__(self, scene: viser.SceneApi, guiding_visible: Callable[[str], bool]) -> None:
        self._scene = scene
        self._guiding_visible = guiding_visible
        self._paths: dict[str, viser.LineSegmentsHandle] = {}
        self._guiding: dict[str, viser.BatchedAxesHandle] = {}
        self._origins: dict[str, viser.PointCloudHandle] = {}

    @property
    def names(self) -> tuple[str, ...]:
        """The scene nodes of the lines drawn now."""
        return tuple(node.name for node in self._paths.values())

    def draw_tool_paths(self, views: Mapping[str, PlanView], visible: bool) -> None:
        """One line per plan of ``views`` (empty: none), collisions in red; a scoop's tip
        path beside its tool path."""
        shown, self._paths = self._paths, {}
        for method, view in views.items():
            hits = (*view.colliding_steps, *view.table_steps)
            self._line(
                f"/path/{method}",
                view.T_world_gripper[:, :3, 3],
                METHOD_RGB[method],
                hits,
                4.0,
                visible,
                shown,
            )
            if view.task == "scoop":
                self._line(
                    f"/path/{method}_{TIP_PATH}",
                    view.cframe_path,
                    tip_rgb(method),
                    hits,
                    2.5,
                    visible,
                    shown,
                )
        for name, node in shown.items():
            if name not in self._paths:
                node.remove()

    def _line(
        self,
        name: str,
        p: np.ndarray,
        rgb: tuple[int, int, int],
        hit_steps: tuple[int, ...],
        thickness: float,
        visible: bool,
        shown: Mapping[str, viser.LineSegmentsHandle],
    ) -> None:
        """The polyline through ``p`` (M, 3) [m], red on the segments ending at ``hit_steps``
        (the node of ``shown`` of that name moved in place)."""
        if len(p) < 2:
            return
        colors = np.tile(np.array(rgb, dtype=np.uint8), (len(p) - 1, 2, 1))
        colors[[s - 1 for s in hit_steps if 1 <= s < len(p)]] = COLLISION_RGB
        points = np.stack([p[:-1], p[1:]], axis=1)
        old = shown.get(name)
        if old is not None:
            old.points = points.astype(np.float32)
            old.colors = colors
            old.visible = visible
            self._paths[name] = old
            return
        self._paths[name] = self._scene.add_line_segments(
            name,
            points=points,
            colors=colors,
            thickness=thickness,
            thickness_units="screen",
            visible=visible,
        )

    def draw_guiding(
        self, name: str, T: np.ndarray, rgb: tuple[int, int, int], length_m: float
    ) -> None:
        """Guiding poses ``T`` (K, 4, 4) at node ``name`` (K = 0: none)."""
        axes, origins = self._guiding.get(name), self._origins.get(name)
        same = (
            axes is not None
            and origins is not None
            and len(axes.batched_positions) == len(T)
            and axes.axes_length == length_m
            and tuple(origins.colors.reshape(-1)[:3]) == tuple(rgb)
        )
        if axes is not None and origins is not None and same:
            axes.batched_wxyzs = np.array([wxyz(t) for t in T], dtype=np.float32)
            axes.batched_positions = T[:, :3, 3].astype(np.float32)
            origins.points = T[:, :3, 3].astype(np.float32)  # viser casts to its precision
            axes.visible = self._guiding_visible(name)
            return
        if axes is not None:
            axes.remove()  # its origins and label with it
            del self._guiding[name]
            self._origins.pop(name, None)
        if len(T) == 0:
            return
        self._guiding[name] = self._scene.add_batched_axes(
            name,
            batched_wxyzs=np.array([wxyz(t) for t in T]),
            batched_positions=T[:, :3, 3],
            axes_length=length_m,
            axes_radius=length_m * 0.06,
            visible=self._guiding_visible(name),
        )
        self._origins[name] = self._scene.add_point_cloud(
            f"{name}/origins",
            points=T[:, :3, 3],
            colors=rgb,
            point_size=length_m * 0.3,
            point_shape="circle",
        )
        if name == DEMO_GUIDING:
            self._scene.add_label(
                f"{name}/label", "demonstration's poses", position=tuple(T[0, :3, 3] + [0, 0, 0.04])
            )

    def show(self, paths: bool) -> None:
        """Show or hide the tool paths; the guiding poses as ``guiding_visible`` says now."""
        for name, guiding in self._guiding.items():
            guiding.visible = self._guiding_visible(name)
        for path in self._paths.values():
            path.visible = paths
