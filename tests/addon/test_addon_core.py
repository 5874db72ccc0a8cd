"""The add-on's bpy-free logic (addon/core): paths, source stamps, cache, placement, labels,
reading for import and opening a stored source. No Blender needed."""

from __future__ import annotations

import os
import threading
import time

import numpy as np
import pytest
from addon_helpers import diagonal_affine, gray_phantom, label_phantom, oblique_affine, write_all_formats, write_npy

# --- paths ----------------------------------------------------------------------------------


def test_stored_path_relative_to_saved_blend(core, tmp_path):
    paths = core.paths
    blend = tmp_path / "scenes" / "shot.blend"
    src = tmp_path / "data" / "ct.nii.gz"
    stored = paths.stored_path(src, blend, relative=True)
    assert stored == "//../data/ct.nii.gz"
    assert paths.resolve(stored, blend) == str(src)
    assert paths.stored_path(src, blend, relative=False) == str(src)
    assert paths.stored_path(src, "", relative=True) == str(src)  # unsaved .blend: absolute


def test_resolve_relative_needs_a_saved_blend(core):
    with pytest.raises(ValueError, match="not saved"):
        core.paths.resolve("//data/x.nrrd", "")
    with pytest.raises(ValueError, match="no source path"):
        core.paths.resolve("", "/x/y.blend")


def test_remap_keeps_naming_the_same_file(core, tmp_path):
    paths = core.paths
    rng = np.random.default_rng(5)
    dirs = [tmp_path / "a", tmp_path / "a" / "b", tmp_path / "c" / "d" / "e", tmp_path]
    for _ in range(40):
        old = dirs[rng.integers(len(dirs))] / "old.blend"
        new = dirs[rng.integers(len(dirs))] / "new.blend"
        src = dirs[rng.integers(len(dirs))] / "vol.nrrd"
        for relative in (True, False):
            stored = paths.stored_path(src, old, relative)
            moved = paths.remap(stored, old, new, make_relative=True)
            assert paths.is_relative(moved) == relative
            assert paths.resolve(moved, new) == str(src)


def test_remap_first_save_makes_relative_only_when_asked(core, tmp_path):
    src = str(tmp_path / "data" / "v.npz")
    new = tmp_path / "v.blend"
    assert core.paths.remap(src, "", new, make_relative=True) == "//data/v.npz"
    assert core.paths.remap(src, "", new, make_relative=False) == src
    assert core.paths.remap(src, tmp_path / "x" / "old.blend", new, make_relative=True) == src


# --- stamps ---------------------------------------------------------------------------------


def test_stem_and_source_files(core, tmp_path):
    stamp = core.stamp
    assert stamp.stem("ct.nii.gz") == "ct"
    assert stamp.stem("quarter.nhdr") == "quarter"
    assert stamp.stem("a.b.nrrd") == "a.b"
    assert stamp.stem("seg.seg.nrrd") == "seg"
    for name in ("quarter.nhdr", "quarter.1", "quarter.2", "quarter.blend", "quarterly.raw", "other.raw"):
        (tmp_path / name).write_bytes(b"x")
    got = [os.path.basename(p) for p in stamp.source_files(str(tmp_path / "quarter.nhdr"))]
    assert got == ["quarter.1", "quarter.2", "quarter.nhdr"]
    folder = tmp_path / "tifs"
    folder.mkdir()
    for name in ("b.TIF", "a.tif", "notes.txt"):
        (folder / name).write_bytes(b"x")
    assert [os.path.basename(p) for p in stamp.source_files(str(folder))] == ["a.tif", "b.TIF"]
    assert stamp.source_files(str(tmp_path / "nope.nrrd")) == []


def test_check_reports_ok_modified_missing(core, tmp_path):
    stamp = core.stamp
    header, raw = tmp_path / "v.mhd", tmp_path / "v.raw"
    header.write_text("header")
    raw.write_bytes(b"\0" * 100)
    sig = stamp.signature(str(header))
    assert sig.files == 2 and sig.size == len("header") + 100
    rec = stamp.SourceStamp(sig.size, sig.mtime_ns, sig.files, "h")
    assert stamp.check(str(header), rec).code == stamp.OK
    assert stamp.check(str(header), None).code == stamp.UNKNOWN
    raw.write_bytes(b"\0" * 101)  # the detached data changes, the header does not
    status = stamp.check(str(header), rec)
    assert status.code == stamp.MODIFIED and "size 106 -> 107" in status.message
    os.utime(raw, ns=(sig.mtime_ns + 10**9, sig.mtime_ns + 10**9))
    raw.write_bytes(b"\0" * 100)
    os.utime(raw, ns=(sig.mtime_ns + 10**9, sig.mtime_ns + 10**9))
    status = stamp.check(str(header), rec)  # same size, new mtime (a checkout): ok, verified on read
    assert status.code == stamp.TOUCHED and status.ok and "modification time" in status.message
    header.unlink()
    raw.unlink()
    status = stamp.check(str(header), rec)
    assert status.code == stamp.MISSING and str(header) in status.message


def test_data_hash_is_content_not_layout(core):
    from functools import partial

    v = label_phantom()
    a = oblique_affine()
    v2 = core.stamp.data_hash(v, a)
    assert core.stamp.data_hash(np.asfortranarray(v), a) != v2  # version 2: in memory order, with the order
    assert core.stamp.data_hash(np.asfortranarray(v), a) == core.stamp.data_hash(
        np.asfortranarray(v).copy(order="F"), a
    )
    assert core.stamp.data_hash(v[::2], a) == core.stamp.data_hash(np.ascontiguousarray(v[::2]), a)
    h = partial(core.stamp.data_hash, version=1)  # version 1 (older stamps): C order whatever the layout
    ref = h(v, a)
    assert h(np.asfortranarray(v), a) == ref
    assert h(v.copy(), a.copy()) == ref
    w = v.copy()
    w[5, 5, 5] ^= 1
    assert h(w, a) != ref
    assert h(v, a + 1e-9) != ref
    assert h(v.astype(np.uint16), a) != ref
    assert h(v.reshape(v.shape[1], v.shape[0], v.shape[2]), a) != ref


def test_stamp_json_roundtrip(core):
    s = core.stamp.SourceStamp(123, 1700000000123456789, 3, "abc", {"level": 2}, 2)
    back = core.stamp.SourceStamp.from_json(s.to_json())
    assert back == s and back.options == {"level": 2} and back.hash_version == 2
    old = core.stamp.SourceStamp.from_json('{"size": 1, "mtime_ns": 2, "files": 1, "data_hash": "x"}')
    assert old.hash_version == 1 and old.options == {}  # a stamp written before: version 1 digest
    assert core.stamp.SourceStamp.from_json("") is None
    assert core.stamp.SourceStamp.from_json('{"size": 1}') is None


# --- cache ----------------------------------------------------------------------------------


def test_cache_reads_once_and_again_after_a_change(core, tmp_path):
    cache = core.cache.VolumeCache()
    path = str(write_npy(tmp_path / "v.npy", label_phantom())[0])
    e1 = cache.get(path, "labels")
    e2 = cache.get(path, "labels")
    assert e1 is e2 and cache.loads == 1
    cache.get(path, "gray")
    assert cache.loads == 2  # another kind is another entry
    assert cache.get(path, "labels", {"level": 0}) is not e1 and cache.loads == 3  # other read options too
    old_hash = e1.data_hash  # e1's samples are a memory map of the file: hash them before it is rewritten
    v = label_phantom()
    v[0, 0, 0] = 3
    np.save(path, v)
    os.utime(path, ns=(time.time_ns() + 10**9,) * 2)  # in case the clock did not tick
    e3 = cache.get(path, "labels")
    assert e3 is not e1 and cache.loads == 4 and e3.volume.data[0, 0, 0] == 3
    assert e3.data_hash != old_hash
    cache.discard(path)
    assert len(cache) == 0


def test_cache_drops_least_recently_used_past_its_budget(core, tmp_path):
    class Vol:
        def __init__(self, n):
            self.data = np.zeros(n, np.uint8)
            self.affine = np.eye(4)

    cache = core.cache.VolumeCache(max_bytes=250, loader=lambda path, kind, options: Vol(100))
    files = []
    for n in range(4):
        f = tmp_path / f"{n}.npy"
        f.write_bytes(b"x")
        files.append(str(f))
    for f in files[:2]:
        cache.get(f, "labels")
    cache.get(files[0], "labels")  # 0 is now the most recent
    cache.get(files[2], "labels")  # over budget: 1 goes
    assert (files[1], "labels") not in cache and (files[0], "labels") in cache and len(cache) == 2
    big = core.cache.VolumeCache(max_bytes=10, loader=lambda path, kind, options: Vol(100))
    big.get(files[3], "labels")
    assert len(big) == 1  # the newest entry stays even when it alone is over budget


def test_cache_two_threads_read_once(core, tmp_path):
    calls = []

    def slow_loader(path, kind, options):
        calls.append(path)
        time.sleep(0.2)
        return type("V", (), {"data": np.zeros(3), "affine": np.eye(4)})()

    cache = core.cache.VolumeCache(loader=slow_loader)
    f = tmp_path / "v.npy"
    f.write_bytes(b"x")
    got = []
    threads = [threading.Thread(target=lambda: got.append(cache.get(str(f), "gray"))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1 and got[0] is got[1]


# --- placement ------------------------------------------------------------------------------


def test_object_matrix_and_box(core):
    pl = core.placement
    a = oblique_affine()
    m = pl.object_matrix(a, 0.001)
    ijk = np.array([[0, 0, 0], [3, 4, 5], [23, 19, 15]], dtype=np.float64)
    want = (ijk @ a[:3, :3].T + a[:3, 3]) * 0.001  # world (mm) -> metres
    np.testing.assert_allclose(ijk @ m[:3, :3].T + m[:3, 3], want, rtol=0, atol=1e-15)
    corners = pl.box_corners((24, 20, 16))
    assert corners.min(axis=0).tolist() == [-0.5, -0.5, -0.5]
    assert corners.max(axis=0).tolist() == [23.5, 19.5, 15.5]
    for i, j in pl.BOX_EDGES:  # every edge runs along one axis, over the whole box
        d = corners[j] - corners[i]
        assert np.count_nonzero(d) == 1 and np.abs(d).max() in (24, 20, 16)
    assert len({frozenset(e) for e in pl.BOX_EDGES}) == 12
    np.testing.assert_allclose(pl.world_size((24, 20, 16), m), np.array([24 * 0.8, 20 * 1.25, 16 * 2.0]) * 0.001)
    with pytest.raises(ValueError, match="positive"):
        pl.object_matrix(a, 0.0)


def test_shear_and_matrix_problem(core):
    pl = core.placement
    assert pl.shear_degrees(oblique_affine()) < 1e-6  # rotation x scale: no shear
    assert pl.shear_warning(oblique_affine()) is None
    sheared = np.array([[1.0, 0.5, 0, 3], [0, 1.0, 0, 2], [0, 0.3, 2.0, 1], [0, 0, 0, 1]])
    deg = pl.shear_degrees(sheared)
    assert 20 < deg < 30  # the axes 0 and 1 are at 63.4 degrees
    assert "perpendicular" in pl.shear_warning(sheared)
    a = pl.object_matrix(oblique_affine(), 0.02)
    assert pl.matrix_problem(a, a.astype(np.float32)) is None  # float32 rounding is fine
    big = np.diag([1e20, 1e20, 1e20, 1.0])
    assert "single precision" in pl.matrix_problem(big, np.diag([np.inf, np.inf, np.inf, 1.0]))
    tiny = np.diag([1e-30, 1e-30, 1e-30, 1.0])
    assert "single precision" in pl.matrix_problem(tiny, np.diag([0.0, 0.0, 0.0, 1.0]))
    moved = a.copy()
    moved[0, 3] += 1.0
    assert pl.matrix_problem(a, moved) is not None


# --- labels ---------------------------------------------------------------------------------


def test_label_rows_and_merge(core):
    import cdray.io

    L = core.labels
    data = label_phantom()
    vol = cdray.io.LabelVolume(
        data=data,
        affine=np.eye(4),
        kind="labels",
        labels={
            1: cdray.io.LabelInfo("liver", (1.0, 0.0, 0.0)),
            2: cdray.io.LabelInfo("label 2"),
            7: cdray.io.LabelInfo("bone"),
            9: cdray.io.LabelInfo("vessel"),
        },
    )
    rows = L.rows_of(vol)
    values, counts = np.unique(data, return_counts=True)
    assert [r.id for r in rows] == [1, 2, 7, 9]
    assert {r.id: r.count for r in rows} == {int(v): int(c) for v, c in zip(values, counts, strict=True) if v}
    assert rows[0].color == (1.0, 0.0, 0.0) and rows[0].name == "liver"
    import cdray

    assert rows[1].color == pytest.approx(cdray.default_color(2))
    edited = [L.LabelRow(1, "my liver", 1, (0.0, 1.0, 0.0), False), L.LabelRow(5, "gone", 9, (0, 0, 0))]
    merged = L.merge(edited, rows)
    assert [r.id for r in merged] == [1, 2, 7, 9]
    assert merged[0] == L.LabelRow(1, "my liver", rows[0].count, (0.0, 1.0, 0.0), False)
    assert merged[1:] == rows[1:]
    assert [r.id for r in merged if r.visible] == [2, 7, 9]
    assert L.rows_of(cdray.io.LabelVolume(data=data.astype(np.float32), affine=np.eye(4), kind="gray")) == []


# --- reading for import ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def label_files(tmp_path_factory):
    return write_all_formats(tmp_path_factory.mktemp("labels"), label_phantom(), oblique_affine())


@pytest.mark.parametrize(
    "case",
    [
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
    ],
)
def test_read_for_import_every_format(core, label_files, case):
    path, affine = label_files[case]
    data = label_phantom()
    imp = core.importing.read_for_import(path, None, 0.01)
    assert imp.path == str(path)
    assert imp.kind == "labels"
    assert imp.volume.shape == data.shape and imp.volume.data.dtype == data.dtype
    np.testing.assert_array_equal(imp.volume.data, data)
    np.testing.assert_allclose(imp.matrix_world, np.diag([0.01, 0.01, 0.01, 1]) @ affine, rtol=0, atol=1e-9)
    values, counts = np.unique(data, return_counts=True)
    assert [(r.id, r.count) for r in imp.rows] == [(int(v), int(c)) for v, c in zip(values, counts, strict=True) if v]
    assert imp.otsu is None and imp.value_range == (0.0, 9.0)
    assert imp.stamp.data_hash == core.stamp.data_hash(imp.volume.data, imp.volume.affine)
    assert imp.stamp.signature == core.stamp.signature(str(path))
    assert imp.name == {"tif_folder": "slices"}.get(case, path.name.split(".")[0])


def test_read_for_import_gray_gives_otsu(core, tmp_path):
    import cdray.io

    data = gray_phantom()
    path, affine = write_all_formats(tmp_path, data, diagonal_affine())["nii_gz"]
    imp = core.importing.read_for_import(path, "gray")
    assert imp.kind == "gray" and imp.rows == []
    assert imp.otsu == pytest.approx(cdray.io.otsu_threshold(data))
    assert 1200 < imp.otsu < 2600  # between the background (800) and the ball (3000)
    assert imp.value_range == (float(data.min()), float(data.max()))
    assert core.importing.read_for_import(path, None).kind == "gray"  # the guess agrees


def test_read_for_import_refuses_bad_files(core, tmp_path):
    import cdray.io

    bad = tmp_path / "bad.nrrd"
    bad.write_bytes(b"NRRD0004\ndimension: 3\ntype: uchar\nsizes: 10 10 10\nencoding: raw\n\n" + b"\0" * 10)
    with pytest.raises(cdray.io.VolumeError) as err:
        core.importing.read_for_import(bad)
    assert str(bad) in str(err.value)
    with pytest.raises(cdray.io.VolumeError, match="no such file"):
        core.importing.read_for_import(tmp_path / "nothing.nii")
    with pytest.raises(cdray.io.VolumeError, match="scale"):
        core.importing.read_for_import(write_npy(tmp_path / "v.npy", label_phantom())[0], None, -1.0)


# --- opening a stored source ----------------------------------------------------------------


def test_open_source_ok_touched_changed_missing(core, tmp_path):
    src, stamp = core.source, core.stamp
    cache = core.cache.VolumeCache()
    data = label_phantom()
    (tmp_path / "data").mkdir()
    path = write_npy(tmp_path / "data" / "v.npy", data)[0]
    blend = tmp_path / "s.blend"
    stored = core.paths.stored_path(path, blend, relative=True)
    assert stored == "//data/v.npy"
    imp = core.importing.read_for_import(path)
    rec = imp.stamp

    opened = src.open_source(stored, str(blend), "labels", rec, cache=cache, owner="vol")
    assert opened.stamp == rec and not opened.changed and not opened.touched
    np.testing.assert_array_equal(opened.volume.data, data)
    assert src.open_source(stored, str(blend), "labels", rec, cache=cache).entry is opened.entry
    assert cache.loads == 1

    later = rec.mtime_ns + 5 * 10**9
    os.utime(path, ns=(later, later))  # touched, same contents
    opened = src.open_source(stored, str(blend), "labels", rec, cache=cache)
    assert opened.touched and opened.stamp.mtime_ns == later and opened.stamp.data_hash == rec.data_hash
    v1 = stamp.SourceStamp(rec.size, rec.mtime_ns, rec.files, stamp.data_hash(data, np.eye(4), version=1), {}, 1)
    opened = src.open_source(stored, str(blend), "labels", v1, cache=cache)  # a stamp of an older cdray
    assert opened.touched and opened.stamp.hash_version == 1 and opened.stamp.data_hash == v1.data_hash

    changed = data.copy()
    changed[1, 1, 1] = 4
    np.save(path, changed)
    os.utime(path, ns=(later + 10**9, later + 10**9))
    with pytest.raises(src.SourceChanged, match="vol: .*v.npy changed since import"):
        src.open_source(stored, str(blend), "labels", rec, cache=cache, owner="vol")
    opened = src.open_source(stored, str(blend), "labels", rec, cache=cache, accept_changes=True)
    assert opened.changed and opened.stamp.data_hash == stamp.data_hash(changed, np.eye(4))

    with pytest.raises(src.SourceMissing, match="not saved"):
        src.open_source(stored, "", "labels", rec, cache=cache)
    os.remove(path)
    with pytest.raises(src.SourceMissing, match="not found.*stored as '//data/v.npy'"):
        src.open_source(stored, str(blend), "labels", rec, cache=cache)


def test_import_error_names_the_path_once(core, tmp_path):
    """An empty folder chosen with a trailing slash: the reader names it (without the slash), the
    importer's message does not name it a second time; other errors get the path prefixed."""
    empty = tmp_path / "empty"
    empty.mkdir()
    for given in (str(empty), str(empty) + os.sep):
        with pytest.raises(ValueError) as exc:
            core.importing.read_for_import(given, None, 1.0)
        msg = core.importing.import_error_message(given, exc.value)
        assert msg == f"{empty}: folder holds no .tif/.tiff slices, no DICOM files and no Zarr metadata", msg
    assert (
        core.importing.import_error_message("/x/a.nrrd", OSError("disk gone")) == "Cannot import /x/a.nrrd: disk gone"
    )
