"""The binding contract of ``cdray.Scene`` / ``Scene.cast`` / ``Hits`` (docs/api.md):
dtypes, memory orders, input validation, ownership, storage size, threads."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import threading

import numpy as np
import pytest
from reference import cases, rays
from reference.runner import ALGORITHMS, run_zero_order

import cdray


def _volume(dtype=np.uint8, seed=0, shape=(13, 11, 9)):
    rng = np.random.default_rng(seed)
    return cases.blob_labels(rng, shape, labels=(1, 2, 3), sigma=1.5, level=0.5).astype(dtype)


def _rays(shape, n=600, seed=1):
    r = rays.standard_mix(np.random.default_rng(seed), shape, n)
    return r.o, r.d


FIELDS = ("hit", "t", "position", "normal", "label", "voxel", "steps", "traversed")
ANSWER = ("hit", "t", "position", "normal", "label", "voxel")


def _same(h1, h2, what="", fields=FIELDS):
    for f in fields:
        a, b = getattr(h1, f), getattr(h2, f)
        np.testing.assert_array_equal(a, b, err_msg=f"{what}: field {f}")


# ------------------------------------------------------------------------------ dtypes/orders


@pytest.mark.parametrize("mode", ["zero_order", "trilinear_center", "trilinear_vertex"])
@pytest.mark.parametrize("dtype", [np.uint8, np.int8, np.uint16, np.int16, np.uint32, np.int32, np.int64, np.uint64])
def test_label_dtypes_identical(dtype, mode):
    base = _volume(np.uint8)
    o, d = _rays(base.shape)
    want = cdray.Scene(base, mode=mode).cast(o, d)
    assert want.hit.any() and not want.hit.all()
    got = cdray.Scene(base.astype(dtype), mode=mode).cast(o, d)
    _same(want, got, str(np.dtype(dtype)))


@pytest.mark.parametrize("dtype", [">u2", ">i4", ">f8"])
def test_non_native_byte_order(dtype):
    base = _volume(np.uint8)
    o, d = _rays(base.shape)
    kw = {"threshold": 1.5} if dtype.endswith("f8") else {}
    _same(cdray.Scene(base.astype(dtype[1:]), **kw).cast(o, d), cdray.Scene(base.astype(dtype), **kw).cast(o, d), dtype)


@pytest.mark.parametrize("mode", ["trilinear_center", "trilinear_vertex"])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("view", ["c", "fortran", "flipped", "strided"])
def test_gray_nan_samples_are_background(mode, dtype, view):
    """NaN samples count as background (docs/api.md): a volume with NaN holes casts exactly as the
    same volume with the background value (here the smallest sample) in the holes, also as a
    Fortran-order, flipped or strided view (the core reads a cell's samples as one block inside
    the array and sample by sample at its border)."""
    rng = np.random.default_rng(5)
    g = cases.gray_volume(rng, (13, 10, 11), dtype=np.float64).astype(dtype)
    holes = rng.random(g.shape) < 0.08
    with_nan = np.where(holes, np.nan, g).astype(dtype)
    filled = np.where(holes, np.nanmin(with_nan), g).astype(dtype)
    pick = {
        "c": lambda a: a,
        "fortran": np.asfortranarray,
        "flipped": lambda a: a[::-1, :, ::-1],
        "strided": lambda a: a[::2, :, 1:],
    }[view]
    a, b = pick(with_nan), pick(filled)
    assert np.isnan(a).any() and np.nanmin(a) < 60.0
    o, d = _rays(a.shape, seed=7)
    h_nan = cdray.Scene(a, mode=mode, threshold=60.0).cast(o, d)
    h_ref = cdray.Scene(b, mode=mode, threshold=60.0).cast(o, d)
    assert h_ref.hit.any() and not h_ref.hit.all()
    _same(h_nan, h_ref, f"{mode} {np.dtype(dtype).name} {view}")


@pytest.mark.parametrize("mode", ["zero_order", "trilinear_center", "trilinear_vertex"])
def test_gray_dtypes(mode):
    """Integer-valued samples are exact in every dtype: identical hits (t to 1e-12)."""
    rng = np.random.default_rng(2)
    g = np.round(cases.gray_volume(rng, (12, 10, 11), dtype=np.float64))
    o, d = _rays(g.shape, seed=3)
    res = {}
    for dt in (np.float32, np.float64, np.int16):
        s = cdray.Scene(g.astype(dt), mode=mode, threshold=60.0)
        assert s.kind == "gray" and s.labels == (1,) and s.threshold == 60.0
        res[dt] = s.cast(o, d)
    ref = res[np.float64]
    assert ref.hit.any() and not ref.hit.all()
    for dt, h in res.items():
        np.testing.assert_array_equal(h.hit, ref.hit, err_msg=str(dt))
        np.testing.assert_allclose(h.t[h.hit], ref.t[ref.hit], rtol=1e-12, err_msg=str(dt))
        np.testing.assert_array_equal(h.label, ref.label)
        np.testing.assert_array_equal(h.voxel, ref.voxel)
    # and the gray zero_order object is "sample >= threshold" (judged by the brute force)
    if mode == "zero_order":
        r = rays.Rays(o, d, np.zeros(len(o)), np.full(len(o), np.inf))
        F, _, _ = run_zero_order(cdray, g.astype(np.float32), threshold=60.0, rays=r, context="gray dtypes")
        assert not F, F.report()


def test_masked_array_is_refused():
    """A masked array's mask would be dropped silently by np.asarray: refused, with the fill named."""
    v = np.ma.masked_array(np.ones((4, 4, 4), np.uint8), mask=np.zeros((4, 4, 4), bool))
    with pytest.raises(TypeError, match=r"masked array.*filled\(0\)"):
        cdray.Scene(v)
    with pytest.raises(TypeError, match="masked array"):
        cdray.Scene(v.astype(np.float32), threshold=0.5)
    cdray.Scene(v.filled(0))


@pytest.mark.parametrize("mode", ["zero_order", "trilinear_center", "trilinear_vertex"])
def test_gray_background_rule_near_the_lowest_double(mode):
    """Below -DBL_MAX / 2 the rule's t - max(|t|, 1) overflows: a clear error when the rule is
    needed (every sample at or above t), the documented value where it is still finite. Before:
    a background of -inf and a surface in the wrong place."""
    g = np.zeros((4, 4, 4))
    o, d = np.array([-5.0, 1.0, 1.0]), np.array([1.0, 0.0, 0.0])
    assert cdray.Scene(g, threshold=-8e307, mode=mode).cast(o, d).t[0] == 4.5
    with pytest.raises(ValueError, match="would overflow"):
        cdray.Scene(g, threshold=-9e307, mode=mode)
    g[0, 0, 0] = -np.finfo(float).max  # vmin < t: the background is vmin, no overflow
    assert cdray.Scene(g, threshold=-9e307, mode=mode).cast(o, d).hit[0]


@pytest.mark.parametrize("mode", ["zero_order", "trilinear_center", "trilinear_vertex"])
def test_memory_orders_identical(mode):
    base = _volume(np.int16)
    o, d = _rays(base.shape)
    want = cdray.Scene(np.ascontiguousarray(base), mode=mode).cast(o, d)
    views = {
        "fortran": np.asfortranarray(base),
        "strided": np.pad(base, ((0, 13), (0, 0), (0, 9)))[::1, :, :][: base.shape[0], :, : base.shape[2]],
        "step2": np.repeat(np.repeat(base, 2, axis=0), 3, axis=2)[::2, :, ::3],
        "negative-strides": np.ascontiguousarray(base[::-1, :, ::-1])[::-1, :, ::-1],
        "transposed-copy-view": np.ascontiguousarray(base.transpose(2, 1, 0)).transpose(2, 1, 0),
    }
    for name, v in views.items():
        np.testing.assert_array_equal(v, base)
        _same(want, cdray.Scene(v, mode=mode).cast(o, d), name)
    # a genuinely flipped volume, against a contiguous copy of the flip
    flip = base[::-1, :, ::-1]
    _same(
        cdray.Scene(np.ascontiguousarray(flip), mode=mode).cast(o, d), cdray.Scene(flip, mode=mode).cast(o, d), "flip"
    )


def test_bool_volume():
    """A bool volume is the 0/1 label volume (True = label 1), in both label and gray scenes."""
    m = _volume(np.uint8) > 0
    o, d = _rays(m.shape)
    s = cdray.Scene(m)
    _same(cdray.Scene(m.astype(np.uint8)).cast(o, d), s.cast(o, d), "bool")
    assert s.labels == (1,) and s.kind == "labels"
    g = cdray.Scene(m, threshold=0.5)
    _same(cdray.Scene(m.astype(np.uint8), threshold=0.5).cast(o, d), g.cast(o, d), "bool gray")


# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "vol",
    [
        np.array([[[0, -1]]], dtype=np.int8),
        np.array([[[0, -5]]], dtype=np.int64),
        np.array([[[1, 2**31]]], dtype=np.int64),
        np.array([[[1, 2**31]]], dtype=np.uint32),
        np.array([[[1, 2**63]]], dtype=np.uint64),
    ],
    ids=["int8-neg", "int64-neg", "int64-2^31", "uint32-2^31", "uint64-2^63"],
)
def test_labels_out_of_range(vol):
    with pytest.raises(ValueError):
        cdray.Scene(vol)


def _peak_rss_reset():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")  # Linux: reset the peak resident set size (VmHWM)
        return True
    except OSError:
        return False


def _peak_rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return 0.0


def test_largest_label_accepted():
    """The largest label 2**31-1 is valid -- and a 27-voxel scene holding it must stay cheap
    (no table indexed by label value: it would cost gigabytes)."""
    vol = np.zeros((3, 3, 3), dtype=np.int64)
    vol[1, 1, 1] = 2**31 - 1
    can_measure = _peak_rss_reset()
    before = _peak_rss_mb() if can_measure else 0.0
    s = cdray.Scene(vol)
    grown = (_peak_rss_mb() - before) if can_measure else 0.0
    assert s.prepare_seconds < 0.5, f"preparing 27 voxels took {s.prepare_seconds:.2f} s"
    assert grown < 256, f"preparing 27 voxels raised the peak RSS by {grown:.0f} MB"
    assert s.labels == (2**31 - 1,)
    assert s.storage_dtype == np.uint32
    h = s.cast([-3.0, 1.0, 1.0], [1.0, 0.0, 0.0])
    assert h.hit[0] and h.label[0] == 2**31 - 1


@pytest.mark.parametrize("shape", [(4, 4), (2, 3, 4, 5), (5,)])
def test_wrong_ndim(shape):
    with pytest.raises(ValueError):
        cdray.Scene(np.zeros(shape, dtype=np.uint8))


@pytest.mark.parametrize("shape", [(0, 3, 3), (3, 0, 3), (3, 3, 0)])
def test_empty_axis(shape):
    with pytest.raises(ValueError):
        cdray.Scene(np.zeros(shape, dtype=np.uint8))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_float_labels_need_threshold(dtype):
    with pytest.raises((TypeError, ValueError)):
        cdray.Scene(np.ones((3, 3, 3), dtype=dtype))


def test_unknown_mode_and_algorithm():
    with pytest.raises(ValueError):
        cdray.Scene(np.ones((2, 2, 2), np.uint8), mode="cubic")
    s = cdray.Scene(np.ones((2, 2, 2), np.uint8))
    with pytest.raises(ValueError):
        s.cast([0, 0, -5.0], [0, 0, 1.0], algorithm="dda")


@pytest.mark.parametrize(
    "affine,words",
    [
        (np.diag([1.0, 0.0, 1.0, 1.0]), ("singular",)),
        (np.array([[1.0, 2, 0, 0], [2, 4, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), ("singular",)),
        (np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.5, 1]]), ("affine",)),
        (np.eye(3), ("affine",)),
        (np.full((4, 4), np.nan), ("affine",)),
    ],
    ids=["zero-scale", "rank-2", "last-row", "3x3", "nan"],
)
def test_bad_affine(affine, words):
    with pytest.raises(ValueError) as e:
        cdray.Scene(np.ones((2, 2, 2), np.uint8), affine=affine)
    msg = str(e.value).lower()
    assert any(w in msg for w in words), f"message does not name the problem: {e.value}"


def test_zero_spacing_is_singular():
    with pytest.raises(ValueError):
        cdray.Scene(np.ones((2, 2, 2), np.uint8), spacing=(1.0, 0.0, 1.0))


@pytest.fixture(scope="module")
def scene():
    return cdray.Scene(_volume())


@pytest.mark.parametrize(
    "o,d,kw",
    [
        ([[np.nan, 0, 0]], [[1.0, 0, 0]], {}),
        ([[0, 0, 0]], [[np.inf, 0, 0]], {}),
        ([[0, -np.inf, 0]], [[1.0, 0, 0]], {}),
        ([[0, 0, 0]], [[0.0, 0.0, -0.0]], {}),
        ([[0, 0]], [[1.0, 0]], {}),
        (np.zeros((3, 3)), np.ones((2, 3)), {}),
        (np.zeros((2, 3)), np.ones((2, 3)), {"t_min": 2.0, "t_max": 1.0}),
        (np.zeros((2, 3)), np.ones((2, 3)), {"t_min": -1.0}),
        (np.zeros((2, 3)), np.ones((2, 3)), {"t_min": np.array([0.0, np.nan])}),
        (np.zeros((2, 3)), np.ones((2, 3)), {"t_min": np.zeros(3)}),
        (np.zeros((2, 3)), np.ones((2, 3)), {"t_max": np.array([1.0, 0.5]), "t_min": np.array([0.0, 0.7])}),
    ],
    ids=[
        "nan-origin",
        "inf-dir",
        "inf-origin",
        "zero-dir",
        "Nx2",
        "N-mismatch",
        "tmin>tmax",
        "neg-tmin",
        "nan-tmin",
        "tmin-len",
        "tmin>tmax-array",
    ],
)
def test_bad_rays(scene, o, d, kw):
    with pytest.raises(ValueError):
        scene.cast(np.asarray(o, dtype=np.float64), np.asarray(d, dtype=np.float64), **kw)


# ------------------------------------------------------------------------------ results


def test_hits_fields_shapes_dtypes(scene):
    o, d = _rays(scene.shape)
    h = scene.cast(o, d)
    n = len(o)
    spec = {
        "hit": (np.bool_, (n,)),
        "t": (np.float64, (n,)),
        "position": (np.float64, (n, 3)),
        "normal": (np.float64, (n, 3)),
        "label": (np.int32, (n,)),
        "voxel": (np.int64, (n, 3)),
        "steps": (np.uint32, (n,)),
        "traversed": (np.float64, (n,)),
    }
    for f, (dt, shp) in spec.items():
        a = getattr(h, f)
        assert isinstance(a, np.ndarray), f
        assert a.dtype == dt, (f, a.dtype)
        assert a.shape == shp, (f, a.shape)
    assert h.hit.any() and not h.hit.all()


@pytest.mark.parametrize("mode", ["zero_order", "trilinear_center", "trilinear_vertex"])
def test_clip_to_objects_and_traverse_flags(mode):
    """clip_to_objects=False gives the same answers; traverse=False gives all misses; the
    traversed length is finite, >= 0 and no longer than the ray's index-space length to the
    hit (or through the traversal domain)."""
    vol = _volume(seed=9, shape=(20, 18, 16))
    s = cdray.Scene(vol, mode=mode)
    o, d = _rays(vol.shape, n=3000, seed=11)
    for alg in ALGORITHMS:
        a = s.cast(o, d, algorithm=alg)
        b = s.cast(o, d, algorithm=alg, clip_to_objects=False)
        _same(a, b, f"{alg} clip_to_objects", fields=ANSWER)
        assert np.all(np.isfinite(a.traversed)) and np.all(a.traversed >= 0)
        dl = np.linalg.norm(d, axis=1)  # identity affine: index length = |d| t
        assert np.all(a.traversed[a.hit] <= dl[a.hit] * a.t[a.hit] + 1e-9)
        assert np.all(b.traversed <= np.linalg.norm(vol.shape) + 4.0)
        c = s.cast(o, d, algorithm=alg, traverse=False)
        assert not c.hit.any()


def test_single_ray(scene):
    o, d = np.array([-4.0, 5.0, 4.0]), np.array([1.0, 0.01, 0.02])
    one = scene.cast(o, d)
    batch = scene.cast(o[None], d[None])
    for f in FIELDS:
        np.testing.assert_array_equal(
            np.asarray(getattr(one, f)).reshape(np.shape(getattr(batch, f))), getattr(batch, f), err_msg=f
        )


def test_ray_dtypes(scene):
    o, d = _rays(scene.shape)
    o32, d32 = o.astype(np.float32), d.astype(np.float32)
    _same(scene.cast(o32.astype(np.float64), d32.astype(np.float64)), scene.cast(o32, d32), "float32 rays")
    _same(scene.cast(np.asfortranarray(o), d[::-1][::-1]), scene.cast(o, d), "ray array orders")


def test_float32_rays_cast_as_they_are(scene):
    """float32 rays go to the core unconverted (it widens a chunk at a time): the answers equal
    the float64 cast of the same values on 1 and 2 threads, with per-ray bounds, for strided and
    mixed-precision input, and a bad ray past the first chunk is named by its own index."""
    o, d = _rays(scene.shape, n=2000, seed=21)
    o32, d32 = o.astype(np.float32), d.astype(np.float32)
    ref = scene.cast(o32.astype(np.float64), d32.astype(np.float64), threads=1)
    tmax = np.linspace(5.0, 40.0, len(o))
    ref_t = scene.cast(o32.astype(np.float64), d32.astype(np.float64), t_max=tmax, threads=1)
    for threads in (1, 2):
        _same(scene.cast(o32, d32, threads=threads), ref, f"float32, {threads} thread(s)")
        _same(scene.cast(o32, d32, t_max=tmax, threads=threads), ref_t, "float32 with t_max per ray")
    wide = np.zeros((len(o), 6), np.float32)
    wide[:, ::2] = o32
    _same(scene.cast(wide[:, ::2], d32), ref, "strided float32 origins")
    _same(scene.cast(o32, d32.astype(np.float64)), ref, "float32 origins, float64 directions")
    bad = o32.copy()
    bad[1234, 1] = np.nan
    with pytest.raises(ValueError, match=r"origins\[1234\] is not finite"):
        scene.cast(bad, d32)
    short = d32.copy()
    short[700] = 0.0
    with pytest.raises(ValueError, match=r"directions\[700\] has zero length"):
        scene.cast(o32, short, threads=2)


def test_t_min_t_max_scalar_and_array(scene):
    o, d = _rays(scene.shape)
    n = len(o)
    a = scene.cast(o, d, t_min=0.5, t_max=30.0)
    b = scene.cast(o, d, t_min=np.full(n, 0.5), t_max=np.full(n, 30.0))
    _same(a, b, "scalar vs array windows")
    assert np.all(a.t[a.hit] >= 0.5) and np.all(a.t[a.hit] <= 30.0)


def test_arrays_own_their_memory():
    vol = _volume()
    s = cdray.Scene(vol)
    o, d = _rays(vol.shape)
    h = s.cast(o, d)
    h2 = s.cast(o, d)
    copies = {f: np.array(getattr(h, f), copy=True) for f in FIELDS}
    del s
    gc.collect()
    junk = [np.full(10_000, 7.0) for _ in range(50)]  # reuse freed memory if it was freed
    for f in FIELDS:
        a = getattr(h, f)
        np.testing.assert_array_equal(a, copies[f], err_msg=f)
        assert a.flags.writeable, f
        assert not np.shares_memory(a, getattr(h2, f)), f
        a[...] = 0  # writeable, and must not affect another result
        np.testing.assert_array_equal(getattr(h2, f), copies[f], err_msg=f)
    del junk


def test_scene_attributes():
    vol = _volume(np.int32)
    aff = np.eye(4)
    aff[:3, :3] = np.diag([0.5, 1.5, 2.0])
    aff[:3, 3] = [1.0, 2.0, 3.0]
    s = cdray.Scene(vol, mode="trilinear_vertex", affine=aff)
    assert tuple(s.shape) == vol.shape
    assert s.mode == "trilinear_vertex"
    assert s.kind == "labels"
    assert s.threshold is None
    assert s.labels == (1, 2, 3)
    assert s.prepare_seconds >= 0
    a = s.affine
    np.testing.assert_array_equal(a, aff)
    a[0, 0] = 99.0
    np.testing.assert_array_equal(s.affine, aff)  # a copy
    s2 = cdray.Scene(vol, spacing=(0.5, 1.5, 2.0), origin=(1.0, 2.0, 3.0))
    np.testing.assert_array_equal(s2.affine, aff)
    s3 = cdray.Scene(vol, labels=[3, 1])
    assert s3.labels == (1, 3)


def test_labels_subset_and_set_labels():
    vol = _volume(np.uint16)
    o, d = _rays(vol.shape)
    s = cdray.Scene(vol)
    s.set_labels([2])
    assert s.labels == (2,)
    _same(cdray.Scene(vol, labels=[2]).cast(o, d), s.cast(o, d), "set_labels([2])")
    h = s.cast(o, d)
    assert np.all(h.label[h.hit] == 2)
    s.set_labels([1, 3])
    _same(cdray.Scene(vol, labels=[1, 3]).cast(o, d), s.cast(o, d), "set_labels([1, 3])")


def test_set_labels_reads_source_by_reference():
    """set_labels re-prepares from the source array, which is kept by reference."""
    vol = np.zeros((8, 8, 8), dtype=np.uint8)
    vol[4, 4, 4] = 1
    s = cdray.Scene(vol)
    ray = (np.array([[-3.0, 2.0, 2.0]]), np.array([[1.0, 0.0, 0.0]]))
    assert not s.cast(*ray).hit[0]
    vol[5, 2, 2] = 1
    s.set_labels([1])
    h = s.cast(*ray)
    assert h.hit[0] and h.voxel[0].tolist() == [5, 2, 2]


@pytest.mark.parametrize(
    "max_label,dtype", [(1, np.uint8), (127, np.uint8), (128, np.uint16), (32767, np.uint16), (32768, np.uint32)]
)
def test_storage_dtype(max_label, dtype):
    vol = np.zeros((5, 5, 5), dtype=np.int32)
    vol[1, 1, 1] = 1
    vol[3, 3, 3] = max_label
    s = cdray.Scene(vol)
    assert np.dtype(s.storage_dtype) == np.dtype(dtype)
    h = s.cast([[-3.0, 3.0, 3.0]], [[1.0, 0.0, 0.0]])
    assert h.hit[0] and h.label[0] == max_label


_MEMORY_PROBE = """
import sys
import numpy as np
import cdray

def status(key):  # bytes: VmRSS resident now, VmHWM its peak in this process (Linux)
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key + ":"))

n, dtype, value = int(sys.argv[1]), np.dtype(sys.argv[2]), int(sys.argv[3])
vol = np.zeros((n, n, n), dtype=dtype)
vol[:] = 0  # every page written: resident
vol[n // 6 : n // 3, n // 2 : 2 * n // 3, n // 12 : n - 4] = value
before, peak_before = status("VmRSS"), status("VmHWM")
scene = cdray.Scene(vol)
after, peak = status("VmRSS"), status("VmHWM")
print(after - before, max(peak, after) - before, peak_before - before, scene.nbytes, scene.storage_dtype.itemsize)
"""


@pytest.mark.parametrize("dtype, value, itemsize", [("uint8", 7, 1), ("uint16", 700, 2)])
def test_prepared_scene_memory_is_one_storage_item_per_voxel(dtype, value, itemsize):
    """Measured, not self-reported: the resident memory a 256^3 scene adds (in a fresh child
    process) is its encoded grid, one storage item per voxel (uint8 up to label 127, uint16 up to
    32767) of the array with its one-sample background border, as ``nbytes`` says, and preparing it
    needs no further array of a byte per voxel (peak). Bounds: ``nbytes`` plus a fixed 4 MiB for
    the label statistics and the worker threads' allocator arenas (measured: 1.6 MB at 256^3 and at
    384^3, so not per voxel)."""
    import os
    import subprocess
    import sys

    if not os.path.exists("/proc/self/status"):
        pytest.skip("resident memory is read from /proc/self/status (Linux)")
    n = 256
    out = subprocess.run(
        [sys.executable, "-c", _MEMORY_PROBE, str(n), dtype, str(value)], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    added, peak, slack, nbytes, item = (int(v) for v in out.stdout.split())
    voxels = n**3
    assert item == itemsize
    assert slack < 0.1 * voxels, "the peak before preparing is not the resident memory: the probe cannot see"
    assert itemsize * voxels <= nbytes <= itemsize * (n + 2) ** 3, (nbytes / voxels, "bytes per voxel")
    assert 0.95 * nbytes <= added <= nbytes + (4 << 20), (added, nbytes)
    assert peak < added + voxels, (peak / voxels, "bytes per voxel at the peak")


# ------------------------------------------------------------------------------- threads


@pytest.mark.parametrize("alg", ALGORITHMS)
def test_threads_parameter_identical(alg):
    vol = _volume(seed=5, shape=(30, 28, 26))
    for mode in ("zero_order", "trilinear_center"):
        s = cdray.Scene(vol, mode=mode)
        o, d = _rays(vol.shape, n=5000, seed=6)
        _same(s.cast(o, d, algorithm=alg, threads=1), s.cast(o, d, algorithm=alg, threads=2), f"{mode} threads")
        _same(s.cast(o, d, algorithm=alg, threads=1), s.cast(o, d, algorithm=alg), f"{mode} default threads")


def test_threads_the_system_refuses_leave_the_answers_unchanged(tmp_path):
    """A worker thread the system cannot start (here: 2000 threads' stacks in a 4 GB address space)
    leaves its worker idle; the others take its chunks. Before: std::terminate (SIGABRT)."""
    script = tmp_path / "many_threads.py"
    script.write_text(
        "import resource, numpy as np, cdray\n"
        "resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))\n"
        "v = np.zeros((16, 16, 16), np.uint8); v[6:10, 6:10, 6:10] = 1\n"
        "s = cdray.Scene(v)\n"
        "n = 256 * 2000\n"
        "h = s.cast(np.tile([-5.0, 8, 8], (n, 1)), np.tile([1.0, 0, 0], (n, 1)), threads=2000)\n"
        "assert h.hit.all() and (h.t == 10.5).all(), np.unique(h.t)\n"
        "print('ok')\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0 and r.stdout.strip() == "ok", (r.returncode, r.stdout, r.stderr[-2000:])


def test_two_python_threads_same_scene():
    vol = _volume(seed=7, shape=(40, 36, 30))
    s = cdray.Scene(vol, mode="trilinear_vertex")
    batches = [_rays(vol.shape, n=20000, seed=10 + i) for i in range(2)]
    serial = [s.cast(o, d, algorithm="cd") for o, d in batches]
    out = [None, None]
    errors = []
    barrier = threading.Barrier(2)

    def work(i):
        try:
            barrier.wait()
            for _ in range(3):
                out[i] = s.cast(*batches[i], algorithm="cd")
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    ts = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not errors, errors
    for i in range(2):
        _same(serial[i], out[i], f"thread {i}")


def test_one_definition_of_the_options():
    """The Python face's modes, algorithms, outputs and limits are the core's; cdray.io's own
    MAX_LABEL (it works without the compiled core) agrees with it."""
    from cdray import _core
    from cdray.io import _volume

    assert cdray.MODES == _core.MODES and cdray.ALGORITHMS == _core.ALGORITHMS
    assert cdray.OUTPUTS == _core.RENDER_OUTPUTS and cdray.CAST_OUTPUTS == _core.CAST_OUTPUTS
    assert set(cdray.DEFAULT_OUTPUTS) <= set(cdray.OUTPUTS)
    assert _volume.MAX_LABEL == _core.MAX_LABEL == 2**31 - 1
    assert cdray.MAX_SAMPLES == 64
    # every listed mode and algorithm is accepted, and the limits are enforced where they are stated
    vol = np.zeros((5, 5, 5), np.uint8)
    vol[1:4, 1:4, 1:4] = 1  # (a single voxel vanishes in trilinear_center: its vertex means stay 1/8)
    for mode in cdray.MODES:
        sc = cdray.Scene(vol, mode=mode)
        for algo in cdray.ALGORITHMS:
            h = sc.cast([[-5.0, 2.0, 2.0]], [[1.0, 0.0, 0.0]], algo)
            assert bool(h.hit[0]), (mode, algo)
    cam = cdray.Camera(cdray.look_at((5.0, 5.0, 5.0), (1.0, 1.0, 1.0)), width=4, height=4)
    with pytest.raises(ValueError, match="samples"):
        sc.render(cam, samples=cdray.MAX_SAMPLES + 1)


def test_cast_outputs_on_demand():
    vol = np.zeros((4, 4, 4), np.uint8)
    vol[2, 1, 1] = 3
    sc = cdray.Scene(vol)
    full = sc.cast([[-5.0, 1.0, 1.0]], [[1.0, 0.0, 0.0]])
    part = sc.cast([[-5.0, 1.0, 1.0]], [[1.0, 0.0, 0.0]], outputs=("t", "label"))
    assert part.hit is None and part.position is None and part.normal is None and part.voxel is None
    assert part.t[0] == full.t[0] == 6.5 and part.label[0] == full.label[0] == 3 and len(part) == 1
    with pytest.raises(ValueError, match="unknown cast outputs"):
        sc.cast([[-5.0, 1.0, 1.0]], [[1.0, 0.0, 0.0]], outputs=("depth",))


@pytest.mark.parametrize(
    "kw, exc, words",
    [
        (dict(spacing=(1.0, 2.0)), ValueError, ("spacing", "3 numbers")),
        (dict(spacing=np.ones((3, 1))), ValueError, ("spacing", "3 numbers")),
        (dict(spacing=(1e300, 1.0, 1.0)), ValueError, ("voxel size", "1e-60 .. 1e+60")),
        (dict(spacing=(1e-300, 1.0, 1.0)), ValueError, ("voxel size", "1e-60 .. 1e+60")),
        (dict(affine=np.diag([1e61, 1e61, 1.0, 1.0])), ValueError, ("voxel size",)),
        (dict(spacing=("1", 1, 1)), TypeError, ("spacing",)),
        (dict(origin=(1j, 0, 0)), TypeError, ("origin",)),
        (dict(threshold="0.5"), TypeError, ("threshold",)),
        (dict(threshold=b"0.5"), TypeError, ("threshold",)),
        (dict(labels=[1.5]), ValueError, ("labels", "1.5")),
        (dict(labels=[2**31]), ValueError, ("labels", "1 .. 2147483647")),
    ],
)
def test_bad_scene_arguments_name_the_problem(kw, exc, words):
    """A clear error, no numpy broadcast error and no leaked RuntimeWarning (pytest makes it an error)."""
    vol = np.ones((2, 2, 2), np.float32 if "threshold" in kw else np.uint8)
    with pytest.raises(exc) as e:
        cdray.Scene(vol, **kw)
    for w in words:
        assert w in str(e.value), f"{w!r} not in {e.value}"


def test_voxel_sizes_at_the_supported_bounds():
    for s in (1e-60, 1e60, (1e60, 1e60, 1e60)):
        assert cdray.Scene(np.ones((2, 2, 2), np.uint8), spacing=s).affine[0, 0] == np.ravel(s)[0]


def test_float16_gray_volume_is_read_as_float32():
    vol = np.random.default_rng(3).random((9, 8, 7)).astype(np.float16)
    s16 = cdray.Scene(vol, mode="trilinear_vertex", threshold=0.5)
    s32 = cdray.Scene(vol.astype(np.float32), mode="trilinear_vertex", threshold=0.5)
    o, d = _rays(vol.shape)
    a, b = s16.cast(o, d), s32.cast(o, d)
    for f in ANSWER:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def test_cast_threads_beyond_int_are_refused():
    s = cdray.Scene(np.ones((2, 2, 2), np.uint8))
    with pytest.raises(ValueError, match=r"threads .* 1 \.\. 2147483647"):
        s.cast([0, 0, -5.0], [0, 0, 1.0], threads=2**31)


def test_hits_fields_must_agree_in_length():
    with pytest.raises(ValueError, match=r"t has shape \(3,\), expected \(2,\)"):
        cdray.Hits(hit=np.zeros(2, bool), t=np.zeros(3))
    with pytest.raises(ValueError, match="position"):
        cdray.Hits(np.zeros(2, bool), np.zeros(2), np.zeros((2, 2)))
    h = cdray.Hits(np.zeros(2, bool), np.zeros(2), position=np.zeros((2, 3)), label=np.zeros(2, np.int32))
    assert len(h) == 2 and h.voxel is None
    s = cdray.Scene(np.ones((2, 2, 2), np.uint8))
    assert isinstance(s.cast([0, 0, -5.0], [0, 0, 1.0]), cdray.Hits)
