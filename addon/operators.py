"""Operators: thin shells over ``volumes`` and ``core``. Failures are reported, never half-done."""

import os

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from . import camera_render, output, volumes
from .core import import_job, importing, job, placement

#: The import's default OME-Zarr memory budget (GiB): cdray.io's.
DEFAULT_BUDGET_GIB = 2.0

_READ_ERRORS = (ValueError, OSError, MemoryError)  # cdray.io.VolumeError and SourceError are ValueErrors


def _active_volume(context):
    obj = context.active_object
    return obj if volumes.is_volume(obj) else None


class CDRAY_OT_import_volume(bpy.types.Operator, ImportHelper):
    """Import a label or gray-level volume (NRRD, NIfTI, MetaImage, TIFF stack, NumPy, OME-Zarr,
    DICOM series or DICOM-SEG) as a volume object whose local space is the volume's index space.
    Reads in the background with progress in the status bar; Esc cancels"""

    bl_idname = "cdray.import_volume"
    bl_label = "Import Label Volume"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filter_glob: StringProperty(default=";".join("*" + e for e in importing.EXTENSIONS), options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})
    use_folder: BoolProperty(
        name="Import Folder",
        default=False,
        description="Import the folder shown in the file browser: a stack of TIFF slices (sorted by name), "
        "a DICOM series, or an OME-Zarr image (a .zarr folder)",
    )
    kind: EnumProperty(
        name="Kind",
        default="AUTO",
        items=(
            ("AUTO", "Auto", "Guess: integer data with few values in regions are labels"),
            ("LABELS", "Labels", "Integer label ids; every nonzero id is an object"),
            ("GRAY", "Gray Level", "Intensities with a threshold (default: Otsu)"),
        ),
        description="How to read the samples",
    )
    unit_scale: FloatProperty(
        name="Scale",
        default=placement.DEFAULT_UNIT_SCALE,
        min=1e-9,
        soft_min=1e-6,
        soft_max=10.0,
        precision=6,
        description="Blender units per file unit (0.001: millimetres -> metres)",
    )
    level: IntProperty(
        name="Pyramid Level",
        default=-1,
        min=-1,
        description="OME-Zarr: the pyramid level to read (0 = finest); -1: the finest that fits the memory budget",
    )
    memory_budget: FloatProperty(
        name="Memory Budget (GiB)",
        default=DEFAULT_BUDGET_GIB,
        min=1e-6,
        soft_max=64.0,
        description="OME-Zarr: the largest level (in GiB of samples) read when no level is given",
    )
    time_point: IntProperty(name="Time Point", default=0, min=0, description="OME-Zarr: index on the t axis")
    channel: IntProperty(name="Channel", default=0, min=0, description="OME-Zarr: index on the c axis")
    label_image: StringProperty(
        name="Label Image",
        default="",
        description="OME-Zarr: the name of a label image in the image's labels/ group (empty: the image itself)",
    )
    series: StringProperty(
        name="DICOM Series",
        default="",
        description="DICOM folder: the SeriesInstanceUID or SeriesNumber to read (empty: the largest series)",
    )

    def invoke(self, context, event):
        # Drag and drop (FileHandler) sets the paths: ask only for the options. From the menu:
        # the file browser.
        if hasattr(ImportHelper, "invoke_popup"):
            return self.invoke_popup(context)
        if self.properties.is_property_set("filepath") or self.directory:
            return context.window_manager.invoke_props_dialog(self)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "kind")
        layout.prop(self, "unit_scale")
        layout.prop(self, "use_folder")
        box = layout.box()
        box.label(text="OME-Zarr")
        for name in ("level", "memory_budget", "time_point", "channel", "label_image"):
            box.prop(self, name)
        box = layout.box()
        box.label(text="DICOM")
        box.prop(self, "series")

    def source_paths(self):
        directory = self.directory or os.path.dirname(self.filepath)
        if self.use_folder:
            return [directory]
        names = [f.name for f in self.files if f.name]
        if names and directory:
            return [os.path.join(directory, n) for n in names]
        if self.filepath and not os.path.basename(self.filepath):  # a folder chosen with no file
            return [os.path.dirname(self.filepath)]
        return [self.filepath] if self.filepath else ([directory] if directory else [])

    def read_options(self) -> dict:
        """The cdray.io.load options the settings ask for."""
        return {
            "level": None if self.level < 0 else self.level,
            "max_bytes": max(1, int(self.memory_budget * 2**30)),
            "time": self.time_point,
            "channel": self.channel,
            "label": self.label_image.strip() or None,
            "series": self.series.strip() or None,
        }

    def execute(self, context):
        paths = self.source_paths()
        if not paths:
            self.report({"ERROR"}, "No file or folder given")
            return {"CANCELLED"}
        try:
            paths = [volumes.import_source(p) for p in paths]
        except ValueError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        job = import_job.ImportJob(
            paths,
            importing.KINDS[self.kind],
            self.unit_scale,
            self.read_options(),
            log=_log_line if bpy.app.background else None,
        )
        if camera_render.use_modal(context):
            return self._start_modal(context, job)
        try:
            job.run()
        except import_job.ImportCancelled:
            self.report({"WARNING"}, "cdray: import cancelled")
            return {"CANCELLED"}
        except _READ_ERRORS as exc:
            self._report_error(job, exc)
            return {"CANCELLED"}
        return self._finish(context, job.result)

    def _report_error(self, job, exc):
        path = job.failed_path
        self.report({"ERROR"}, importing.import_error_message(path, exc) if path else str(exc))

    def _finish(self, context, read):
        made = []
        try:
            for imp in read:
                made.append(volumes.create_volume_object(context, imp))
        except _READ_ERRORS as exc:  # e.g. a placement Blender cannot hold: none of the files is imported
            for obj in made:
                volumes.remove_volume_object(obj)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for obj, imp in zip(made, read, strict=True):
            what = f"{len(imp.rows)} labels" if imp.kind == "labels" else f"gray, Otsu threshold {imp.otsu:.6g}"
            self.report(
                {"INFO"},
                f"Imported {obj.name}: {' x '.join(map(str, imp.volume.shape))} {imp.volume.data.dtype}, {what}",
            )
            for note in imp.notes:
                self.report({"INFO"}, f"{obj.name}: {note}")
            for warning in imp.warnings:
                self.report({"WARNING"}, f"{obj.name}: {warning}")
        return {"FINISHED"}

    # --- modal: the read runs on a worker thread, the interface stays usable ------------------
    def _start_modal(self, context, job):
        wm = context.window_manager
        self._job = job.start()
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _end_modal(self, context):
        wm = context.window_manager
        if getattr(self, "_timer", None) is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
            wm.progress_end()
        workspace = getattr(context, "workspace", None)
        if workspace is not None:
            workspace.status_text_set(None)

    def modal(self, context, event):
        job = self._job
        if event.type == "ESC" and event.value == "PRESS":
            job.cancel()
            job.wait(10.0)
            self._end_modal(context)
            self.report({"WARNING"}, "cdray: import cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        context.window_manager.progress_update(int(100 * job.fraction))
        if not job.done:
            workspace = getattr(context, "workspace", None)
            if workspace is not None:
                workspace.status_text_set(f"cdray: {job.message} (Esc to cancel)")
            return {"PASS_THROUGH"}
        job.wait()
        self._end_modal(context)
        if isinstance(job.error, import_job.ImportCancelled):
            self.report({"WARNING"}, "cdray: import cancelled")
            return {"CANCELLED"}
        if job.error is not None:
            self._report_error(job, job.error)
            return {"CANCELLED"}
        return self._finish(context, job.result)

    def cancel(self, context):
        # Blender ends the operator (window closed, file loaded): stop the worker, make nothing.
        job = getattr(self, "_job", None)
        if job is not None:
            job.cancel()
            job.wait(10.0)
        self._end_modal(context)


class CDRAY_OT_reload_volume(bpy.types.Operator):
    """Read the active volume's source again (after it changed on disk, or to check it)"""

    bl_idname = "cdray.reload_volume"
    bl_label = "Reload Volume"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = _active_volume(context)
        if obj is None:
            cls.poll_message_set("The active object is not a cdray volume")
            return False
        return True

    def execute(self, context):
        obj = context.active_object
        try:
            changed, message = volumes.reload_volume(obj)
        except _READ_ERRORS as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"WARNING"} if changed else {"INFO"}, message)
        return {"FINISHED"}


class CDRAY_OT_threshold_otsu(bpy.types.Operator):
    """Set the gray-level threshold to Otsu's threshold of the samples"""

    bl_idname = "cdray.threshold_otsu"
    bl_label = "Otsu Threshold"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = _active_volume(context)
        if obj is None or obj.cdray.kind != "GRAY":
            cls.poll_message_set("The active object is not a gray-level cdray volume")
            return False
        return True

    def execute(self, context):
        props = context.active_object.cdray
        props.threshold = props.otsu
        return {"FINISHED"}


class CDRAY_OT_label_visibility(bpy.types.Operator):
    """Show or hide labels of the active volume"""

    bl_idname = "cdray.label_visibility"
    bl_label = "Label Visibility"
    bl_options = {"REGISTER", "UNDO"}

    action: EnumProperty(
        items=(
            ("SHOW_ALL", "Show All", "Show every label"),
            ("HIDE_ALL", "Hide All", "Hide every label"),
            ("INVERT", "Invert", "Swap shown and hidden labels"),
            ("ISOLATE", "Isolate", "Show only the active label"),
        ),
        name="Action",
        default="SHOW_ALL",
    )

    @classmethod
    def poll(cls, context):
        obj = _active_volume(context)
        if obj is None or not len(obj.cdray.labels):
            cls.poll_message_set("The active object is not a cdray label volume")
            return False
        return True

    def execute(self, context):
        props = context.active_object.cdray
        if self.action == "ISOLATE" and not 0 <= props.active_label < len(props.labels):
            self.report(
                {"ERROR"}, f"No active label to isolate (label row {props.active_label} of {len(props.labels)})"
            )
            return {"CANCELLED"}
        for n, item in enumerate(props.labels):
            item.visible = {
                "SHOW_ALL": True,
                "HIDE_ALL": False,
                "INVERT": not item.visible,
                "ISOLATE": n == props.active_label,
            }[self.action]
        return {"FINISHED"}


def _log_line(line: str) -> None:
    print(f"[cdray] {line}", flush=True)


class CDRAY_OT_cast_camera(bpy.types.Operator):
    """Cast rays from the active camera into the cdray volumes: float images (shaded, depth,
    normal, label) and/or a point cloud, updated in place on every run. Runs in the background
    with progress in the status bar; Esc cancels"""

    bl_idname = "cdray.cast_camera"
    bl_label = "Cast from Camera"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        problem = camera_render.poll_problem(context)
        if problem:
            cls.poll_message_set(problem)
            return False
        return True

    def _request(self, context):
        try:
            return camera_render.gather_request(context.scene, view_layer=context.view_layer)
        except camera_render.RenderError as exc:
            self.report({"ERROR"}, str(exc))
            return None

    def _finished(self, context, request, result, outs):
        self.report({"INFO"}, camera_render.summary(request, result, outs))
        if "shaded" in outs.images:
            output.show_in_image_editors(context, outs.images["shaded"])
        return {"FINISHED"}

    def execute(self, context):
        request = self._request(context)
        if request is None:
            return {"CANCELLED"}
        try:
            result, outs = camera_render.run(request, log=_log_line if bpy.app.background else None)
        except job.JobCancelled:
            self.report({"WARNING"}, "cdray: cast cancelled")
            return {"CANCELLED"}
        except _READ_ERRORS + (RuntimeError,) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._finished(context, request, result, outs)

    def invoke(self, context, event):
        if not camera_render.use_modal(context):
            return self.execute(context)
        request = self._request(context)
        if request is None:
            return {"CANCELLED"}
        self._render = camera_render.ModalRender(request)
        self._render.start(context)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        runner = self._render
        if event.type == "ESC" and event.value == "PRESS":
            runner.cancel(context)
            self.report({"WARNING"}, "cdray: cast cancelled")
            return {"CANCELLED"}
        if event.type == "TIMER":
            state = runner.update(context)
            if state == "FINISHED":
                return self._finished(context, runner.request, runner.result, runner.outputs)
            if state == "FAILED":
                if runner.error == "cancelled":
                    self.report({"WARNING"}, "cdray: cast cancelled")
                else:
                    self.report({"ERROR"}, runner.error)
                return {"CANCELLED"}
        return {"PASS_THROUGH"}

    def cancel(self, context):
        # Blender ends the operator (window closed, file loaded): stop the worker, write nothing.
        runner = getattr(self, "_render", None)
        if runner is not None:
            runner.cancel(context)


classes = (
    CDRAY_OT_import_volume,
    CDRAY_OT_reload_volume,
    CDRAY_OT_threshold_otsu,
    CDRAY_OT_label_visibility,
    CDRAY_OT_cast_camera,
)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
