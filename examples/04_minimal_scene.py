"""A minimal 3D scene: one plan in viser, replayed with a slider.

Plans one instance, then draws the table, both containers as cup meshes, the tool path and
the primary's C-frame; the slider moves the held container along the plan. The full scene
of ``motion-transfer serve`` (robot, controls, replay, comparison) is in ``app/scene/``.

    .venv/bin/python examples/04_minimal_scene.py --port 8081   # then open the printed URL
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np
import viser
import viser.transforms as vtf

from planner import (
    TaskInstance,
    get_preset,
    plan_transfer,
    prepare_demonstration,
    read_demonstration,
)
from planner.data import DEMONSTRATIONS_DIR
from planner.robot import TABLE_Z_M


def wxyz_position(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A pose (4, 4) as viser's (wxyz, position)."""
    return vtf.SO3.from_matrix(T[:3, :3]).wxyz, T[:3, 3]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=8081, help="viser port (0: any free one)")
    parser.add_argument("--seconds", type=float, default=None, help="stop after this long")
    args = parser.parse_args(argv)

    prepared = prepare_demonstration(read_demonstration(DEMONSTRATIONS_DIR / "demo1_soup_can_bowl"))
    primary, passive = get_preset("chips_can").container, get_preset("bowl").container
    plan = plan_transfer(prepared, TaskInstance.on_table(primary, passive, 0.9, 0.0, 0.0))
    T_world_primary = plan.T_world_gripper @ plan.T_gripper_primary

    server = viser.ViserServer(port=args.port, verbose=False)
    scene = server.scene
    scene.add_box(
        "/table",
        dimensions=(0.85, 1.55, 0.04),
        position=(0.875, 0.275, TABLE_Z_M - 0.02),
        color=(214, 190, 160),
    )
    wxyz, position = wxyz_position(np.asarray(plan.instance.T_world_passive))
    scene.add_mesh_trimesh("/passive", passive.cup_mesh(), wxyz=wxyz, position=position)
    scene.add_spline_catmull_rom(
        "/tool_path",
        plan.T_world_gripper[:, :3, 3],
        color=(37, 99, 235),
        thickness=2.0,
        thickness_units="screen",
    )
    held = scene.add_frame("/held", axes_length=0.05, axes_radius=0.002)
    scene.add_mesh_trimesh("/held/primary", primary.cup_mesh())
    cframe = scene.add_frame("/cframe", axes_length=0.04, axes_radius=0.002)
    step = server.gui.add_slider("step", min=0, max=len(plan.q) - 1, step=1, initial_value=0)
    server.gui.add_markdown(
        f"**{plan.method.value}**: pours in {plan.report.pours_in}, collision-free "
        f"{plan.report.collision_free}, max tilt outside {plan.report.max_tilt_outside_deg:.1f}°"
    )

    @step.on_update
    def _(_: viser.GuiEvent) -> None:
        i = int(step.value)
        held.wxyz, held.position = wxyz_position(T_world_primary[i])
        cframe.wxyz, cframe.position = wxyz_position(plan.T_world_primary_cframe[i])

    held.wxyz, held.position = wxyz_position(T_world_primary[0])
    cframe.wxyz, cframe.position = wxyz_position(plan.T_world_primary_cframe[0])
    print(f"scene: http://127.0.0.1:{server.get_port()}  (Ctrl-C stops)")
    try:
        deadline = None if args.seconds is None else time.monotonic() + args.seconds
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
