"""Volume objects in Blender: making them from an import, reading their data back, reloading.

This is the add-on's one door to a volume's data for everything that runs inside Blender::

    from . import volumes
    if volumes.is_volume(obj):
        vol = volumes.load_volume(obj)      # cdray.io.LabelVolume, from the cache or read again
        samples, kwargs = volumes.scene_inputs(obj)   # affine = matrix_world (local = index space),
        scene = cdray.Scene(samples, **kwargs)        # visible labels or the gray threshold

``load_volume`` raises ``core.source.SourceMissing`` / ``SourceChanged`` / ``cdray.io.VolumeError``
with messages meant for ``Operator.report``.
"""

import json
import os

import bpy
import numpy as np
from mathutils import Matrix

from .core import cache, importing, labels, paths, placement, source, stamp

_KIND_TO_IO = {"LABELS": "labels", "GRAY": "gray"}
_IO_TO_KIND = {v: k for k, v in _KIND_TO_IO.items()}
_INT_MAX = 2**31 - 1


def is_volume(obj) -> bool:
    return obj is not None and getattr(obj, "cdray", None) is not None and obj.cdray.is_volume


def volume_objects(scene=None) -> list:
    objects = bpy.data.objects if scene is None else scene.objects
    return [ob for ob in objects if is_volume(ob)]


def io_kind(obj) -> str:
    """ "labels" or "gray": how the object's source is read."""
    return _KIND_TO_IO[obj.cdray.kind]


def blend_filepath(obj) -> str:
    """The .blend the object's stored path is relative to: its library's, or the open file's."""
    if obj.library is not None:
        return bpy.path.abspath(obj.library.filepath)
    return bpy.data.filepath


def recorded_stamp(obj) -> "stamp.SourceStamp | None":
    return stamp.SourceStamp.from_json(obj.cdray.stamp)


def source_path(obj) -> str:
    """Absolute path of the object's source (``SourceMissing`` if it cannot be resolved)."""
    return source.resolve(obj.cdray.filepath, blend_filepath(obj), owner=obj.name)


def source_status(obj) -> "stamp.SourceStatus":
    """Cheap (``os.stat``) status of the object's source, for the UI."""
    try:
        path = source_path(obj)
    except source.SourceMissing as exc:
        return stamp.SourceStatus(stamp.MISSING, str(exc))
    return stamp.check(path, recorded_stamp(obj))


def load_volume(obj, *, accept_changes=False):
    """The object's volume (``cdray.io.LabelVolume``), from the cache or read again from its source."""
    opened = source.open_source(
        obj.cdray.filepath,
        blend_filepath(obj),
        io_kind(obj),
        recorded_stamp(obj),
        accept_changes=accept_changes,
        owner=obj.name,
    )
    if opened.touched and obj.library is None:
        obj.cdray.stamp = opened.stamp.to_json()  # same data, new mtime: remember it
    return opened.volume


def scene_inputs(obj, *, depsgraph=None):
    """``(samples, kwargs)`` for ``cdray.Scene(samples, **kwargs)`` so that hits come out in Blender
    world coordinates where the object is drawn: ``affine`` is the (evaluated, if a depsgraph is
    given) object's matrix_world, plus the visible labels or the threshold."""
    vol = load_volume(obj)
    ob = obj.evaluated_get(depsgraph) if depsgraph is not None else obj
    kwargs = {"affine": np.array(ob.matrix_world, dtype=np.float64)}
    if obj.cdray.kind == "GRAY":
        kwargs["threshold"] = float(obj.cdray.threshold)
    else:
        kwargs["labels"] = visible_labels(obj)
    return vol.data, kwargs


def visible_labels(obj) -> list:
    return [item.label_id for item in obj.cdray.labels if item.visible]


def label_colors(obj) -> dict:
    """{label id: (r, g, b)} as shown in the label list (display values, 0..1)."""
    return {item.label_id: tuple(item.color) for item in obj.cdray.labels}


def label_rows(obj) -> list:
    return [
        labels.LabelRow(item.label_id, item.name, item.count, tuple(item.color), item.visible)
        for item in obj.cdray.labels
    ]


def _write_rows(props, rows) -> None:
    props.labels.clear()
    for row in rows:
        item = props.labels.add()
        item.label_id = row.id
        item.name = row.name
        item.count = min(row.count, _INT_MAX)
        item.color = row.color
        item.visible = row.visible
    props.active_label = min(props.active_label, max(0, len(rows) - 1))


def _write_volume_info(props, vol, rows, otsu, value_range) -> None:
    props.kind = _IO_TO_KIND[vol.kind]
    props.file_format = vol.format
    props.shape = vol.shape
    props.dtype = str(vol.data.dtype)
    props.affine = json.dumps(np.asarray(vol.affine, dtype=np.float64).tolist())
    props.value_min, props.value_max = value_range
    _write_rows(props, rows)
    if otsu is not None:
        props.otsu = otsu


def set_box(mesh, shape) -> None:
    """Make ``mesh`` the wireframe box of the voxel cubes of a volume of ``shape`` (local = index space)."""
    mesh.clear_geometry()
    mesh.from_pydata(placement.box_corners(shape).tolist(), placement.BOX_EDGES, [])
    mesh.update()


def import_source(path) -> str:
    """The file or folder an import of ``path`` reads: a Blender-relative ``//`` path is taken from
    the open .blend's folder (``cdray.io.VolumeError`` when the .blend is not saved); other paths as given."""
    path = os.fspath(path)
    if not paths.is_relative(path):
        return path
    try:
        return paths.resolve(path, bpy.data.filepath)
    except ValueError as exc:
        raise importing.volume_error(path, str(exc).replace(repr(path) + " is", "it is")) from None


def create_volume_object(context, imported) -> "bpy.types.Object":
    """A new volume object for an ``core.importing.ImportedVolume``, linked to the active collection,
    selected and active. On any failure nothing is left behind."""
    mesh = bpy.data.meshes.new(imported.name)
    obj = None
    try:
        set_box(mesh, imported.volume.shape)
        obj = bpy.data.objects.new(imported.name, mesh)
        obj.display_type = "WIRE"  # (an edges-only box: no engine draws it; the CDRAY engine renders the volume)
        obj.matrix_world = Matrix(imported.matrix_world.tolist())
        # (matrix_basis is rebuilt from location, rotation and scale: what every evaluation will give)
        problem = placement.matrix_problem(imported.matrix_world, np.array(obj.matrix_basis))
        if problem:
            raise importing.volume_error(imported.path, problem)
        props = obj.cdray
        props.is_volume = True
        props.filepath = paths.stored_path(
            imported.path, bpy.data.filepath, context.preferences.filepaths.use_relative_paths
        )
        props.unit_scale = imported.unit_scale
        props.stamp = imported.stamp.to_json()
        props.import_notes = "\n".join(imported.notes + [f"warning: {w}" for w in imported.warnings])
        _write_volume_info(props, imported.volume, imported.rows, imported.otsu, imported.value_range)
        if imported.otsu is not None:
            props.threshold = imported.otsu
        collection = context.collection or context.scene.collection
        collection.objects.link(obj)
    except BaseException:
        if obj is not None:
            bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(mesh)
        raise
    cache.CACHE.put(
        imported.path,
        imported.kind,
        imported.volume,
        stamp.Signature(imported.stamp.size, imported.stamp.mtime_ns, imported.stamp.files),
        imported.stamp.data_hash,
        imported.stamp.options,
    )
    view_layer = context.view_layer
    if view_layer is not None:
        for other in view_layer.objects.selected:
            other.select_set(False)
        try:
            view_layer.objects.active = obj
            obj.select_set(True)
        except RuntimeError:  # the collection is excluded from the view layer: nothing to select
            pass
    return obj


def remove_volume_object(obj) -> None:
    """Remove a volume object made by ``create_volume_object`` (its box mesh with it, when unused) and
    its cache entry."""
    mesh = obj.data
    try:
        cache.CACHE.discard(source_path(obj), io_kind(obj))
    except source.SourceMissing:
        pass
    bpy.data.objects.remove(obj)
    if mesh is not None and mesh.users == 0:
        bpy.data.meshes.remove(mesh)


def reload_volume(obj) -> tuple:
    """Read the object's source again (never from the cache), accepting changed contents: shape,
    label table (keeping the artist's names, colours and visibility for labels still present),
    statistics and stamp are updated; the object's transform is kept. Returns (changed, message): whether the contents
    differ from those recorded, and a message saying what happened."""
    if obj.library is not None:
        raise source.SourceError(f"{obj.name}: linked from a library; reload it in its own file")
    props = obj.cdray
    old_shape = tuple(props.shape)
    old_affine = props.affine
    cache.CACHE.discard(source_path(obj), io_kind(obj))  # read the files again, whatever the signature says
    opened = source.open_source(
        props.filepath, blend_filepath(obj), io_kind(obj), recorded_stamp(obj), accept_changes=True, owner=obj.name
    )
    vol = opened.volume
    rows = labels.merge(label_rows(obj), labels.rows_of(vol))
    from .core.importing import value_range

    otsu = float(vol.otsu_threshold()) if vol.kind == "gray" else None
    _write_volume_info(props, vol, rows, otsu, value_range(vol.data))
    props.stamp = opened.stamp.to_json()
    notes = []
    if vol.shape != old_shape:
        if isinstance(obj.data, bpy.types.Mesh) and obj.data.library is None:
            set_box(obj.data, vol.shape)
        notes.append(f"shape {' x '.join(map(str, old_shape))} -> {' x '.join(map(str, vol.shape))}")
    if old_affine and props.affine != old_affine:
        notes.append("the file's placement changed (the object's transform is kept)")
    if opened.changed:
        return True, f"{obj.name}: reloaded changed data from {opened.entry.path}" + (
            f" ({'; '.join(notes)})" if notes else ""
        )
    return False, f"{obj.name}: reloaded {opened.entry.path} (unchanged)"
