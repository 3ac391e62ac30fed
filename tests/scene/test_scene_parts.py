"""The scene's parts without a browser: plan views, pacing, IK, the robot drawing, the port."""

from __future__ import annotations

import importlib
import pkgutil
import socket
import typing
from pathlib import Path

import numpy as np
import pytest
import viser
from helpers import assert_arrays_close

from app.scene import ScenePortInUseError, controllers, panel, start_scene
from app.scene.containers import container_slider_bounds_cm
from app.scene.drawing import body_colours, collision_badge
from app.scene.ik import solve_start
from app.scene.plan_view import PlanView, step_times_s
from app.scene.robot import RobotDrawing, load_baxter_urdf, resolve_package_uri
from app.scene.state import ClientState
from app.scene.style import COLLISION_RGB, METHOD_RGB, PASSIVE_RGB, PRIMARY_RGB
from app.scene.upload import PendingUpload, kind_of
from app.scene.verdict import VERDICT_ROWS, VerdictRow, verdict_markdown
from app.service import PlanningService, PlanRecord
from planner.errors import DemonstrationFormatError
from planner.presets import get_preset, load_presets
from planner.robot import START_CONFIGURATION, BaxterLeftArm
from planner.se3 import invert, log6
from planner.timing import SAMPLE_PERIOD_S, time_parametrize
from planner.transfer import TaskInstance

from .conftest import scene_settings


@pytest.fixture(scope="module")
def arm() -> BaxterLeftArm:
    return BaxterLeftArm()


@pytest.fixture(scope="module")
def both_records(service: PlanningService) -> dict[str, PlanRecord]:
    instance = TaskInstance.on_table(
        get_preset("tomato_soup_can").container, get_preset("bowl").container, 0.86, 0.28, 0.2
    )
    return dict(service.compare(1, instance))


def test_plan_view_is_the_same_fresh_or_read_back(
    both_records: dict[str, PlanRecord], service: PlanningService, arm: BaxterLeftArm
) -> None:
    for record in both_records.values():
        fresh = PlanView.from_record(record, arm)
        stored = PlanView.from_record(service.get_plan(fresh.plan_id), arm)
        for name in ("q", "T_world_gripper", "tilt_deg", "guiding_T_world_gripper"):
            assert_arrays_close(getattr(stored, name), getattr(fresh, name), atol=1e-12)
        assert stored.colliding_steps == fresh.colliding_steps
        assert stored.primary == fresh.primary and stored.passive == fresh.passive


def test_plan_view_matches_the_planner(
    both_records: dict[str, PlanRecord], arm: BaxterLeftArm
) -> None:
    for record in both_records.values():
        plan = record.plan
        assert plan is not None
        view = PlanView.from_record(record, arm)
        assert_arrays_close(view.T_world_gripper, plan.T_world_gripper, atol=1e-9)
        assert_arrays_close(view.guiding_T_world_gripper, plan.guiding_T_world_gripper, atol=1e-9)
        assert_arrays_close(
            view.T_world_primary(view.steps - 1), plan.T_world_primary[-1], atol=1e-9
        )
        assert view.tilt_deg.shape == (view.steps,)


def test_verdict_has_one_column_per_plan(
    both_records: dict[str, PlanRecord], arm: BaxterLeftArm
) -> None:
    views = [PlanView.from_record(r, arm) for r in both_records.values()]
    table = verdict_markdown(views)
    header = table.splitlines()[0]
    assert "C-frame" in header and "Baseline" in header
    for label in ("Collision-free", "Pours in", "Max tilt outside rim", "Planning time"):
        (row,) = [line for line in table.splitlines() if line.startswith(f"| {label} |")]
        assert row.count("|") == len(views) + 2
    for view in views:
        assert f"{view.report.max_tilt_outside_deg:.1f}°" in table
    assert "press **Plan**" in verdict_markdown([])


def test_replay_lasts_as_long_as_the_exported_csv() -> None:
    rng = np.random.default_rng(6)
    q = START_CONFIGURATION + np.cumsum(rng.normal(0.0, 0.01, (200, 7)), axis=0)
    t = step_times_s(q)
    assert np.all(np.diff(t) > 0)
    timing = time_parametrize(q)
    # The first row is left one sample after the CSV's first (held) row; the last row is
    # reached at most one sample before the CSV's last motion sample, then held one sample.
    assert t[0] == pytest.approx(SAMPLE_PERIOD_S, abs=1e-9)
    assert t[-1] + SAMPLE_PERIOD_S <= timing.time_s[-1] + 1e-9
    assert timing.time_s[-1] < t[-1] + 2 * SAMPLE_PERIOD_S + 1e-9


def test_replay_clock_picks_the_row_reached(
    both_records: dict[str, PlanRecord], arm: BaxterLeftArm
) -> None:
    view = PlanView.from_record(both_records["cframe"], arm)
    rows = np.arange(view.steps)
    assert [view.step_at(t) for t in view.time_s] == list(rows)
    halfway = (view.time_s[:-1] + view.time_s[1:]) / 2
    assert [view.step_at(t) for t in halfway] == list(rows[:-1])
    assert view.step_at(-1.0) == 0 and view.step_at(view.time_s[-1] + 10.0) == view.steps - 1


def test_slider_bounds_hold_every_preset() -> None:
    presets = load_presets()
    for role in ("primary", "passive"):
        bounds = container_slider_bounds_cm(presets, role)
        for preset in presets.values():
            if preset.role not in (role, "either"):
                continue
            c = preset.container
            for key, value in (("a", c.a * 100), ("b", c.b * 100), ("h", c.h * 100), ("n", c.n)):
                lo, hi = bounds[key]
                assert lo <= value <= hi, (role, preset.name, key)
        assert bounds["a"][0] >= 1.0  # the 3 mm wall needs a, b ≥ 0.6 cm


def test_start_ik_reaches_a_nearby_pose_within_limits(arm: BaxterLeftArm) -> None:
    T_goal = arm.fk(START_CONFIGURATION)
    T_goal[:3, 3] += (0.04, -0.06, 0.05)
    solution = solve_start(arm, START_CONFIGURATION, T_goal)
    assert solution.reached
    assert arm.within_limits(solution.q)
    error = log6(invert(arm.fk(solution.q)) @ T_goal)
    assert np.linalg.norm(error[:3]) < 1e-3 and np.linalg.norm(error[3:]) < 1e-2


def test_start_ik_reports_an_unreachable_pose(arm: BaxterLeftArm) -> None:
    T_goal = arm.fk(START_CONFIGURATION)
    T_goal[:3, 3] += (1.5, 0.0, 0.0)  # beyond the arm's reach
    solution = solve_start(arm, START_CONFIGURATION, T_goal)
    assert not solution.reached
    assert solution.position_error_m > 0.1
    assert arm.within_limits(solution.q)


def test_robot_drawing_agrees_with_pinocchio(arm: BaxterLeftArm) -> None:
    """yourdfpy (the drawing) and pinocchio (the planner) read the same URDF: the left tool
    frame they compute for a joint vector must coincide."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        drawing = RobotDrawing(server, q_right=np.zeros(7))
        rng = np.random.default_rng(7)
        urdf = load_baxter_urdf()
        for _ in range(3):
            q = rng.uniform(arm.lower, arm.upper)
            drawing.show(q)
            assert_arrays_close(urdf.get_transform("left_gripper", "base"), arm.fk(q), atol=1e-9)
            assert_arrays_close(drawing.q_left, q)
    finally:
        server.stop()


def test_mesh_uris_resolve_to_files() -> None:
    urdf = load_baxter_urdf()
    files = {
        resolve_package_uri(g.geometry.mesh.filename)
        for link in urdf.robot.links
        for g in link.visuals
        if g.geometry.mesh is not None
    }
    assert files and all(Path(f).is_file() for f in files)


def test_client_state_instance_is_on_the_table() -> None:
    bowl = get_preset("bowl").container
    can = get_preset("tomato_soup_can").container
    state = ClientState(
        client_id=0,
        demonstration_id=1,
        method="both",
        primary=can,
        passive=bowl,
        passive_xy_yaw=(0.9, 0.3, 0.25),
        q_start=START_CONFIGURATION,
        q_shown=START_CONFIGURATION,
    )
    assert state.methods == ("cframe", "baseline") and state.driving_plan is None
    instance = state.instance()
    assert_arrays_close(instance.T_world_passive, state.T_world_passive)
    assert instance.T_world_passive[2, 3] == pytest.approx(-0.0645)


def test_a_taken_port_is_an_error_not_a_silent_move(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        settings = scene_settings(tmp_path, viser_port=port)
        svc = PlanningService(settings, builtin_dir=None)
        try:
            with pytest.raises(ScenePortInUseError, match=f"127.0.0.1:{port}"):
                start_scene(svc, settings)
        finally:
            svc.close()


def test_scene_handle_url_and_stop(tmp_path: Path) -> None:
    settings = scene_settings(tmp_path, host="0.0.0.0")
    svc = PlanningService(settings, builtin_dir=None)
    handle = start_scene(svc, settings)
    try:
        assert handle.url == f"http://127.0.0.1:{handle.port}"
        assert handle.port > 0 and dict(handle.clients) == {}
    finally:
        handle.stop()
        handle.stop()  # idempotent
        svc.close()


def test_robot_drawing_sends_the_urdf_poses_of_its_frames(arm: BaxterLeftArm) -> None:
    """Only changed frames are sent, but every frame ends where yourdfpy puts it."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        drawing = RobotDrawing(server, q_right=np.zeros(7))
        urdf = load_baxter_urdf()
        rng = np.random.default_rng(3)
        for _ in range(2):
            q = rng.uniform(arm.lower, arm.upper)
            drawing.show(q)
            drawing.show(q)  # the same pose again: nothing to send, nothing changes
            for joint, frame in drawing._joints:
                T = urdf.get_transform(joint.child, joint.parent)
                assert_arrays_close(np.asarray(frame.position), T[:3, 3], atol=1e-9)
    finally:
        server.stop()


@pytest.mark.parametrize(
    ("name", "text", "kind"),
    [
        ("joint_angles.csv", "anything", "joint_angles.csv"),
        ("rec.csv", "time,left_s0,left_s1\n0,0,0\n", "joint_angles.csv"),
        ("pose.csv", "1,0,0,0.8\n0,1,0,0.3\n0,0,1,-0.06\n0,0,0,1\n", "object_poses.csv"),
        ("lab.txt", '{"source": {}, "destination": {}}', "geometry.txt"),
        ("mine.json", '{"primary": {"a": 0.04}}', "task.json"),
    ],
)
def test_uploaded_files_are_told_apart(name: str, text: str, kind: str) -> None:
    assert kind_of(name, text) == kind


def test_an_unknown_uploaded_file_is_refused_by_name() -> None:
    with pytest.raises(DemonstrationFormatError, match=r"notes\.txt"):
        kind_of("notes.txt", "hello")
    pending = PendingUpload().add("geometry.txt", b'{"source": {}, "destination": {}}')
    pending = pending.add("task.json", b"{}")  # one description of the objects: the last
    assert set(pending.files) == {"task.json"} and not pending.complete


def test_checks_of_a_plan_that_stops_short_read_as_not_checked(
    service: PlanningService, arm: BaxterLeftArm
) -> None:
    task = service.get_demonstration(1).demonstration.task
    record = service.plan(
        1, TaskInstance.on_table(task.primary, task.passive, 1.043, 0.681, 0.0), "baseline"
    )
    assert not record.report.reached_goal
    view = PlanView.from_record(record, arm)
    table = verdict_markdown([view])
    for label in ("Collision-free", "Table clear", "Pours in", "Max tilt outside rim"):
        (row,) = [line for line in table.splitlines() if line.startswith(f"| {label} |")]
        assert row == f"| {label} | — |"
    (why,) = [line for line in table.splitlines() if line.startswith("| Why not |")]
    assert "the arm cannot reach" in why and "iteration" not in why


def test_bodies_turn_red_for_what_collides() -> None:
    own = body_colours(())
    assert own["primary"] == PRIMARY_RGB and own["passive"] == PASSIVE_RGB
    assert own["second_primary"] == METHOD_RGB["baseline"] and own["table"] != COLLISION_RGB
    table = body_colours(("table",))
    assert table["primary"] == table["table"] == COLLISION_RGB
    assert table["passive"] == PASSIVE_RGB
    second = body_colours(("second_passive",))
    assert second["passive"] == second["second_primary"] == COLLISION_RGB
    assert second["primary"] == PRIMARY_RGB
    assert collision_badge(()) == ""
    assert "Baseline's container in the table" in collision_badge(("second_table",))


def test_verdict_rows_are_data(both_records: dict[str, PlanRecord], arm: BaxterLeftArm) -> None:
    views = [PlanView.from_record(r, arm) for r in both_records.values()]
    rows = (VerdictRow("Steps", lambda v: str(v.steps), checked=True),)
    lines = verdict_markdown(views, rows).splitlines()
    assert len(lines) == 3
    assert lines[2] == "| Steps | " + " | ".join(str(v.steps) for v in views) + " |"
    labels = [line.split("|")[1].strip() for line in verdict_markdown(views).splitlines()[2:]]
    assert labels == [row.label for row in VERDICT_ROWS if row.shown(views)]


def test_every_panel_folder_has_one_controller() -> None:
    folders = {
        cls
        for name, cls in vars(panel).items()
        if name.endswith("Folder") and isinstance(cls, type)
    }
    bound = {}
    for info in pkgutil.iter_modules(controllers.__path__):
        module = importlib.import_module(f"{controllers.__name__}.{info.name}")
        if hasattr(module, "bind"):
            bound[info.name] = typing.get_type_hints(module.bind)["folder"]
    assert sorted(c.__name__ for c in bound.values()) == sorted(c.__name__ for c in folders)
    # ... and the panel builds every folder.
    assert {c.__name__ for c in folders} <= set(panel.Panel.__init__.__code__.co_names)


def test_slimmed_meshes_keep_their_shape_and_colour() -> None:
    """Quadric collapse: a dense unindexed sphere keeps about the share of triangles asked
    for, stays on its surface, keeps smooth outward normals and its one colour."""
    import trimesh

    from app.scene.robot import MESH_MIN_FACES, slim_mesh

    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.05)  # 20480 faces
    unindexed = trimesh.Trimesh(
        sphere.vertices[sphere.faces].reshape(-1, 3),
        np.arange(3 * len(sphere.faces)).reshape(-1, 3),
        process=False,
    )
    unindexed.visual = trimesh.visual.ColorVisuals(
        unindexed, face_colors=np.tile([200, 30, 30, 255], (len(unindexed.faces), 1))
    )
    slim = slim_mesh(unindexed, keep=0.1)
    assert 0.05 * len(unindexed.faces) < len(slim.faces) <= 0.11 * len(unindexed.faces)
    radii = np.linalg.norm(slim.vertices, axis=1)
    assert np.all(np.abs(radii - 0.05) < 0.002)
    # Smooth (no edge of a sphere is a crease): the faces share their vertices, whose
    # normals point outward.
    assert len(slim.vertices) < len(slim.faces)
    outward = np.sum(slim.vertex_normals * slim.vertices / radii[:, None], axis=1)
    assert np.all(outward > 0.95), outward.min()
    assert np.all(slim.visual.vertex_colors == [200, 30, 30, 255])
    # A box keeps its sharp edges: every vertex normal is one of its faces' normals.
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1)).subdivide().subdivide().subdivide()
    slim_box = slim_mesh(box, keep=0.2)
    axes = np.abs(slim_box.vertex_normals).max(axis=1)
    assert np.all(axes > 0.999), axes.min()
    # A part with fewer triangles than the floor is kept as it was, not dropped.
    tiny = trimesh.creation.box(extents=(0.001, 0.001, 0.001))
    assert len(tiny.faces) < MESH_MIN_FACES
    assert slim_mesh(tiny, keep=0.1) is tiny


def test_slimmed_meshes_are_read_back_from_the_disk_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A second start reads the slimmed meshes from the cache (no collapse run again), the
    same to the bit; other slimming settings are slimmed anew."""
    import trimesh

    from app.scene import robot

    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", str(tmp_path))
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    first = robot._slimmed({"part": sphere})["part"]
    assert len(first.faces) < len(sphere.faces)
    assert len(list(tmp_path.glob("*.pickle"))) == 1

    def no_collapse(*args: object, **kwargs: object) -> typing.NoReturn:
        raise AssertionError("slimmed again although the cache holds it")

    monkeypatch.setattr(trimesh.Trimesh, "simplify_quadric_decimation", no_collapse)
    again = robot._slimmed({"part": sphere})["part"]
    assert np.array_equal(again.vertices, first.vertices)
    assert np.array_equal(again.faces, first.faces)
    assert np.array_equal(again.vertex_normals, first.vertex_normals)
    monkeypatch.setattr(robot, "MESH_KEEP", 0.5)
    with pytest.raises(AssertionError, match="slimmed again"):
        robot._slimmed({"part": sphere})
    monkeypatch.undo()
    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(robot, "MESH_KEEP", 0.5)
    # ... and slimmed with those settings, not the defaults the cached entry had.
    half = robot._slimmed({"part": sphere})["part"]
    assert len(half.faces) > 1.5 * len(first.faces)


def test_the_floor_grid_is_a_line_every_cell_with_darker_sections() -> None:
    from app.scene.table import FLOOR_Z_M, floor_grid_segments

    points, colours = floor_grid_segments(half_width_m=1.0, cell_m=0.5)
    assert points.shape == colours.shape == (10, 2, 3)  # 5 lines each way
    assert np.all(points[..., 2] == FLOOR_Z_M)
    assert np.allclose(np.unique(points[..., :2]), [-1.0, -0.5, 0.0, 0.5, 1.0])
    darker = colours[:, 0, 0] < colours.max()
    # Lines at whole metres (two cells) are the sections.
    offsets = np.where(points[:, 0, 1] == points[:, 1, 1], points[:, 0, 1], points[:, 0, 0])
    assert np.array_equal(darker, np.isclose(offsets % 1.0, 0.0))


def test_a_cancelled_map_is_watched_until_its_job_ends() -> None:
    """Cancel, then the job ends a moment later: the map's last update must come after the
    end (only that one can say "cancelled"), not stop at the cancel."""
    import threading
    import time

    from app.scene.feasibility_map import REDRAW_HZ, MapDrawing

    class Job:  # cancelled already; its running chunk still finishing
        cancelled = True

        def __init__(self) -> None:
            self.ended = threading.Event()

        @property
        def done(self) -> bool:
            return self.ended.is_set()

        def wait_done(self, timeout_s: float) -> bool:
            return self.ended.wait(timeout_s)

    job = Job()
    seen: list[bool] = []
    drawing = MapDrawing(typing.cast(typing.Any, None), lambda x, y: None)
    drawing.watch(typing.cast(typing.Any, job), lambda j: seen.append(j.done), threading.Event())
    time.sleep(2.0 / REDRAW_HZ)
    job.ended.set()
    for watcher in [t for t in threading.enumerate() if t.name == "scene-map"]:
        watcher.join(10.0)
    assert seen and seen[-1] is True, seen
