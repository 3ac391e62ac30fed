"""The upload folder: a demonstration folder added file by file (:mod:`app.scene.upload`),
stored through the service like ``POST /api/demonstrations``, then shown."""

from __future__ import annotations

from app.scene.handles import assign
from app.scene.panel import UploadFolder
from app.scene.tab import Tab
from app.scene.upload import (
    PAPER_PASSIVE,
    PAPER_PRIMARY,
    TASK_CHOICES,
    PendingUpload,
    assumed_markdown,
)
from app.service import ServiceError
from app.service.catalogue import Upload
from planner.containers import Container
from planner.demonstration import DEFAULT_TASK, JOINT_ANGLES_FILE, OBJECT_POSES_FILE
from planner.presets import load_presets

__all__ = ["UploadController", "bind"]


class UploadController:
    def __init__(self, folder: UploadFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab
        self.pending = PendingUpload()
        self._presets = {p.display_name: p.container for p in load_presets().values()}
        self._presets[PAPER_PRIMARY] = DEFAULT_TASK.primary
        self._presets[PAPER_PASSIVE] = DEFAULT_TASK.passive

    def assumed(self) -> tuple[Container, Container]:
        """The (primary, passive) picked for a folder without task.json or geometry.txt."""
        folder = self._folder
        return (
            self._presets[folder.assumed_primary.value],
            self._presets[folder.assumed_passive.value],
        )

    def show_assumed(self) -> None:
        """Say which sizes are assumed (and offer to change them) while no file says."""
        folder = self._folder
        assuming = bool(self.pending.files) and not self.pending.describes_objects
        for widget in (folder.assumed, folder.assumed_primary, folder.assumed_passive):
            widget.visible = assuming
        folder.assumed.content = assumed_markdown(*self.assumed()) if assuming else ""

    def _on_upload(self) -> None:
        folder = self._folder
        upload = folder.upload.value
        with self._tab.lock:
            limit = self._tab.service.settings.max_upload_bytes  # the API's
            self.pending = self.pending.add(upload.name, upload.content, limit)
            folder.files.content = self.pending.summary()
            if not folder.name.value:
                assign(folder.name, self.pending.suggested_name())
            folder.add.disabled = not self.pending.complete
            self.show_assumed()

    def _add(self) -> None:
        tab, folder = self._tab, self._folder
        with tab.lock:
            pending = self.pending
            name = str(folder.name.value).strip()
            task = TASK_CHOICES[folder.task.value]
            assumed = self.assumed()
            assumed_names = f"{folder.assumed_primary.value} held, {folder.assumed_passive.value}"
        if not pending.complete:
            raise ServiceError("add joint_angles.csv and object_poses.csv first")
        # Through the pool's admission, as POST /api/demonstrations.
        record = tab.service.catalogue.add_admitted(
            Upload(
                pending.files[JOINT_ANGLES_FILE],
                pending.files[OBJECT_POSES_FILE],
                pending.task_json(task, assumed),
                name,
            )
        )
        with tab.lock:
            self.pending = PendingUpload()
            folder.files.content = ""
            assign(folder.name, "")
            folder.add.disabled = True
            self.show_assumed()
            tab.refresh_demonstrations()
            tab.select_demo(record.id)
            kind = tab.state.task
            how = "declared" if task is not None else "detected"
            text = f"Added demonstration {record.name!r} (id {record.id}): a {kind} ({how})."
            if not pending.describes_objects:
                text += f" Sizes assumed (no task.json): {assumed_names} passive."
            tab.set_status(text)
        tab.demonstrations_changed()


def bind(folder: UploadFolder, tab: Tab) -> UploadController:
    controller = UploadController(folder, tab)
    folder.upload.on_upload(lambda _: tab.guarded(controller._on_upload))
    folder.add.on_click(lambda _: tab.guarded(controller._add))
    for picker in (folder.assumed_primary, folder.assumed_passive):
        tab.on(picker, controller.show_assumed)
    return controller
