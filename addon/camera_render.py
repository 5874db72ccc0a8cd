"""Rendering cdray volumes from a camera inside Blender: what the add-on's UI calls a *cast*
(*Cast from Camera*, ``api.cast_camera``; in the core, ``Scene.cast`` is one batch of rays). One
code path for the operator (modal or not), the scripting API, the command line, the frame-change
handlers and the render engine. ``scene`` here is always a ``bpy.types.Scene``.

    request = camera_render.gather_request(scene, camera=None, volume=None, **overrides)  # main thread: reads bpy
    job = request.job(log=print)      # core.job.RenderJob, no bpy: run() here, or start() a worker
    job.run()
    outputs = camera_render.write_outputs(request, job.result)   # main thread: images, point cloud

``camera_render.run(request)`` does the last three (operator's execute, ``api.cast_camera``);
``ModalRender`` the same with a worker thread and a timer (the operator's invoke/modal).

``gather_request`` checks everything a cast needs before any work starts and raises ``RenderError``
(a ``ValueError``) with a message meant for ``Operator.report``: no camera, a panoramic camera,
no volume, a missing source, nothing visible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import bpy
import numpy as np

from . import output, volumes
from .core import buffers, stamp
from .core import camera as camera_conv
from .core import job as _job
from .core import labels as _labels

OUTPUT_SETS = {"IMAGE": ("image",), "POINTS": ("points",), "BOTH": ("image", "points")}


class RenderError(ValueError):
    """A cast cannot start (the message says why and what to do)."""


def panel_settings(scene):
    """The scene's cast settings (``Scene.cdray_cast``)."""
    return scene.cdray_cast


def camera_problem(scene, cam_obj=None) -> str | None:
    """Why ``cam_obj`` (default: the scene's active camera) cannot be cast from, or None."""
    cam_obj = scene.camera if cam_obj is None else cam_obj
    if cam_obj is None:
        return "The scene has no active camera: add a camera and make it active (Scene properties > Camera)"
    if cam_obj.type != "CAMERA":
        return f"{cam_obj.name!r} is not a camera object"
    if cam_obj.data.type not in ("PERSP", "ORTHO"):
        return (
            f"Camera {cam_obj.name!r} is of type {cam_obj.data.type}: only perspective and "
            "orthographic cameras are supported"
        )
    return None


def _is_render(depsgraph) -> bool:
    return depsgraph is not None and depsgraph.mode == "RENDER"


def target_volumes(scene, target: str = "VISIBLE", view_layer=None, depsgraph=None) -> list:
    """The volume objects of ``scene`` a cast with ``target`` (VISIBLE, SELECTED, ACTIVE) renders.
    Visible means visible in the view layer, or, for a render's depsgraph (``depsgraph.mode ==
    'RENDER'``), enabled for rendering there: the objects that depsgraph holds."""
    view_layer = view_layer or (bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0])
    if _is_render(depsgraph):
        objs = [ob.original for ob in depsgraph.objects if volumes.is_volume(ob.original)]
        visible = objs
    else:
        objs = volumes.volume_objects(scene)
        visible = [ob for ob in objs if ob.visible_get(view_layer=view_layer)]
    if target == "ACTIVE":
        active = view_layer.objects.active
        return [active] if active is not None and any(active == ob for ob in objs) else []
    if target == "SELECTED":
        return [ob for ob in objs if ob.select_get(view_layer=view_layer)]
    if target == "VISIBLE":
        return visible
    raise RenderError(f"unknown volume choice {target!r}; expected VISIBLE, SELECTED or ACTIVE")


def volume_problem(scene, target: str = "VISIBLE", view_layer=None, depsgraph=None) -> str | None:
    """Why no volume would be cast, or None."""
    if not volumes.volume_objects(scene):
        return "The scene holds no cdray volume: import one with File > Import > Label Volume"
    if not target_volumes(scene, target, view_layer, depsgraph):
        if _is_render(depsgraph):
            return (
                f"No cdray volume is enabled for rendering in view layer {depsgraph.view_layer.name!r} "
                "(Object Properties > Visibility > Renders)"
            )
        return {
            "ACTIVE": "The active object is not a cdray volume (select one, or cast the visible volumes)",
            "SELECTED": "No cdray volume is selected",
            "VISIBLE": "No cdray volume is visible in the view layer",
        }[target]
    return None


def poll_problem(context) -> str | None:
    """What the operator's poll reports: a cast running, a missing/unsupported camera or no volume."""
    scene = context.scene
    if scene is None:
        return "No scene"
    if ModalRender.active is not None:
        return "A cdray cast is running (Esc cancels it)"
    return camera_problem(scene) or volume_problem(scene, panel_settings(scene).target, context.view_layer)


@dataclass
class RenderRequest:
    """A cast, gathered from Blender and checked; ``job()`` makes the worker's job."""

    scene_name: str
    camera_name: str
    camera: object  # cdray.Camera
    camera_kwargs: dict
    volume_names: list
    tasks: list  # core.job.VolumeTask
    outputs: tuple  # subset of ("image", "points")
    passes: tuple  # image passes
    algorithm: str
    samples: int
    threads: int | None = None
    render_outputs: tuple = field(default=())

    def job(self, *, log=None, on_progress=None, progress_interval=0.05) -> _job.RenderJob:
        return _job.RenderJob(
            self.tasks,
            self.camera,
            algorithm=self.algorithm,
            samples=self.samples,
            outputs=self.render_outputs,
            threads=self.threads,
            progress_interval=progress_interval,
            log=log,
            on_progress=on_progress,
            pixel_colors="points" in self.outputs,
        )


def checked_samples(samples) -> int:
    """``samples`` (n x n rays per pixel) as an int in 1 .. ``cdray.MAX_SAMPLES`` (``RenderError``)."""
    import cdray

    samples = int(samples)
    if not 1 <= samples <= cdray.MAX_SAMPLES:
        raise RenderError(f"samples must be in 1 .. {cdray.MAX_SAMPLES}, not {samples}")
    return samples


def cdray_name(value, names, what) -> str:
    """cdray's name (``"trilinear_center"``) from a property-style (``"TRILINEAR_CENTER"``) or
    cdray-style one; ``names``: cdray's list (``cdray.MODES``, ``cdray.ALGORITHMS``)."""
    name = str(value).lower()
    if name not in names:
        raise RenderError(f"unknown {what} {value!r}; expected one of {list(names)}")
    return name


def _volume_task(obj, mode, threshold_override, depsgraph) -> _job.VolumeTask:
    status = volumes.source_status(obj)
    if status.code == stamp.MISSING:
        raise RenderError(f"{obj.name}: {status.message}")
    ob_eval = obj.evaluated_get(depsgraph) if depsgraph is not None else obj
    affine = np.array(ob_eval.matrix_world, dtype=np.float64)
    props = obj.cdray
    if props.kind == "GRAY":
        thr = float(props.threshold if threshold_override is None else threshold_override)
        colors = {1: tuple(_labels.default_color(1))}
        labels, kind = None, "gray"
    else:
        labels = tuple(volumes.visible_labels(obj))
        if not len(props.labels):
            raise RenderError(f"{obj.name}: the volume holds no label (every sample is 0): there is no surface to cast")
        if not labels:
            raise RenderError(f"{obj.name}: every label is hidden (show some in the cdray panel's label list)")
        colors = volumes.label_colors(obj)
        thr, kind = None, "labels"
    return _job.VolumeTask(
        name=obj.name,
        stored_path=props.filepath,
        blend_filepath=volumes.blend_filepath(obj),
        kind=kind,
        recorded=volumes.recorded_stamp(obj),
        mode=mode,
        affine=affine,
        labels=labels,
        threshold=thr,
        colors=buffers.linear_colors(colors),
    )


def gather_request(
    scene=None,
    camera=None,
    volume=None,
    *,
    mode=None,
    algorithm=None,
    samples=None,
    threshold=None,
    outputs=None,
    passes=buffers.IMAGE_PASSES,
    threads=None,
    view_layer=None,
    depsgraph=None,
    target=None,
    crop=None,
    view=None,
) -> RenderRequest:
    """Gather and check a cast. ``None`` means the scene's cast settings (``Scene.cdray_cast``);
    ``camera`` an Object (default: the active camera); ``volume`` an Object, a list of them, or
    None for ``target`` (VISIBLE, SELECTED, ACTIVE; default the settings' choice); ``outputs`` a
    subset of ("image", "points"); ``threshold`` overrides the gray volumes' own. ``depsgraph``:
    where the camera and volumes are evaluated (default the view layer's; a render's own for a
    render); ``crop``: (x0, y0, x1, y1) pixels of the frame to render (a border render);
    ``view``: ``cdray.Camera`` kwargs to render instead of a camera object (the 3D viewport's view).

    Reads Blender data only (any thread that may read it: the main thread, or a render thread
    while the interface is locked)."""
    import cdray

    scene = scene or bpy.context.scene
    s = panel_settings(scene)
    cam_obj = scene.camera if camera is None else camera
    problem = None if view is not None else camera_problem(scene, cam_obj)
    if problem:
        raise RenderError(problem)
    if view_layer is None:
        view_layer = bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0]
    if depsgraph is None:
        if bpy.context.scene == scene:
            depsgraph = bpy.context.evaluated_depsgraph_get()
        else:
            depsgraph = view_layer.depsgraph
            depsgraph.update()
    if volume is None:
        target = s.target if target is None else target
        problem = volume_problem(scene, target, view_layer, depsgraph)
        if problem:
            raise RenderError(problem)
        objs = target_volumes(scene, target, view_layer, depsgraph)
    else:
        objs = list(volume) if isinstance(volume, (list, tuple)) else [volume]
        bad = [getattr(o, "name", repr(o)) for o in objs if not volumes.is_volume(o)]
        if bad or not objs:
            raise RenderError(f"not a cdray volume: {', '.join(bad)}" if bad else "no volume given")
    mode = cdray_name(s.mode if mode is None else mode, cdray.MODES, "surface mode")
    algorithm = cdray_name(s.algorithm if algorithm is None else algorithm, cdray.ALGORITHMS, "algorithm")
    samples = checked_samples(s.samples if samples is None else samples)
    if outputs is None:
        outputs = OUTPUT_SETS[s.output]
    outputs = tuple(dict.fromkeys((outputs,) if isinstance(outputs, str) else outputs))
    bad = [o for o in outputs if o not in ("image", "points")]
    if bad or not outputs:
        raise RenderError(f"outputs must be some of ('image', 'points'), not {outputs!r}")
    passes = tuple(passes)
    bad = [p for p in passes if p not in buffers.IMAGE_PASSES]
    if bad:
        raise RenderError(f"unknown image passes {bad}; expected some of {buffers.IMAGE_PASSES}")
    if threshold is None and s.use_threshold:
        threshold = s.threshold
    tasks = [_volume_task(ob, mode, threshold, depsgraph) for ob in objs]

    if view is not None:
        kwargs, camera_name = dict(view), "3D View"
    else:
        kwargs = camera_conv.camera_params_from_blender(scene, cam_obj.evaluated_get(depsgraph))
        camera_name = cam_obj.name
    if kwargs["width"] < 1 or kwargs["height"] < 1:
        raise RenderError(f"the render resolution is {kwargs['width']} x {kwargs['height']} px (percentage too small)")
    cam = cdray.Camera(**kwargs)
    if crop is not None:
        kwargs = camera_conv.crop_params(kwargs, crop, cam.effective_sensor_fit)
        cam = cdray.Camera(**kwargs)
    want = set()
    if "image" in outputs:
        want.update(passes)
        want.add("label")  # tells hits from misses in the data images
    if "points" in outputs:
        want.update(("position", "normal", "label", "depth"))
    if len(tasks) > 1:
        want.add("depth")  # compositing
    render_outputs = tuple(o for o in cdray.OUTPUTS if o in want)
    return RenderRequest(
        scene_name=scene.name,
        camera_name=camera_name,
        camera=cam,
        camera_kwargs=kwargs,
        volume_names=[o.name for o in objs],
        tasks=tasks,
        outputs=outputs,
        passes=passes,
        algorithm=algorithm,
        samples=samples,
        threads=threads,
        render_outputs=render_outputs,
    )


@dataclass
class BlenderOutputs:
    images: dict  # pass -> bpy.types.Image
    points: object | None  # the point-cloud Object


def write_outputs(request: RenderRequest, result: _job.JobResult) -> BlenderOutputs:
    """Write a finished job into Blender (main thread): float images and/or the point cloud.
    Sources that were touched but hold the same data get their new stamp."""
    scene = bpy.data.scenes.get(request.scene_name)
    cam_obj = bpy.data.objects.get(request.camera_name)
    if scene is None or cam_obj is None:
        raise RenderError(f"the {'scene' if scene is None else 'camera'} of this cast is gone")
    for name, opened in zip(request.volume_names, result.opened, strict=True):
        obj = bpy.data.objects.get(name)
        if opened.touched and obj is not None and obj.library is None and volumes.is_volume(obj):
            obj.cdray.stamp = opened.stamp.to_json()
    images, points = {}, None
    render = result.render
    if "image" in request.outputs:
        images = output.write_images(cam_obj, render, request.passes)
    if "points" in request.outputs:
        cloud = buffers.cloud_of(render, result.color, result.volume_index, result.camera)
        points = output.write_points(scene, cam_obj, cloud)
    return BlenderOutputs(images=images, points=points)


def summary(request: RenderRequest, result: _job.JobResult, outs: BlenderOutputs | None = None) -> str:
    parts = []
    if outs is not None and outs.images:
        parts.append(f"{len(outs.images)} images")
    if outs is not None and outs.points is not None:
        parts.append(f"{len(outs.points.data.points):,} points")
    cam = result.camera
    return (
        f"cdray: cast {cam.width} x {cam.height} px from {request.camera_name!r} "
        f"({', '.join(request.volume_names)}) in {result.seconds:.2f} s" + (f": {', '.join(parts)}" if parts else "")
    )


def run(request: RenderRequest, *, log=None, on_progress=None) -> tuple:
    """Run ``request`` to completion in this thread and write its outputs: (JobResult, BlenderOutputs).
    Raises the readers' and the core's errors (``core.source.SourceError``, ``cdray.io.VolumeError``
    are ValueErrors)."""
    result = request.job(log=log, on_progress=on_progress).run()
    return result, write_outputs(request, result)


def use_modal(context) -> bool:
    """Whether invoking the operator runs it modally (a worker thread, a timer, Esc to cancel):
    in a Blender with windows; in background mode it runs to completion at once."""
    return not bpy.app.background and getattr(context, "window", None) is not None


class ModalRender:
    """The modal side of a cast: a worker thread renders while the main thread, on each timer
    tick (``update``), shows the progress in the window manager's progress indicator and the
    status bar; when the worker is done it writes the outputs. ``cancel`` stops the worker
    (promptly: the render checks every ``progress_interval`` s) and writes nothing."""

    #: The cast that is running (one at a time), or None.
    active: ModalRender | None = None
    TIMER_STEP = 0.1

    def __init__(self, request: RenderRequest):
        self.request = request
        self.job = request.job()
        self.timer = None
        self.result = None
        self.outputs: BlenderOutputs | None = None
        self.error: str | None = None
        self._window = None
        self._progress = False

    def start(self, context) -> None:
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._progress = True
        self.job.start()
        self._window = getattr(context, "window", None)
        self.timer = wm.event_timer_add(self.TIMER_STEP, window=self._window)
        ModalRender.active = self
        self._status(context, "cdray: starting (Esc to cancel)")

    def _status(self, context, text) -> None:
        workspace = getattr(context, "workspace", None)
        if workspace is not None:
            workspace.status_text_set(text)

    def update(self, context) -> str:
        """One timer tick: "RUNNING", "FINISHED" (outputs written) or "FAILED" (``error`` says why)."""
        wm = context.window_manager
        wm.progress_update(int(100 * self.job.fraction))
        if not self.job.done:
            self._status(context, f"cdray: {self.job.message} (Esc to cancel)")
            return "RUNNING"
        self.job.wait()
        try:
            if self.job.error is not None:
                raise self.job.error
            self.result = self.job.result
            self.outputs = write_outputs(self.request, self.result)
            return "FINISHED"
        except _job.JobCancelled:
            self.error = "cancelled"
            return "FAILED"
        except (ValueError, OSError, MemoryError, RuntimeError) as exc:
            self.error = str(exc)
            return "FAILED"
        finally:
            self.end(context)

    def cancel(self, context, timeout: float = 10.0) -> bool:
        """Stop the worker and wait for it (True when it ended within ``timeout`` s); writes nothing."""
        self.job.cancel()
        ended = self.job.wait(timeout)
        self.end(context)
        return ended

    def end(self, context) -> None:
        wm = context.window_manager
        if self.timer is not None:
            wm.event_timer_remove(self.timer)
            self.timer = None
        if self._progress:
            wm.progress_end()
            self._progress = False
        self._status(context, None)
        if ModalRender.active is self:
            ModalRender.active = None
