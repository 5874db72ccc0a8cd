"""cdray's scripting API for bpy scripts: import a volume, cast from a camera, get the numpy
buffers and the Blender datablocks. The operators run the same code (``camera_render.gather_request`` ->
``core.job.RenderJob`` -> ``camera_render.write_outputs``), so a script gets what the buttons make.

Reach it as a submodule of the enabled extension; installed the usual way (the *user_default*
repository) that is::

    import bl_ext.user_default.cdray.api as cdray_api

or, whatever repository it came from::

    import addon_utils, importlib
    cdray_api = importlib.import_module(next(m.__name__ for m in addon_utils.modules()
                                             if m.__name__.rsplit(".", 1)[-1] == "cdray") + ".api")

Example (``blender -b scene.blend -P script.py``, or ``python`` with the ``bpy`` module)::

    obj = cdray_api.import_volume("/data/seg.nii.gz", unit_scale=0.001)
    res = cdray_api.cast_camera(mode="trilinear_center", outputs=("image", "points"), samples=2)
    res.render.depth        # (H, W) float32 numpy, row 0 = bottom (cdray.RenderResult)
    res.images["shaded"]    # bpy.types.Image "cdray <camera> shaded" (also depth, normal, label)
    res.points              # bpy.types.Object "cdray points <camera>" (PointCloud, world space)
    res.write_png("out.png")

``CastError`` (a ValueError) says why a cast cannot run (no camera, no volume, ...).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import bpy
import numpy as np

from . import camera_render, frame_change, volumes
from .core import buffers, importing, placement
from .core.frames import MIN_RENDER_FRAME, check_frames, parse_frames
from .core.frames import runs as frame_runs
from .core.job import JobCancelled

__all__ = [
    "CastError",
    "CastResult",
    "JobCancelled",
    "cast_camera",
    "cast_frames",
    "frame_path",
    "import_volume",
    "parse_frames",
    "render_frames",
    "linear_to_srgb",
    "volume_objects",
]

linear_to_srgb = buffers.linear_to_srgb

#: Why ``cast_camera`` cannot start (a ValueError; ``camera_render.RenderError`` under the name the
#: API has always used).
CastError = camera_render.RenderError


def volume_objects(scene=None) -> list:
    """The cdray volume objects of ``scene`` (default: every one in the file)."""
    return volumes.volume_objects(scene)


def import_volume(
    path,
    *,
    kind: str | None = None,
    unit_scale: float = placement.DEFAULT_UNIT_SCALE,
    context=None,
    progress=None,
    **options,
) -> bpy.types.Object:
    """Import a volume file or folder (TIFF slices, DICOM series, OME-Zarr) as a volume object,
    linked to the active collection and made active, exactly as *File > Import > Label Volume*
    does. ``kind``: None (guess), "labels" or "gray". ``options``: ``cdray.io.load``'s ``level``,
    ``max_bytes``, ``time``, ``channel``, ``label`` (OME-Zarr) and ``series`` (DICOM); what the
    reader chose (pyramid level and voxel size, the other series) and its warnings are in
    ``obj.cdray.import_notes``, one a line. ``progress(fraction, message)`` returning False
    cancels (``cdray.io.ReadCancelled``). Raises ``cdray.io.VolumeError`` (a ValueError) on a bad file."""
    context = context or bpy.context
    imported = importing.read_for_import(
        volumes.import_source(path), kind, unit_scale, options=options, progress=progress
    )
    return volumes.create_volume_object(context, imported)


@dataclass
class CastResult:
    """A finished camera_render. ``render``: the buffers (``cdray.RenderResult``: shaded, depth, position,
    normal, label as numpy arrays, row 0 = bottom; merged by depth when several volumes were
    cast, each one's own in ``renders``); ``camera``: the ``cdray.Camera`` used; ``images``:
    {pass: bpy Image}; ``points``: the point-cloud Object or None; ``cloud``: the points' arrays
    (``core.buffers.Cloud``) or None."""

    render: object
    renders: list
    camera: object
    camera_name: str
    volumes: list
    images: dict = field(default_factory=dict)
    points: object | None = None
    cloud: object | None = None
    seconds: float = 0.0

    def shaded_srgb(self) -> np.ndarray:
        """(H, W, 4) float straight RGBA, sRGB-encoded: the shaded image as a PNG shows it."""
        shaded = self.render.shaded
        if shaded is None:
            raise ValueError("this cast has no shaded image (outputs without 'image')")
        import cdray

        straight = cdray.unpremultiply(shaded)
        straight[..., :3] = linear_to_srgb(straight[..., :3])
        return straight.astype(np.float32)

    def write_png(self, path) -> str:
        """Write the shaded image as an 8-bit sRGB RGBA PNG (transparent where no surface)."""
        from cdray._png import write_png

        rgba = (np.clip(self.shaded_srgb(), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        return str(write_png(path, rgba))


def cast_camera(
    scene=None,
    camera=None,
    volume=None,
    *,
    mode=None,
    algorithm=None,
    samples=None,
    threshold=None,
    outputs=("image", "points"),
    passes=buffers.IMAGE_PASSES,
    threads=None,
    progress=None,
    log=None,
    frame=None,
) -> CastResult:
    """Cast from ``camera`` (an Object; default: the scene's active camera) of ``scene`` (default:
    the context's) into ``volume`` (an Object, a list of them, or None for the scene's cast
    setting, by default every visible volume) and write the outputs, as the *Cast from Camera*
    button does. Settings left None come from the scene's cast panel (``Scene.cdray_cast``):
    ``mode`` ("zero_order", "trilinear_center", "trilinear_vertex"), ``algorithm`` ("cd",
    "cd_tabulated", "cd_scaled", "fvt", "octree"), ``samples`` (n x n rays per pixel for the
    shaded image), ``threshold`` (gray volumes; default each volume's own). ``outputs``: a subset
    of ("image", "points"), or None for the panel's choice; ``passes``: the images to write.

    ``frame``: go to that frame first (``Scene.frame_set``: the animation and the markers' camera
    of that frame; the *Update on Frame Change* handlers stay out of it, this is the cast).

    ``progress(fraction, message)`` is called from this thread at each progress report of the
    render; returning False cancels (``JobCancelled`` is raised, nothing is written).
    ``log(line)`` gets a progress line per stage and about one a second.
    """
    if frame is not None:
        scene = scene or bpy.context.scene
        (frame,) = _frames((frame,))
        with frame_change.suppressed():
            scene.frame_set(frame)
    request = camera_render.gather_request(
        scene,
        camera,
        volume,
        mode=mode,
        algorithm=algorithm,
        samples=samples,
        threshold=threshold,
        outputs=outputs,
        passes=passes,
        threads=threads,
    )
    result, outs = camera_render.run(request, log=log, on_progress=progress)
    cloud = None
    if outs.points is not None:
        cloud = buffers.cloud_of(result.render, result.color, result.volume_index, result.camera)
    return CastResult(
        render=result.render,
        renders=result.renders,
        camera=result.camera,
        camera_name=request.camera_name,
        volumes=[bpy.data.objects[n] for n in request.volume_names],
        images=outs.images,
        points=outs.points,
        cloud=cloud,
        seconds=result.seconds,
    )


def _frames(frames) -> list[int]:
    """``frames`` (ints or a spec) checked against Blender's frame range (``CastError``)."""
    try:
        return parse_frames(frames) if isinstance(frames, str) else check_frames(frames)
    except (TypeError, ValueError) as exc:
        raise CastError(str(exc)) from None


def frame_path(pattern, frame: int, scene=None) -> str:
    """The file of ``frame`` for the output path ``pattern``, by Blender's own rule
    (``RenderSettings.frame_path``): the last run of ``#`` in the file name becomes the frame
    number padded to its length, and with no ``#`` four digits are appended; ``//`` is the
    .blend's folder. The extension is the pattern's own (``.png`` added when it has none)."""
    scene = scene or bpy.context.scene
    r = scene.render
    old = r.filepath, r.use_file_extension
    try:
        r.filepath, r.use_file_extension = os.fspath(pattern), False
        path = r.frame_path(frame=int(frame))
    finally:
        r.filepath, r.use_file_extension = old
    return path if os.path.splitext(path)[1] else path + ".png"


def cast_frames(frames, pattern, scene=None, *, log=None, **cast_kwargs) -> list[str]:
    """Cast the camera at each of ``frames`` (ints, or a spec such as "1-48") and write the shaded
    image of each as a PNG at ``frame_path(pattern, frame)``; returns the paths. Other keywords
    go to ``cast_camera`` (default outputs: the image only)."""
    scene = scene or bpy.context.scene
    frames = _frames(frames)
    cast_kwargs.setdefault("outputs", ("image",))
    written = []
    for f in frames:
        res = cast_camera(scene, frame=f, log=log, **cast_kwargs)
        written.append(res.write_png(frame_path(pattern, f, scene)))
        if log is not None:
            log(f"frame {f}: {written[-1]} ({res.seconds:.3f} s)")
    return written


#: Output formats chosen by the extension of a frames pattern (else the scene's format is kept).
_FORMATS = {".png": "PNG", ".exr": "OPEN_EXR", ".jpg": "JPEG", ".jpeg": "JPEG", ".tif": "TIFF", ".tiff": "TIFF"}


def render_frames(frames, pattern, scene=None, *, engine="CDRAY", update_on_frame_change=None) -> list[str]:
    """Render ``frames`` (ints or a spec) through Blender's render pipeline, as ``blender -b
    file.blend -s A -e B -a`` does for each run of consecutive frames, into ``pattern`` (``#``
    for the frame number; the format from its extension: .png, .exr, .jpg, .tif, else the
    scene's). ``engine``: the render engine ("CDRAY"; None keeps the scene's, e.g. Cycles);
    ``update_on_frame_change``: set the scene's *Update on Frame Change* (None: leave it).
    Colour management is the scene's, as for any render. Returns the files written. The scene's
    frame range, output path, format and engine are put back afterwards."""
    scene = scene or bpy.context.scene
    frames = _frames(frames)
    try:
        check_frames(frames, MIN_RENDER_FRAME)
    except ValueError as exc:  # (Scene.frame_start would clamp it: other frames rendered, under other names)
        raise CastError(
            f"{exc}: a render's frame range starts at {MIN_RENDER_FRAME} (cast_frames casts negative frames)"
        ) from None
    r, s = scene.render, scene.cdray_cast
    saved = (scene.frame_start, scene.frame_end, scene.frame_step, r.filepath, r.engine, s.update_on_frame_change)
    fmt = _FORMATS.get(os.path.splitext(os.fspath(pattern))[1].lower())
    saved_format = r.image_settings.file_format
    try:
        if engine is not None:
            r.engine = engine
        if update_on_frame_change is not None:
            s.update_on_frame_change = bool(update_on_frame_change)
        if fmt is not None and r.image_settings.file_format != fmt:
            r.image_settings.file_format = fmt
        r.filepath = os.fspath(pattern)
        scene.frame_step = 1
        for first, last in frame_runs(frames):
            scene.frame_start, scene.frame_end = first, last
            if bpy.ops.render.render(animation=True, scene=scene.name) != {"FINISHED"}:
                raise RuntimeError(f"rendering frames {first}-{last} did not finish")
        written = [r.frame_path(frame=f) for f in frames]
    finally:
        scene.frame_start, scene.frame_end, scene.frame_step, r.filepath, r.engine = saved[:5]
        s.update_on_frame_change = saved[5]
        if r.image_settings.file_format != saved_format:
            r.image_settings.file_format = saved_format
    missing = [p for p in written if not os.path.isfile(p)]
    if missing:
        raise RuntimeError(f"the render wrote no {missing[0]} ({len(missing)} of {len(written)} frames missing)")
    return written
