"""The upload folder: a demonstration folder added file by file (:mod:`app.scene.upload`),
stored through the service like ``POST /api/demonstrations``, then shown."""

from __future__ import annotations

from app.scene.handles import assign
from app.scene.panel import UploadFolder
from app.scene.tab import Tab
from app.scene.upload import TASK_CHOICES, PendingUpload
from app.service import ServiceError
from app.service.catalogue import Upload
from planner.demonstration import JOINT_ANGLES_FILE, OBJECT_POSES_FILE

__all__ = ["UploadController", "bind"]


class UploadController:
    def __init__(self, folder: UploadFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab
        self.pending = PendingUpload()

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

    def _add(self) -> None:
        tab, folder = self._tab, self._folder
        with tab.lock:
            pending = self.pending
            name = str(folder.name.value).strip()
            task = TASK_CHOICES[folder.task.value]
        if not pending.complete:
            raise ServiceError("add joint_angles.csv and object_poses.csv first")
        # Through the pool's admission, as POST /api/demonstrations.
        record = tab.service.catalogue.add_admitted(
            Upload(
                pending.files[JOINT_ANGLES_FILE],
                pending.files[OBJECT_POSES_FILE],
                pending.task_json(task),
                name,
            )
        )
        with tab.lock:
            self.pending = PendingUpload()
            folder.files.content = ""
            assign(folder.name, "")
            folder.add.disabled = True
            tab.refresh_demonstrations()
            tab.select_demo(record.id)
            kind = tab.state.task
            how = "declared" if task is not None else "detected"
            tab.set_status(
                f"Added demonstration {record.name!r} (id {record.id}): a {kind} ({how})."
            )
        tab.demonstrations_changed()


def bind(folder: UploadFolder, tab: Tab) -> UploadController:
    controller = UploadController(folder, tab)
    folder.upload.on_upload(lambda _: tab.guarded(controller._on_upload))
    folder.add.on_click(lambda _: tab.guarded(controller._add))
    return controller
