"""File > Import > Label Volume in Blender: every format, placement, labels, gray levels, bad files."""

from __future__ import annotations

import gzip
import os

import numpy as np
import pytest
from addon_helpers import (
    diagonal_affine,
    gray_phantom,
    label_phantom,
    oblique_affine,
    write_all_formats,
    write_npy,
    write_npz,
    write_nrrd,
)

pytestmark = pytest.mark.bpy

CASES = [
    "nrrd_gzip",
    "nrrd_raw",
    "nhdr_pattern",
    "nii",
    "nii_gz",
    "mha",
    "mhd_raw",
    "mhd_zlib",
    "tif",
    "tif_folder",
    "npy",
    "npz",
]
F32 = 2e-7  # float32 matrix_world: relative error of its entries


@pytest.fixture(scope="module")
def label_files(tmp_path_factory):
    return write_all_formats(tmp_path_factory.mktemp("labels"), label_phantom(), oblique_affine())


def counts(bpy):
    return len(bpy.data.objects), len(bpy.data.meshes), len(bpy.context.scene.objects)


def import_path(bpy, path, **kw):
    if os.path.isdir(path):
        return bpy.ops.cdray.import_volume(directory=str(path), use_folder=True, **kw)
    return bpy.ops.cdray.import_volume(filepath=str(path), **kw)


def check_placement(obj, matrix, shape):
    """matrix_world equals ``matrix`` (to float32), and the box is the voxel cubes in local = index space."""
    m = np.array(obj.matrix_world)
    np.testing.assert_allclose(m, matrix, rtol=0, atol=F32 * max(1.0, np.abs(matrix).max()))
    from mathutils import Vector

    rng = np.random.default_rng(0)
    for ijk in rng.integers(0, shape, size=(5, 3)):
        world = obj.matrix_world @ Vector([float(v) for v in ijk])
        want = matrix[:3, :3] @ ijk + matrix[:3, 3]
        np.testing.assert_allclose(np.array(world), want, rtol=0, atol=1e-5 * max(1.0, np.abs(want).max()))
    corners = np.array([v.co for v in obj.data.vertices])
    np.testing.assert_array_equal(corners.min(axis=0), [-0.5, -0.5, -0.5])
    np.testing.assert_array_equal(corners.max(axis=0), np.array(shape) - 0.5)
    assert len(obj.data.edges) == 12 and len(obj.data.polygons) == 0


@pytest.mark.parametrize("case", CASES)
def test_import_each_format(bpy, scene, addon, label_files, case):
    path, affine = label_files[case]
    data = label_phantom()
    before = counts(bpy)
    assert import_path(bpy, path, unit_scale=0.01) == {"FINISHED"}
    assert counts(bpy) == tuple(n + 1 for n in before)
    obj = bpy.context.active_object
    assert obj.select_get() and obj.cdray.is_volume
    props = obj.cdray
    assert tuple(props.shape) == data.shape and props.dtype == str(data.dtype) and props.kind == "LABELS"
    assert props.filepath == str(path)  # unsaved .blend: absolute
    assert obj.display_type == "WIRE" and not obj.hide_render  # (edges only: the CDRAY engine renders it)
    check_placement(obj, np.diag([0.01, 0.01, 0.01, 1.0]) @ affine, data.shape)
    values, n = np.unique(data, return_counts=True)
    assert [(it.label_id, it.count, it.visible) for it in props.labels] == [
        (int(v), int(c), True) for v, c in zip(values, n, strict=True) if v
    ]
    assert [it.name for it in props.labels] == [f"label {int(v)}" for v in values if v]
    vol = addon.volumes.load_volume(obj)
    assert addon.core.cache.CACHE.loads == 0  # served from what the import read
    np.testing.assert_array_equal(vol.data, data)
    assert addon.volumes.source_status(obj).ok


def test_import_labels_with_names_and_colors(bpy, scene, addon, tmp_path):
    names = {1: "liver", 2: "kidney", 7: "bone", 9: "vessel"}
    colors = {1: (1.0, 0.0, 0.0), 2: (0.0, 1.0, 0.0), 7: (0.9, 0.9, 0.8), 9: (0.0, 0.0, 1.0)}
    path, affine = write_npz(tmp_path / "named.npz", label_phantom(), oblique_affine(), names, colors)
    assert bpy.ops.cdray.import_volume(filepath=str(path)) == {"FINISHED"}
    props = bpy.context.active_object.cdray
    assert {it.label_id: it.name for it in props.labels} == names
    for it in props.labels:
        np.testing.assert_allclose(tuple(it.color), colors[it.label_id], atol=1e-6)
    assert addon.volumes.visible_labels(bpy.context.active_object) == [1, 2, 7, 9]
    # default scale 0.001: file millimetres become metres
    check_placement(bpy.context.active_object, np.diag([1e-3, 1e-3, 1e-3, 1.0]) @ affine, label_phantom().shape)


def test_label_visibility_operator(bpy, scene, addon, label_files):
    import_path(bpy, label_files["npy"][0])
    obj = bpy.context.active_object
    ids = [it.label_id for it in obj.cdray.labels]
    obj.cdray.active_label = 2
    bpy.ops.cdray.label_visibility(action="ISOLATE")
    assert addon.volumes.visible_labels(obj) == [ids[2]]
    bpy.ops.cdray.label_visibility(action="INVERT")
    assert addon.volumes.visible_labels(obj) == [i for i in ids if i != ids[2]]
    bpy.ops.cdray.label_visibility(action="HIDE_ALL")
    assert addon.volumes.visible_labels(obj) == []
    bpy.ops.cdray.label_visibility(action="SHOW_ALL")
    assert addon.volumes.visible_labels(obj) == ids
    obj.cdray.active_label = len(ids)  # (a script's value: no row) hid every label
    with pytest.raises(RuntimeError, match="No active label to isolate"):
        bpy.ops.cdray.label_visibility(action="ISOLATE")
    assert addon.volumes.visible_labels(obj) == ids


def test_import_gray_threshold_defaults_to_otsu(bpy, scene, addon, tmp_path):
    import cdray.io

    data = gray_phantom()
    path, affine = write_all_formats(tmp_path, data, diagonal_affine(origin=(5.0, -3.0, 2.0)))["nrrd_gzip"]
    assert bpy.ops.cdray.import_volume(filepath=str(path)) == {"FINISHED"}
    obj = bpy.context.active_object
    props = obj.cdray
    otsu = cdray.io.otsu_threshold(data)
    assert props.kind == "GRAY" and len(props.labels) == 0
    assert props.threshold == pytest.approx(otsu, rel=1e-6) and props.otsu == pytest.approx(otsu, rel=1e-6)
    assert 1200 < props.threshold < 2600  # between background (800) and ball (3000)
    assert (props.value_min, props.value_max) == (float(data.min()), float(data.max()))
    check_placement(obj, np.diag([1e-3, 1e-3, 1e-3, 1.0]) @ affine, data.shape)
    props.threshold = 10.0
    assert bpy.ops.cdray.threshold_otsu() == {"FINISHED"}
    assert props.threshold == pytest.approx(otsu, rel=1e-6)


def test_import_kind_can_be_forced(bpy, scene, addon, label_files):
    import_path(bpy, label_files["npy"][0], kind="GRAY")
    props = bpy.context.active_object.cdray
    assert props.kind == "GRAY" and len(props.labels) == 0 and 0 < props.threshold <= 9
    data = gray_phantom(dtype=np.uint8)  # would be guessed gray
    path = write_npy(label_files["npy"][0].parent / "grayish.npy", (data > 100).astype(np.uint8) * 3)[0]
    import_path(bpy, path, kind="LABELS")
    assert [it.label_id for it in bpy.context.active_object.cdray.labels] == [3]


def test_import_several_files_at_once(bpy, scene, addon, label_files):
    folder = label_files["nii"][0].parent
    names = [label_files[c][0].name for c in ("nii", "mha", "npz")]
    before = counts(bpy)
    assert bpy.ops.cdray.import_volume(directory=str(folder), files=[{"name": n} for n in names]) == {"FINISHED"}
    assert counts(bpy) == tuple(n + 3 for n in before)
    assert sorted(o.cdray.filepath for o in bpy.data.objects) == sorted(str(folder / n) for n in names)


def test_relative_path_when_blend_is_saved(bpy, scene, addon, label_files, tmp_path):
    assert bpy.context.preferences.filepaths.use_relative_paths  # Blender's default
    (tmp_path / "shots").mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shots" / "a.blend"))
    path = label_files["nii_gz"][0]
    import_path(bpy, path)
    stored = bpy.context.active_object.cdray.filepath
    assert stored.startswith("//") and os.path.normpath(bpy.path.abspath(stored)) == str(path)  # as Blender reads it
    prefs = bpy.context.preferences.filepaths
    prefs.use_relative_paths = False
    try:
        import_path(bpy, path)
        assert bpy.context.active_object.cdray.filepath == str(path)
    finally:
        prefs.use_relative_paths = True


# --- bad files --------------------------------------------------------------------------------


def bad_files(folder):
    folder.mkdir(parents=True, exist_ok=True)
    ok, _ = write_nrrd(folder / "ok_raw.nrrd", label_phantom(), np.eye(4), encoding="raw")
    (folder / "truncated.nrrd").write_bytes(ok.read_bytes()[:-100])
    (folder / "garbage.nii.gz").write_bytes(gzip.compress(np.random.default_rng(1).bytes(400)))
    (folder / "wrong_header.mhd").write_text(
        "NDims = 3\nDimSize = 4 4\nElementType = MET_UCHAR\nElementDataFile = x.raw\n"
    )
    np.save(folder / "complex.npy", np.zeros((4, 4, 4), np.complex64))
    np.save(folder / "flat.npy", np.zeros((8, 8), np.uint8))
    np.save(folder / "four_d.npy", np.zeros((4, 4, 4, 3), np.uint8))
    (folder / "absurd.nrrd").write_bytes(
        b"NRRD0004\ndimension: 3\ntype: uchar\nsizes: 100000 100000 100000\nencoding: raw\n\n" + b"\0" * 100
    )
    (folder / "empty.mha").write_bytes(b"")
    (folder / "not_a.tif").write_bytes(b"hello")
    (folder / "notes.txt").write_text("not a volume")
    return {
        "truncated.nrrd": "truncated",
        "garbage.nii.gz": "NIfTI",
        "wrong_header.mhd": "DimSize",
        "complex.npy": "unsupported data type complex64",
        "flat.npy": "2-D",
        "four_d.npy": "4-D",
        "absurd.nrrd": "more than the limit",
        "empty.mha": "not a MetaImage header",
        "not_a.tif": "TIFF",
        "notes.txt": "unknown file type",
        "missing.nrrd": "no such file",
    }


@pytest.fixture(scope="module")
def bad(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad")
    return folder, bad_files(folder)


@pytest.mark.parametrize(
    "name",
    [
        "truncated.nrrd",
        "garbage.nii.gz",
        "wrong_header.mhd",
        "complex.npy",
        "flat.npy",
        "four_d.npy",
        "absurd.nrrd",
        "empty.mha",
        "not_a.tif",
        "notes.txt",
        "missing.nrrd",
    ],
)
def test_bad_file_is_an_error_and_changes_nothing(bpy, scene, addon, bad, name):
    folder, problems = bad
    before = counts(bpy)
    with pytest.raises(RuntimeError) as err:
        bpy.ops.cdray.import_volume(filepath=str(folder / name))
    message = str(err.value)
    assert name in message and problems[name] in message, message
    assert counts(bpy) == before
    assert len(addon.core.cache.CACHE) == 0


def test_one_bad_file_among_several_imports_none(bpy, scene, addon, bad, label_files):
    folder, _ = bad
    good = label_files["nii"][0]
    if not (folder / "good.nii").exists():
        os.link(good, folder / "good.nii")
    before = counts(bpy)
    with pytest.raises(RuntimeError, match="flat.npy"):
        bpy.ops.cdray.import_volume(directory=str(folder), files=[{"name": "good.nii"}, {"name": "flat.npy"}])
    assert counts(bpy) == before


def test_failure_while_creating_the_object_leaves_nothing(bpy, scene, addon, label_files, monkeypatch):
    def broken(*args, **kw):
        raise RuntimeError("simulated failure after the mesh and object exist")

    monkeypatch.setattr(addon.volumes, "_write_volume_info", broken)
    before = counts(bpy)
    with pytest.raises(RuntimeError, match="simulated failure"):
        bpy.ops.cdray.import_volume(filepath=str(label_files["npy"][0]))
    assert counts(bpy) == before
    assert len(addon.core.cache.CACHE) == 0


@pytest.mark.parametrize("spacing", [1e20, 1e-30])
def test_placement_blender_cannot_hold_is_an_error(bpy, scene, addon, tmp_path, label_files, spacing):
    """Voxel sizes whose matrix_world overflows (inf) or underflows (0) Blender's single-precision
    transform were imported with that broken matrix; now nothing is imported and the error says why,
    also when other files of the same import are fine."""
    path, _ = write_nrrd(tmp_path / "far.nrrd", label_phantom(), diagonal_affine((spacing,) * 3))
    before = counts(bpy)
    with pytest.raises(RuntimeError, match="far.nrrd: Blender's object transform .single precision."):
        bpy.ops.cdray.import_volume(filepath=str(path), unit_scale=1.0)
    assert counts(bpy) == before
    good = label_files["nii"][0]
    os.link(good, tmp_path / "good.nii")
    with pytest.raises(RuntimeError, match="single precision"):
        bpy.ops.cdray.import_volume(
            directory=str(tmp_path), files=[{"name": "good.nii"}, {"name": "far.nrrd"}], unit_scale=1.0
        )
    assert counts(bpy) == before
    assert len(addon.core.cache.CACHE) == 0
    with pytest.raises(ValueError, match="single precision"):
        addon.api.import_volume(path, unit_scale=1.0)
    assert counts(bpy) == before


def test_sheared_affine_is_imported_with_a_warning(bpy, scene, addon, tmp_path):
    """A sheared affine (its shear is dropped by Blender's object transform) said nothing."""
    from addon_helpers import write_nifti

    sheared = np.array([[1.0, 0.5, 0, 3], [0, 1.0, 0, 2], [0, 0.3, 2.0, 1], [0, 0, 0, 1]])
    path, _ = write_nifti(tmp_path / "tilted.nii.gz", label_phantom(), sheared)
    assert bpy.ops.cdray.import_volume(filepath=str(path), unit_scale=1.0) == {"FINISHED"}
    notes = bpy.context.active_object.cdray.import_notes
    assert "warning:" in notes and "degrees from perpendicular" in notes, notes
    path, _ = write_nifti(tmp_path / "straight.nii.gz", label_phantom(), oblique_affine())
    assert bpy.ops.cdray.import_volume(filepath=str(path), unit_scale=1.0) == {"FINISHED"}
    assert "perpendicular" not in bpy.context.active_object.cdray.import_notes


# (Blender warns that the operator's filepath property has no "//" support: the operator resolves it)
@pytest.mark.filterwarnings("ignore:CDRAY_OT_import_volume.filepath:RuntimeWarning")
def test_blender_relative_import_path(bpy, scene, addon, tmp_path, label_files):
    """``//name`` (Blender's relative paths) was read as the absolute path ``//name``: 'no such
    file' next to a saved .blend, and a puzzling one in an unsaved file."""
    os.link(label_files["nii"][0], tmp_path / "beside.nii")
    before = counts(bpy)
    with pytest.raises(ValueError, match="//beside.nii: it is relative to the .blend file, which is not saved"):
        addon.api.import_volume("//beside.nii")
    with pytest.raises(RuntimeError, match="which is not saved"):
        bpy.ops.cdray.import_volume(filepath="//beside.nii")
    assert counts(bpy) == before
    assert bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend")) == {"FINISHED"}
    obj = addon.api.import_volume("//beside.nii")
    assert obj.cdray.filepath == "//beside.nii" and len(obj.cdray.labels) == 4
    assert bpy.ops.cdray.import_volume(filepath="//beside.nii") == {"FINISHED"}
    assert bpy.context.active_object.cdray.filepath == "//beside.nii"
