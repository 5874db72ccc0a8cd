"""Every algorithm x surface mode against the independent references (docs/api.md).

zero_order rules (reference: brute-force slab tests of every ray against every object voxel):

* a ray that passes through the interior of an object voxel must not skip it: hit with
  ``t <= t_ref + tol`` (``tol`` = 1e-9 relative, see ``reference.zero_order.t_tolerance``);
* a reported voxel is an object voxel the ray touches, the label is that voxel's, ``t`` is the
  voxel's entry ``t``, the position is ``origin + t * direction`` and lies on an entry face whose
  normal is the reported normal (start inside: ``-direction / |direction|``);
* normals are unit and ``dot(normal, direction) <= 0``; misses follow the miss convention;
* all four algorithms agree except on rays that only touch some object voxel before their first
  interior one, and CD variants never take more steps than FVT on the same result.

Trilinear rules (reference: the interpolant evaluated exactly as the contract defines it,
sampled every 1/64 voxel along the ray plus bisection; one-sided, see reference.trilinear):

* where the reference finds ``max_l f_l >= thr + eps_f``, the core hits no later;
* a core hit is a genuine surface point: ``f_label(hit) = thr`` (to ``eps_f``), ``f < thr`` just
  before it, the point lies in the reported cell, the normal is ``-grad f`` of that cell mapped
  by the inverse transpose (1e-4 rad), or it is a start-inside hit at ``t_min``;
* algorithms agree; where two disagree, sampling at 1/1024 voxel decides whether the later one
  skipped a real crossing.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from reference import cases, rays
from reference.runner import ALGORITHMS, run_trilinear, run_zero_order, world_axis_rays

import cdray

LABELS = cases.label_volume_cases()
AFFINES = cases.affine_cases()

# (volume case, affine case, rays): about 86k rays, each cast with all four algorithms
ZERO_ORDER_CASES = [
    ("1x1x1", "identity", 2000),
    ("7x1x5", "spacing", 6000),
    ("16^3-single-voxels", "rotation", 9000),
    ("16^3-blobs", "identity", 10000),
    ("24x17x31-random-0.05", "negdet", 9000),
    ("24x17x31-blobs", "shear", 9000),
    ("12x9x10-dense-0.9", "dyadic", 8000),
    ("5x6x7-full", "identity", 4000),
    ("40^3-four-voxels", "identity", 8000),
    ("13x11x9-subset-2-4", "rotation", 6000),
    ("10x12x11-big-labels", "spacing", 6000),
    ("300x5x6-far-voxels", "identity", 3000),
    ("260x7x5-far-block", "rotation", 3000),
    ("170x160x162-sparse", "shear", 2000),
]


def _fail(F):
    if F:
        pytest.fail(F.report(), pytrace=False)


def _hit_fraction(hits):
    return float(np.mean(hits["fvt"].hit))


@pytest.mark.parametrize("vol_name,aff_name,n", ZERO_ORDER_CASES, ids=[f"{v}-{a}" for v, a, _ in ZERO_ORDER_CASES])
def test_zero_order_against_brute_force(vol_name, aff_name, n):
    volume, labels = LABELS[vol_name]
    kw, affine = AFFINES[aff_name]
    rng = np.random.default_rng(zlib.crc32(f"{vol_name}/{aff_name}".encode()))
    mask = volume != 0 if labels is None else np.isin(volume, labels)
    r = rays.standard_mix(rng, volume.shape, n, object_voxels=np.argwhere(mask))
    extra = world_axis_rays(rng, affine, volume.shape, 300) if aff_name != "identity" else None
    F, hits, ref = run_zero_order(
        cdray,
        volume,
        labels=labels,
        kw=kw,
        affine=affine,
        rays=r,
        extra_world=extra,
        context=f"zero_order {vol_name} {aff_name}",
    )
    _fail(F)
    # the scene must actually be exercised: some rays hit, some miss
    assert 0.02 < _hit_fraction(hits) < 0.98 or vol_name == "1x1x1"
    assert np.isfinite(ref.t_interior).sum() > 0


def test_zero_order_gray_volume():
    rng = np.random.default_rng(5)
    vol = cases.gray_volume(rng, (14, 15, 16))
    kw, affine = AFFINES["negdet"]
    thr = 90.0
    mask = vol >= thr
    assert 0.05 < mask.mean() < 0.5
    r = rays.standard_mix(rng, vol.shape, 5000, object_voxels=np.argwhere(mask))
    F, hits, _ = run_zero_order(
        cdray, vol, threshold=thr, kw=kw, affine=affine, rays=r, context="zero_order gray negdet"
    )
    _fail(F)
    assert np.all(hits["cd"].label[hits["cd"].hit] == 1)


def test_zero_order_exact_axis_rays_signed_zero():
    """Axis-parallel rays with +0.0 / -0.0 components through voxel centers of a known column:
    every algorithm must hit the first object voxel of the column, at its exact entry face."""
    vol = np.zeros((9, 8, 7), dtype=np.uint8)
    vol[4, 3, 2] = 5
    vol[6, 3, 2] = 6
    scene = cdray.Scene(vol)
    o, d, want_t, want_v = [], [], [], []
    for zy in (0.0, -0.0):
        for zz in (0.0, -0.0):
            o.append([-2.0, 3.0, 2.0])
            d.append([1.0, zy, zz])
            want_t.append(5.5)
            want_v.append([4, 3, 2])
            o.append([12.0, 3.0, 2.0])
            d.append([-2.0, zy, zz])
            want_t.append(2.75)
            want_v.append([6, 3, 2])
            o.append([4.0, -2.0, 2.0])
            d.append([zy, 0.5, zz])
            want_t.append(9.0)
            want_v.append([4, 3, 2])
            o.append([4.0, 3.0, 10.0])
            d.append([zz, zy, -1.0])
            want_t.append(7.5)
            want_v.append([4, 3, 2])
    o, d = np.array(o), np.array(d)
    for alg in ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg)
        np.testing.assert_array_equal(h.hit, True, err_msg=alg)
        np.testing.assert_allclose(h.t, want_t, rtol=1e-12, err_msg=alg)
        np.testing.assert_array_equal(h.voxel, want_v, err_msg=alg)
        np.testing.assert_array_equal(h.label, vol[tuple(np.array(want_v).T)], err_msg=alg)
        n_exp = -np.sign(d) * (np.abs(d) > 0)
        np.testing.assert_allclose(h.normal, n_exp, atol=1e-12, err_msg=alg)


def test_zero_order_diagonal_through_corners():
    """A 3-D diagonal through voxel centers (interior) and one exactly through voxel corners
    (touch only: either answer is allowed, but a reported voxel must be touched)."""
    vol = np.zeros((6, 6, 6), dtype=np.uint8)
    vol[3, 3, 3] = 1
    scene = cdray.Scene(vol)
    o = np.array([[-1.0, -1.0, -1.0], [-1.5, -1.5, -0.5]])
    d = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    for alg in ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg)
        assert h.hit[0] and h.voxel[0].tolist() == [3, 3, 3], alg
        np.testing.assert_allclose(h.t[0], 3.5, rtol=1e-12)
        # second ray: point (2.5, 2.5, 3.5) at t = 4 is a corner of voxel (3,3,3); it passes
        # through the interior of no object voxel
        if h.hit[1]:
            assert h.voxel[1].tolist() == [3, 3, 3], alg
            np.testing.assert_allclose(h.t[1], 4.0, rtol=1e-12)


ZO_HYP = st.tuples(st.integers(1, 6), st.integers(1, 6), st.integers(1, 6))
COORD = st.one_of(
    st.integers(-6, 14).map(lambda k: k / 2.0),  # voxel centers and faces
    st.floats(-3.0, 8.0, allow_nan=False, allow_infinity=False, width=64),
)
DIRC = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, -2.0]),
    st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False),
)


@settings(
    derandomize=True,
    max_examples=40,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    shape=ZO_HYP,
    density=st.sampled_from([0.05, 0.3, 0.7, 1.0]),
    seed=st.integers(0, 2**31 - 1),
    o=hnp.arrays(np.float64, (24, 3), elements=COORD),
    d=hnp.arrays(np.float64, (24, 3), elements=DIRC),
    aff=st.sampled_from(["identity", "dyadic", "negdet"]),
)
def test_zero_order_property(shape, density, seed, o, d, aff):
    """Hypothesis: small random volumes, rays from half-integer lattices and arbitrary floats."""
    rng = np.random.default_rng(seed)
    vol = cases.random_labels(rng, shape, density)
    if not vol.any():
        vol.flat[0] = 1
    bad = ~np.any(np.abs(d) > 1e-3, axis=1)
    d[bad] = [1.0, 0.0, -0.0]
    kw, affine = AFFINES[aff]
    r = rays.Rays(o, d, np.zeros(len(o)), np.full(len(o), np.inf), ["hypothesis"] * len(o))
    F, _, _ = run_zero_order(cdray, vol, kw=kw, affine=affine, rays=r, context=f"zero_order hypothesis {shape} {aff}")
    _fail(F)


# ------------------------------------------------------------------------------ trilinear

TRILINEAR_CASES = [
    # (volume case, affine, rays per mode)
    ("1x1x1", "identity", 300),
    ("7x1x5", "rotation", 1200),
    ("16^3-blobs", "identity", 2200),
    ("16^3-single-voxels", "spacing", 1200),
    ("24x17x31-blobs", "negdet", 2200),
    ("12x9x10-dense-0.9", "shear", 1500),
    ("13x11x9-blobs-subset-2-4", "dyadic", 1200),
    ("10x12x11-big-labels", "identity", 1000),
    ("260x7x5-far-block", "identity", 600),
]
MODES_T = ("trilinear_center", "trilinear_vertex")


@pytest.mark.parametrize("mode", MODES_T)
@pytest.mark.parametrize("vol_name,aff_name,n", TRILINEAR_CASES, ids=[f"{v}-{a}" for v, a, _ in TRILINEAR_CASES])
def test_trilinear_against_sampled_interpolant(mode, vol_name, aff_name, n):
    volume, labels = LABELS[vol_name]
    kw, affine = AFFINES[aff_name]
    rng = np.random.default_rng(zlib.crc32(f"{mode}/{vol_name}/{aff_name}".encode()))
    mask = volume != 0 if labels is None else np.isin(volume, labels)
    r = rays.standard_mix(rng, volume.shape, n, object_voxels=np.argwhere(mask), margin=1.5)
    extra = world_axis_rays(rng, affine, volume.shape, 100) if aff_name != "identity" else None
    F, hits, strict, field = run_trilinear(
        cdray,
        volume,
        mode,
        labels=labels,
        kw=kw,
        affine=affine,
        rays=r,
        extra_world=extra,
        context=f"{mode} {vol_name} {aff_name}",
    )
    _fail(F)
    if field.nodes.max() < field.thr:
        # e.g. isolated voxels in trilinear_center: vertex values <= 2/8, there is no surface
        assert not any(h.hit.any() for h in hits.values())
    elif vol_name != "1x1x1":
        assert np.isfinite(strict.t).sum() > 0.02 * len(strict.t)


@pytest.mark.parametrize("mode", MODES_T)
def test_trilinear_gray_volume(mode):
    rng = np.random.default_rng(17)
    vol = cases.gray_volume(rng, (15, 13, 14), dtype=np.float64)
    kw, affine = AFFINES["rotation"]
    thr = 80.0
    r = rays.standard_mix(rng, vol.shape, 2000, object_voxels=np.argwhere(vol >= thr), margin=1.5)
    F, hits, _, _ = run_trilinear(
        cdray, vol, mode, threshold=thr, kw=kw, affine=affine, rays=r, context=f"{mode} gray rotation"
    )
    _fail(F)
    assert np.all(hits["cd"].label[hits["cd"].hit] == 1)


@pytest.mark.parametrize("mode", ("zero_order",) + MODES_T)
def test_gray_far_object(mode):
    """A gray scene's distances are clamped at 255: an object 300 samples away must still be
    found exactly, along the long axis and obliquely."""
    vol = np.zeros((320, 4, 5), dtype=np.float32)
    vol[300:303, 1:3, 1:4] = 10.0
    rng = np.random.default_rng(23)
    n = 200  # long oblique rays from the far end aimed at the block's core
    tgt = np.array([301.0, 1.5, 2.0]) + rng.uniform(-0.3, 0.3, size=(n, 3))
    src = np.column_stack([np.full(n, -3.0), rng.uniform(-0.4, 3.4, n), rng.uniform(-0.4, 4.4, n)])
    aimed = rays.Rays(src, (tgt - src) * 10.0 ** rng.uniform(-1, 1, (n, 1)), np.zeros(n), np.full(n, np.inf))
    r = rays.Rays.concat(
        [
            aimed,
            rays.axis_rays(rng, vol.shape, 300),
            rays.random_rays(rng, vol.shape, 600),
            rays.edge_corner_rays(rng, vol.shape, 200),
        ]
    )
    mask = vol >= 5.0
    if mode == "zero_order":
        F, hits, _ = run_zero_order(cdray, vol, threshold=5.0, rays=r, context="gray far zero_order")
    else:
        F, hits, _, _ = run_trilinear(cdray, vol, mode, threshold=5.0, rays=r, context=f"gray far {mode}")
    _fail(F)
    assert mask.any() and all(h.hit[:n].all() for h in hits.values())


@pytest.mark.parametrize("mode", MODES_T)
def test_trilinear_gray_background_value(mode):
    """Samples outside the array take b = vmin (vmin < t) or t - max(|t|, 1): a constant
    volume above the threshold is an object that ends at the array's border, at the point
    where the interpolant between the border sample and b reaches t."""
    vol = np.full((4, 5, 6), 10.0)
    scene = cdray.Scene(vol, mode=mode, threshold=4.0)  # vmin = 10 >= t -> b = 4 - 4 = 0
    o = np.array([[-5.0, 2.0, 2.5]])
    d = np.array([[1.0, 0.0, 0.0]])
    # vertex: f(x) = 10 * (x + 1) on [-1, 0] reaches 4 at x = -0.6.
    # center: vertex values at -1.5: 0, at -0.5: (0 + 10) / 2 = 5 (y, z interior): f = 5 * (x + 1.5),
    # reaches 4 at x = -0.7.
    want = -0.6 if mode == "trilinear_vertex" else -0.7
    for alg in ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg)
        assert h.hit[0], alg
        np.testing.assert_allclose(h.position[0], [want, 2.0, 2.5], atol=1e-7, err_msg=alg)
        np.testing.assert_allclose(h.normal[0], [-1.0, 0.0, 0.0], atol=1e-7, err_msg=alg)


@settings(
    derandomize=True,
    max_examples=25,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    shape=st.tuples(st.integers(1, 5), st.integers(1, 5), st.integers(1, 5)),
    density=st.sampled_from([0.2, 0.5, 0.9]),
    seed=st.integers(0, 2**31 - 1),
    mode=st.sampled_from(MODES_T),
    o=hnp.arrays(np.float64, (16, 3), elements=COORD),
    d=hnp.arrays(np.float64, (16, 3), elements=DIRC),
)
def test_trilinear_property(shape, density, seed, mode, o, d):
    rng = np.random.default_rng(seed)
    vol = cases.random_labels(rng, shape, density, labels=(1, 2))
    if not vol.any():
        vol.flat[0] = 1
    bad = ~np.any(np.abs(d) > 1e-3, axis=1)
    d[bad] = [0.0, 1.0, -0.0]
    r = rays.Rays(o, d, np.zeros(len(o)), np.full(len(o), np.inf), ["hypothesis"] * len(o))
    F, _, _, _ = run_trilinear(cdray, vol, mode, rays=r, context=f"{mode} hypothesis {shape}")
    _fail(F)
