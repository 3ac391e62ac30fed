"""The scene's parts for scoops and libraries, without a browser: the tool drawn as the held
object, its tip path, the verdict rows of the kind, the tilt plot's caption, the upload that
declares its task, a library plan's label, and the coverage map's colours."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest
import viser
from helpers import assert_arrays_close

from app.options import PlanningOptions
from app.scene.controllers.coverage import SHIPPED_COVERAGE
from app.scene.controllers.task import kind_markdown, quality_markdown
from app.scene.coverage import CoverageDrawing, CoverageView, coverage_rgb, region_markdown
from app.scene.held import HeldObject, held_centre
from app.scene.paths import PathDrawing
from app.scene.plan_view import PlanView
from app.scene.planning import document_of, library_ids, library_job, plan_job, plan_unsaved, save
from app.scene.plot import plot_caption, tilt_plot
from app.scene.style import MAP_PENDING_RGB, MAP_RGB
from app.scene.upload import PendingUpload
from app.scene.verdict import (
    SCOOP_VERDICT_ROWS,
    VERDICT_ROWS,
    library_words,
    rows_for,
    verdict_markdown,
)
from app.service import PlanningService
from planner.data import DEMONSTRATIONS_DIR
from planner.errors import InvalidInputError, PlannerError
from planner.robot import BaxterLeftArm
from planner.se3 import yaw_of
from planner.transfer import Method, TaskInstance

SCOOP_NAME = "demo5_spoon_bowl_scoop"


@pytest.fixture(scope="module")
def arm() -> BaxterLeftArm:
    return BaxterLeftArm()


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    server.stop()


def _own_instance(service: PlanningService, demo_id: int) -> TaskInstance:
    record = service.get_demonstration(demo_id)
    task, T = record.demonstration.task, np.asarray(record.demonstration.T_world_passive)
    q = service.prepared(demo_id).q_start
    return TaskInstance.on_table(task.primary, task.passive, T[0, 3], T[1, 3], yaw_of(T), q_start=q)


@pytest.fixture(scope="module")
def scoop_id(service: PlanningService) -> int:
    return next(r.id for r in service.list_demonstrations() if r.name == SCOOP_NAME)


@pytest.fixture(scope="module")
def scoop_view(service: PlanningService, scoop_id: int, arm: BaxterLeftArm) -> PlanView:
    """The C-frame plan of the shipped scoop onto its own bowl, as the scene shows it."""
    (doc,) = service.submit_plans(
        scoop_id, _own_instance(service, scoop_id), (Method.CFRAME,), PlanningOptions()
    ).result()
    return PlanView.from_document(document_of(doc), scoop_id, arm)


def _labels(markdown: str) -> list[str]:
    return [line.split("|")[1].strip() for line in markdown.splitlines()[2:]]


def test_a_scoop_holds_its_tool_drawn_with_its_collision_mesh(
    service: PlanningService, scoop_id: int, server: viser.ViserServer
) -> None:
    tool = service.prepared(scoop_id).tool
    assert tool is not None
    held = HeldObject(server.scene, "/test_held")
    held.draw(tool, (10, 20, 30))
    vertices, faces = tool.mesh_arrays()
    assert held.mesh is not None
    assert_arrays_close(np.asarray(held.mesh.vertices), vertices, atol=1e-6)
    assert np.asarray(held.mesh.faces).shape == faces.shape
    # The gizmo sits in the bowl (not half a container's height up the tool's axis).
    T = np.eye(4)
    assert_arrays_close(held_centre(T, tool), [0.0, 0.0, tool.bowl.h / 2.0])


def test_a_scoop_plan_shows_its_own_verdict_rows(scoop_view: PlanView) -> None:
    assert scoop_view.task == "scoop"
    assert rows_for([scoop_view]) == SCOOP_VERDICT_ROWS
    labels = _labels(verdict_markdown([scoop_view]))
    for label in (
        "Tip enters the contents",
        "Walls and bottom clear",
        "Carried level",
        "Table clear",
        "Robot CSV",
    ):
        assert label in labels
    assert "Pours in" not in labels and "Max tilt outside rim" not in labels
    assert "Recording used" not in labels  # not a library plan
    text = verdict_markdown([scoop_view])
    r = scoop_view.report
    assert f"{r.max_carry_tilt_deg:.1f}° ≤ {r.level_tolerance_deg:.0f}°" in text
    assert f"{100 * r.tip_depth_m:.1f} cm below the rim" in text


def test_the_tip_path_is_drawn_beside_the_tool_path(
    scoop_view: PlanView, server: viser.ViserServer
) -> None:
    paths = PathDrawing(server.scene, lambda name: True)
    paths.draw_tool_paths({"cframe": scoop_view}, visible=True)
    assert set(paths.names) == {"/path/cframe", "/path/cframe_tip"}
    # The tip path is the scooping C-frame's origin: the tool's tip at every row.
    T_tip = scoop_view.T_world_gripper @ scoop_view.T_gripper_primary @ scoop_view.T_primary_cframe
    assert_arrays_close(scoop_view.cframe_path, T_tip[:, :3, 3])
    document = scoop_view.document
    assert document is not None and document.path is not None
    assert_arrays_close(scoop_view.cframe_path, document.path.cframe_position)


def test_paths_and_guiding_poses_drawn_again_move_in_place(
    scoop_view: PlanView, server: viser.ViserServer
) -> None:
    """A path or guiding poses drawn again keep their scene nodes (the page keeps their
    materials) with the new points; a path no longer shown is removed."""
    paths = PathDrawing(server.scene, lambda name: True)
    paths.draw_tool_paths({"cframe": scoop_view}, visible=True)
    line = paths._paths["/path/cframe"]
    moved = replace(scoop_view, T_world_gripper=scoop_view.T_world_gripper + _shift(0.1))
    paths.draw_tool_paths({"cframe": moved}, visible=True)
    assert paths._paths["/path/cframe"] is line
    assert_arrays_close(line.points[0, 0], moved.T_world_gripper[0, :3, 3], atol=1e-6)
    paths.draw_tool_paths({}, visible=True)
    assert paths.names == ()

    T = np.tile(np.eye(4), (5, 1, 1))
    paths.draw_guiding("/guiding/cframe", T, (10, 20, 30), 0.03)
    axes, origins = paths._guiding["/guiding/cframe"], paths._origins["/guiding/cframe"]
    T2 = T + _shift(0.2)
    paths.draw_guiding("/guiding/cframe", T2, (10, 20, 30), 0.03)
    assert paths._guiding["/guiding/cframe"] is axes
    assert paths._origins["/guiding/cframe"] is origins
    assert_arrays_close(origins.points, T2[:, :3, 3], atol=1e-3)
    assert_arrays_close(axes.batched_positions, T2[:, :3, 3], atol=1e-6)
    # Another number of poses: drawn anew; none: gone.
    paths.draw_guiding("/guiding/cframe", T[:3], (10, 20, 30), 0.03)
    assert paths._guiding["/guiding/cframe"] is not axes
    assert len(paths._guiding["/guiding/cframe"].batched_positions) == 3
    paths.draw_guiding("/guiding/cframe", T[:0], (10, 20, 30), 0.03)
    assert "/guiding/cframe" not in paths._guiding and "/guiding/cframe" not in paths._origins


def _shift(dx: float) -> np.ndarray:
    """A (4, 4) that adds ``dx`` [m] to a pose's x when added to it."""
    shift = np.zeros((4, 4))
    shift[0, 3] = dx
    return shift


def test_the_tilt_plot_of_a_scoop_is_against_its_level_tolerance(scoop_view: PlanView) -> None:
    plot = tilt_plot({"cframe": scoop_view})
    labels = [s["label"] for s in plot.series]
    assert "level tolerance" in labels and "pour threshold" not in labels
    threshold = plot.data[labels.index("level tolerance")]
    assert np.all(threshold == scoop_view.report.level_tolerance_deg)
    assert "carried" in plot_caption({"cframe": scoop_view})
    assert "pours" in plot_caption({})


def test_the_picker_says_the_task_and_its_evidence() -> None:
    text = kind_markdown("scoop", "scoop (declared; the recording: went 4.8 cm below)")
    assert text == "Task: **scoop** (declared; the recording: went 4.8 cm below)"
    unclear = kind_markdown("pour", "unclear (a dip of 1.2 cm)")
    assert unclear == "Task: **pour** — unclear (a dip of 1.2 cm)"
    library = kind_markdown("pour", "pour (detected: tilted)", {"a": 1, "b": 2})
    assert "2 stored pour recording(s) (a, b)" in library


def test_the_picker_says_the_recordings_grade_and_its_first_reason() -> None:
    from planner.quality import Grade, RecordingQuality

    poor = RecordingQuality(Grade.POOR, 2, 11, ("9 of 11 probe transfers fail: x", "y"), 0.1)
    text = quality_markdown(poor)
    assert (
        text
        == "  \nQuality: **poor** (2 of 11 probe transfers pass) — 9 of 11 probe transfers fail: x"
    )
    good = RecordingQuality(Grade.GOOD, 11, 11, (), 0.1)
    assert quality_markdown(good).endswith("**good** (11 of 11 probe transfers pass)")
    assert "being graded" in quality_markdown(None)


def test_an_upload_may_declare_its_task() -> None:
    pending = PendingUpload().add("task.json", b'{"name": "mine", "primary": {"a": 0.04}}')
    declared = json.loads(pending.task_json("scoop") or "")
    assert declared == {"name": "mine", "primary": {"a": 0.04}, "task": "scoop"}
    assert json.loads(pending.task_json() or "") == {"name": "mine", "primary": {"a": 0.04}}
    assert json.loads(PendingUpload().task_json("pour") or "") == {"task": "pour"}
    assert PendingUpload().task_json() is None


def test_a_library_plan_names_the_recording_it_used(
    service: PlanningService, arm: BaxterLeftArm
) -> None:
    pours = library_ids(service, "pour")
    assert SCOOP_NAME not in pours and len(pours) >= 4  # the same kind only
    instance = _own_instance(service, pours["demo1_soup_can_bowl"])
    job = library_job(list(pours.values()), instance, ["cframe"], PlanningOptions())
    (doc,) = plan_unsaved(service, job)  # through the service's pool
    document = document_of(doc)
    assert doc.demonstration_id == pours[str(document.demonstration)]
    view = PlanView.from_document(document, doc.demonstration_id, arm)
    assert view.used_demonstration in pours
    assert view.library is not None
    words = library_words(view)
    attempts = view.library.attempts
    tried = sum(a.outcome != "not_tried" for a in attempts)
    assert [a.demonstration_id for a in attempts] == [pours[a.demonstration] for a in attempts]
    assert words == f"{view.used_demonstration} ({tried} of {len(attempts)} tried)"
    labels = _labels(verdict_markdown([view]))
    assert labels[0] == "Recording used" and rows_for([view]) == VERDICT_ROWS
    assert words in verdict_markdown([view])
    # Save stores it under the recording it used, as the scene's Save does.
    (record,) = save(service, job, [doc])
    assert record.demonstration_id == doc.demonstration_id


def test_coverage_colours_come_from_the_lower_bound() -> None:
    assert coverage_rgb(0.0) == MAP_RGB["unreachable"]
    assert coverage_rgb(0.5) == MAP_RGB["fails_checks"]
    assert coverage_rgb(1.0) == MAP_RGB["passes"]
    assert coverage_rgb(1.7) == MAP_RGB["passes"] and coverage_rgb(-1.0) == coverage_rgb(0.0)
    greens = [coverage_rgb(p)[1] for p in np.linspace(0.0, 1.0, 11)]
    assert greens == sorted(greens)  # greener as the bound rises


def test_regions_not_evaluated_yet_are_grey() -> None:
    doc = json.loads(SHIPPED_COVERAGE.read_text(encoding="utf-8"))
    doc["regions"][3] = {**doc["regions"][3], "instances": 0, "passed": 0, "p_hat": None}
    doc.update(instances_done=3, instances_total=32)
    coverage = CoverageView.from_dict(doc)
    assert tuple(coverage.colors[3]) == MAP_PENDING_RGB
    assert tuple(coverage.colors[0]) == coverage_rgb(doc["regions"][0]["p_lower"])
    assert "Evaluating: 3 of 32 instances" in coverage.summary()


def test_the_coverage_map_draws_and_explains_every_region(server: viser.ViserServer) -> None:
    doc = json.loads(SHIPPED_COVERAGE.read_text(encoding="utf-8"))
    coverage = CoverageView.from_dict(doc)
    picked = []
    drawing = CoverageDrawing(server.scene, picked.append)
    drawing.show(coverage)
    assert drawing.shown and len(drawing.centres) == len(doc["regions"])
    expected = np.array([coverage_rgb(r["p_lower"]) for r in doc["regions"]], dtype=np.uint8)
    assert np.array_equal(drawing.colors, expected)
    for i, region in enumerate(doc["regions"]):
        assert_arrays_close(
            drawing.centres[i], [np.mean(region["x_range"]), np.mean(region["y_range"])]
        )
    weakest = int(np.argmin([r["p_lower"] for r in doc["regions"]]))
    view = drawing.pick(weakest)
    assert picked == [view]
    text = region_markdown(view)
    r = doc["regions"][weakest]
    assert f"{r['passed']} of {r['instances']} instances passed" in text
    assert f"p_lower {r['p_lower']:.2f}" in text
    assert f"Best recording: {r['best_demonstration']}" in text
    assert f"dominant failure: {r['dominant_failure'] or '—'}" in text
    assert doc["next_demonstration"]["region"]["label"] in coverage.summary()
    drawing.remove()
    assert not drawing.shown


def test_a_file_that_is_no_coverage_is_refused_by_what_is_missing() -> None:
    with pytest.raises(InvalidInputError, match="no 'regions'"):
        CoverageView.from_json('{"grid": {}}')
    with pytest.raises(InvalidInputError, match="region 0"):
        CoverageView.from_json('{"regions": [{"x_range": [0, 1]}]}')
    with pytest.raises(InvalidInputError, match="not JSON"):
        CoverageView.from_json("{")


def test_a_plan_of_the_wrong_kind_is_refused_with_the_planners_reason(
    service: PlanningService, scoop_id: int
) -> None:
    """The shipped scoop uploaded as a pour (declared in the page): planning it says why not."""
    folder = DEMONSTRATIONS_DIR / SCOOP_NAME
    task = json.loads((folder / "task.json").read_text(encoding="utf-8"))
    del task["task"], task["tool"], task["name"]
    pending = (
        PendingUpload()
        .add("joint_angles.csv", (folder / "joint_angles.csv").read_bytes())
        .add("object_poses.csv", (folder / "object_poses.csv").read_bytes())
        .add("task.json", json.dumps(task).encode())
    )
    record = service.add_demonstration(
        pending.files["joint_angles.csv"],
        pending.files["object_poses.csv"],
        pending.task_json("pour"),
        "scoop declared as a pour",
    )
    assert service.prepared(record.id).kind.value == "pour"
    job = plan_job(record.id, _own_instance(service, record.id), ["cframe"], PlanningOptions())
    try:
        with pytest.raises(PlannerError, match="looks like a scoop"):
            plan_unsaved(service, job)
    finally:
        service.delete_demonstration(record.id)  # the other tests' libraries stay as shipped
