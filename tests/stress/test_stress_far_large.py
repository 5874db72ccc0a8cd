"""Far and large: cameras 1e6 voxels away, a volume whose linear index passes 2**31, the largest
chessboard distance each encoding holds, scenes with a single 1-voxel, ill-conditioned affines.

Large volumes without the memory: ``strided_planes`` builds an ``(nx, ny, nz)`` uint8 view of a
1-D buffer of ``nx + ny + nz`` bytes with strides ``(1, 1, 1)``, so sample ``(x, y, z)`` is
``buf[x + y + z]``: anti-diagonal object planes ``x + y + z = m`` through the whole volume. Only the
prepared grid (one byte per voxel) is real memory. Rays start near the far corner, where linear
offsets are largest, and are limited (``t_max``) to a 64^3 corner crop; the crop is an ordinary
small scene, judged by the references, and the big scene's hits (shifted by the crop origin) are
judged against the crop's reference directly (``reference.checks``).

* fast: 384^3 = 5.7e7 voxels (offsets < 2**26), every mode;
* long (``CDRAY_STRESS=long``): 2048 x 1024 x 1025 = 2 149 580 800 voxels > 2**31 (offsets up
  to 2**31 + 2**21), about 2.2 GB per prepared scene (one at a time), zero_order,
  trilinear_vertex and gray zero_order: 1-3 minutes.

What cannot be tested here: volumes beyond ~3 GB of prepared grid (the budget on this shared
machine), so neither offsets past 2**32 nor the uint16 / uint32 label grids of > 2**31 voxels.
"""

from __future__ import annotations

import gc
import types
import zlib

import numpy as np
import pytest
import stress_lib as S
from reference import cases
from reference import rays as ref_rays
from reference.checks import describer, judge_trilinear, judge_zero_order
from reference.geometry import random_rotation, to_index
from reference.smooth import SmoothField
from reference.trilinear import TrilinearField, first_crossing
from reference.zero_order import brute_zero_order

import cdray

# ------------------------------------------------------------------------------ far cameras
FAR = 1e6


def far_rays(rng, shape, n, dist=FAR):
    """Origins `dist` voxels from the volume centre, aimed at uniform points of the volume; half
    with t_min just before the volume (a camera's near clip), a tenth axis-aligned."""
    nn = np.asarray(shape, float)
    c = (nn - 1) / 2
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    axis = rng.random(n) < 0.1
    ax = rng.integers(0, 3, size=n)
    u[axis] = 0.0
    u[np.flatnonzero(axis), ax[axis]] = rng.choice([-1.0, 1.0], size=int(axis.sum()))
    o = c + dist * u
    target = rng.uniform(-0.5, nn - 0.5, size=(n, 3))
    target[axis] = np.where(u[axis] != 0, c, target[axis])
    d = (target - o) * 10.0 ** rng.uniform(-3, 1, size=(n, 1)) / dist
    t_min = np.where(rng.random(n) < 0.5, (dist - nn.max()) / np.linalg.norm(d, axis=1), 0.0)
    return ref_rays.Rays(o, d, t_min, np.full(n, np.inf), ["far"] * n)


FAR_CASES = [
    ("blobs-20^3", "identity"),
    ("random-16x12x14", "spacing"),
    ("blobs-20^3", "rotation"),
    ("gray-15^3", "negdet"),
]


def _far_volume(name, rng):
    if name == "blobs-20^3":
        return cases.blob_labels(rng, (20, 20, 20), sigma=2.0), None, None
    if name == "random-16x12x14":
        return cases.random_labels(rng, (16, 12, 14), 0.05), None, None
    return cases.gray_volume(rng, (15, 15, 15), sigma=2.0, dtype=np.float64), None, 70.0


#: The far-camera t tolerance, in units of eps * cond(A) * (|o|_inf + extent) / |cos theta|: a ray's
#: origin 1e6 voxels away reaches index space with an error of a few roundings of its coordinates
#: through the inverse map, delta ~ eps * cond(A) * |o| (2.2e-10 voxel at 1e6 voxels, cond 1); the
#: entry parameter then moves by delta / |cos theta| along the ray (theta between the ray and the
#: surface normal: the entry face's, or -grad f), and the core's own arithmetic on t adds about as
#: much. Measured: up to 1.5 of these units in fast mode, 1.4 in long mode (0.55e-9 voxel
#: zero_order, 2.5e-9 trilinear).
FAR_T_UNITS = 4.0
EPS = 2.0**-52
LD = np.longdouble


def far_t_error_units(h, mode, vol, labels, thr, a, ow, dw, tmin):
    """t error of every hit against the exact answer (longdouble), in ``FAR_T_UNITS`` units; NaN
    where not measured (trilinear: near-tangent roots, as in ``stress_lib.trilinear_metrics``)."""
    out = np.full(len(h.hit), np.nan)
    idx = np.flatnonzero(h.hit)
    if not len(idx):
        return out
    oi, di = S.to_index_ld(a, ow[idx], dw[idx])
    dl = np.sqrt(np.sum(di * di, axis=1))
    unit = EPS * np.linalg.cond(a[:3, :3]) * (np.abs(np.asarray(oi, float)).max(axis=1) + max(vol.shape))
    if mode == "zero_order":  # exact entry of the reported voxel's cube, and its face's cos
        v = np.asarray(h.voxel[idx], LD)
        tm = np.asarray(tmin[idx], LD)
        entry = np.full(len(idx), -np.inf, LD)
        cos = np.ones(len(idx))
        for k in range(3):
            dk = di[:, k]
            with np.errstate(divide="ignore", invalid="ignore"):
                tk = np.where(
                    dk != 0, (np.where(dk > 0, v[:, k] - LD(0.5), v[:, k] + LD(0.5)) - oi[:, k]) / dk, -np.inf
                )
            later = tk > entry
            entry = np.where(later, tk, entry)
            cos = np.where(later, np.abs(np.asarray(dk / dl, float)), cos)
        inside = entry < tm  # starts inside: hit at t_min exactly
        entry, cos = np.where(inside, tm, entry), np.where(inside, 1.0, cos)
        err = np.asarray(np.abs(np.asarray(h.t[idx], LD) - entry) * dl, float)
    else:  # the root of the reported cell's polynomial, and the cos of the ray with grad f there
        if mode == "smooth":  # the interpolant of the band a scene of the volume stores
            field = SmoothField.of_scene(cdray.Scene(vol, mode=mode, labels=labels), vol)
        else:
            field = TrilinearField(vol, mode, labels=labels, threshold=thr)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            err = S.trilinear_metrics(h, field, a, ow, dw, tmin)[0][idx]
            rows = np.array([field.labels.index(int(x)) if int(x) in field.labels else 0 for x in h.label[idx]])
            _, g = S._cell_poly_ld(
                field, np.asarray(h.voxel[idx]), rows.astype(np.int64), oi + np.asarray(h.t[idx], LD)[:, None] * di
            )
            cos = np.asarray(np.abs(np.sum(g * di, axis=1)) / (np.sqrt(np.sum(g * g, axis=1)) * dl), float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out[idx] = err * cos / unit
    return out


def far_camera_case(vol_name, aff, mode, tally):
    """The far-camera rays of one volume, affine kind and mode against the references: (failures,
    hits, (volume, labels, threshold, affine, rays)). The test below and bench/stability.py both
    run it."""
    rng = np.random.default_rng(zlib.crc32(f"far/{vol_name}/{aff}/{mode}".encode()))
    vol, labels, thr = _far_volume(vol_name, rng)
    kw, a = S.make_affine(rng, aff, vol.shape)
    assert np.linalg.cond(a[:3, :3]) <= 3.2
    r = far_rays(rng, vol.shape, S.pick(500, 5000))
    F, hits = S.evaluate(
        vol,
        mode,
        labels=labels,
        threshold=thr,
        kw=kw,
        affine=a,
        rays=r,
        context=f"far camera {vol_name} {aff} {mode}",
        tally=tally,
    )
    return F, hits, (vol, labels, thr, a, r)


@pytest.mark.parametrize("mode", S.MODES)
@pytest.mark.parametrize("vol_name,aff", FAR_CASES, ids=[f"{v}-{a}" for v, a in FAR_CASES])
def test_stress_far_camera(vol_name, aff, mode):
    """A camera 1e6 voxels away: every algorithm agrees with the references, and every hit's t is
    within ``FAR_T_UNITS`` x eps x cond(A) x (|o| + extent) / |cos theta| of the exact answer (see
    there: about 1e-9 voxel for a head-on hit). The references' contact margins (1e-9 voxel for a
    touch, 1e-7 voxel for an interior crossing, ``reference.zero_order``) stay above the origin's
    rounding, 2.2e-10 x cond(A) voxel, for the affines here (cond(A) <= 3.2)."""
    F, hits, (vol, labels, thr, a, r) = far_camera_case(vol_name, aff, mode, S.TALLY)
    S.fail_report(F)
    if not hits:
        return  # a gray volume in mode smooth: refused, as evaluate checked
    assert np.mean(hits["fvt"].hit) < 0.98
    if mode != "trilinear_center":  # sparse labels have little center-mode surface
        assert np.mean(hits["fvt"].hit) > 0.05
    ow, dw, tmin, _ = S.world_rays(a, S.sanitize_rays(r, a))
    for alg, h in hits.items():
        units = far_t_error_units(h, mode, vol, labels, thr, a, ow, dw, tmin)
        bad = np.flatnonzero(~(np.nan_to_num(units, nan=0.0) <= FAR_T_UNITS))
        assert not len(bad), (
            f"{alg}: {len(bad)} far hits with a t error above {FAR_T_UNITS} units, worst {np.nanmax(units):.3g}; "
            f"first ray: origin={ow[bad[0]].tolist()} direction={dw[bad[0]].tolist()} t={h.t[bad[0]]!r}"
        )


# ----------------------------------------------------------------- > 2**31 voxels, strided
def strided_planes(shape, planes):
    """uint8 view (strides 1, 1, 1) of a buffer: sample (x, y, z) = buf[x + y + z]."""
    buf = np.zeros(int(sum(shape)), np.uint8)
    for m, label in planes:
        buf[m] = label
    return np.lib.stride_tricks.as_strided(buf, shape=shape, strides=(1, 1, 1)), buf


def _corner_crop(shape, size):
    return np.array([max(0, s - size) for s in shape])


def _crop_volume(buf, lo, size, shape):
    hi = np.minimum(lo + size, shape)
    x, y, z = np.meshgrid(*[np.arange(a, b) for a, b in zip(lo, hi, strict=True)], indexing="ij")
    return buf[x + y + z]


def _crop_rays(rng, lo, size, shape, n, mode):
    """Index-space rays inside the crop, kept >= 6 voxels from its inner faces (where the crop
    differs from the big volume) by t_max."""
    shape = np.asarray(shape, float)
    inner = lo + 6.0
    outer = shape + 0.5
    o = rng.uniform(inner + 2, shape - 1, size=(n, 3))
    o = np.where(rng.random((n, 3)) < 0.2, np.round(o * 2) / 2, o)
    d = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-1, 1, size=(n, 1))
    d = np.where(rng.random((n, 3)) < 0.1, 0.0, d)
    # half of them in the last z slice (the largest linear offsets: z * nx * ny), nearly in-plane
    last = rng.random(n) < 0.5
    o[last, 2] = shape[2] - 1 + rng.uniform(-0.4, 0.4, size=int(last.sum()))
    d[last, 2] = np.where(rng.random(int(last.sum())) < 0.5, 0.0, d[last, 2] * 1e-3)
    d[~np.any(d != 0, axis=1)] = [1.0, -1.0, 0.5]
    with np.errstate(divide="ignore"):
        t_hi = np.where(d > 0, (outer - o) / d, np.where(d < 0, (inner - o) / d, np.inf)).min(axis=1)
    return o, d, np.zeros(n), t_hi


def _shifted(h, shift):
    ishift = shift.astype(np.int64)
    return types.SimpleNamespace(
        hit=h.hit,
        t=h.t,
        position=h.position - shift,
        normal=h.normal,
        label=h.label,
        voxel=np.where(h.hit[:, None], h.voxel - ishift, h.voxel),
        steps=h.steps,
    )


def check_big_scene(vol, buf, mode, n_rays, *, threshold=None, crop=64, seed=0):
    """Cast rays near the far corner of the big strided scene; judge against the crop reference."""
    shape = vol.shape
    rng = np.random.default_rng(seed)
    lo = _corner_crop(shape, crop)
    cvol = _crop_volume(buf, lo, crop, shape)
    o, d, tmin, tmax = _crop_rays(rng, lo, crop, shape, n_rays, mode)
    scene = cdray.Scene(vol, mode=mode, threshold=threshold)
    smooth_field = SmoothField.of_scene(scene, vol, lo, crop) if mode == "smooth" else None
    shift = lo.astype(float)
    oc = o - shift
    hits = {alg: scene.cast(o, d, algorithm=alg, t_min=tmin, t_max=tmax) for alg in S.ALGORITHMS}
    offsets = {
        alg: int(np.max(np.where(h.hit, h.voxel[:, 0] + shape[0] * (h.voxel[:, 1] + shape[1] * h.voxel[:, 2]), 0)))
        for alg, h in hits.items()
    }
    del scene
    gc.collect()
    shifted = {alg: _shifted(h, shift) for alg, h in hits.items()}
    eye = np.eye(4)
    fails = {}
    if mode == "zero_order":
        mask = cvol >= threshold if threshold is not None else cvol != 0
        ref = brute_zero_order(mask, oc, d, eye, tmin, tmax, index_space=True)
        lab = np.where(mask, 1 if threshold is not None else cvol.astype(np.int64), 0)

        def expected(i):
            return (
                f"crop reference: first interior voxel {(ref.first_voxel[i] + lo).tolist()} at t={ref.t_interior[i]!r}"
            )

        desc = describer(o, d, tmin, tmax, oc, d, hits, expected)
        for alg, h in shifted.items():
            F = judge_zero_order(h, ref, lab, eye, oc, d, f"big {shape} {mode} {alg}", desc)
            if F:
                fails[alg] = F.report()
    else:
        field = smooth_field or TrilinearField(cvol, mode, threshold=threshold)
        eps_f = 1e-6 * field.scale
        strict = first_crossing(field, oc, d, tmin, tmax, level=field.thr + eps_f)

        def expected(i):
            return f"crop reference first crossing t={strict.t[i]!r}"

        desc = describer(o, d, tmin, tmax, oc, d, hits, expected)
        for alg, h in shifted.items():
            F = judge_trilinear(h, field, eye, oc, d, oc, d, tmin, tmax, f"big {shape} {mode} {alg}", desc, strict)
            if F:
                fails[alg] = F.report()
    nhit = int(np.sum(hits["fvt"].hit))
    return fails, nhit, offsets


def _planes(shape, rng, k=5, label=3):
    """Groups of three consecutive anti-diagonal planes (a slab ~1.7 voxels thick: thin planes have
    no trilinear_center surface) near the far corner."""
    top = int(sum(shape)) - 3
    ms = set()
    for m in top - rng.integers(6, 150, size=k):
        ms.update((int(m), int(m) + 1, int(m) + 2))
    return [(m, label) for m in sorted(ms)]


BIG_FAST = (384, 384, 384)
BIG_LONG = (2048, 1024, 1025)  # 2 149 580 800 voxels > 2**31


@pytest.mark.parametrize("mode", S.MODES)
def test_stress_big_strided_scene(mode):
    shape = BIG_LONG if S.LONG else BIG_FAST
    if S.LONG and mode in ("trilinear_center", "smooth"):
        shape = BIG_FAST  # one > 2**31 scene per kind keeps the long run within minutes
    rng = np.random.default_rng(31)
    vol, buf = strided_planes(shape, _planes(shape, rng))
    fails, nhit, offsets = check_big_scene(vol, buf, mode, S.pick(200, 400), seed=zlib.crc32(mode.encode()))
    assert not fails, "\n".join(fails.values())
    assert nhit > 20, f"only {nhit} hits"
    if shape == BIG_LONG:
        assert max(offsets.values()) > 2**31, offsets  # hits really at linear offsets beyond 2**31


@pytest.mark.skipif(not S.LONG, reason="long mode only (CDRAY_STRESS=long): a 2.2 GB gray scene")
def test_stress_big_strided_gray_scene():
    rng = np.random.default_rng(32)
    vol, buf = strided_planes(BIG_LONG, [(m, 200) for m, _ in _planes(BIG_LONG, rng)])
    fails, nhit, offsets = check_big_scene(vol, buf, "zero_order", 400, threshold=100.0, seed=7)
    assert not fails, "\n".join(fails.values())
    assert nhit > 20 and max(offsets.values()) > 2**31, (nhit, offsets)


# --------------------------------------------------------------- largest chessboard distance
def simulate_cd_steps(objects_x, x0, direction, n, clamp):
    """Steps of the zero_order CD traversal of an x-axis ray in a (n, 1, 1) line volume from
    voxel x0 (inside) to the first object: jumps of min(d, clamp), d = distance to the nearest
    object."""
    obj = np.asarray(sorted(objects_x))
    x, steps = x0, 0
    while 0 <= x < n:
        steps += 1
        d = int(np.min(np.abs(obj - x)))
        if d == 0:
            return steps, x
        x += direction * min(d, clamp)
    return steps, None


@pytest.mark.parametrize("storage", ["uint8", "uint16", "gray"])
def test_stress_distance_clamp_line(storage):
    """Line volumes (n, 1, 1) with objects far apart: the CD step counts match a simulation with
    the encoding's clamp of the jump exactly (uint8 labels: 127, uint16: 32767, gray: 253) -- and
    no other clamp -- and every hit is exact.

    Found by this suite (gray): the distance transform's row chain computes ``d + 1`` in the code
    type, and for the gray grid (``L = 0``, ``cap = 255``) 255 + 1 wraps to 0 in uint8, so the
    distances of a gray scene are a sawtooth (..., 254, 255, 255, 1, 2, ...) instead of clamping
    at 255: safe (never larger than the truth, as far as this suite found) but far shorter jumps.
    Minimal reproducer: float32 volume (1101, 1, 1) with 1.0 at x = 0 and x = 1100, threshold
    0.5, ray origin (1, 0, 0) direction (1, 0, 0), cd: 40 steps; distances clamped at 255 give 13
    (the uint8 label scene of the same mask takes 16 with its clamp of 128)."""
    # the largest jump the encoding holds (grid.hpp): codes L + 1 + n up to the cap (uint8 labels:
    # L = 127, cap 255; uint16: L = 32767, cap 65535; gray: 1 + n up to 254)
    clamp, label = {"uint8": (127, 5), "uint16": (32767, 300), "gray": (253, 1)}[storage]
    # distances grow from both ends of a gap, so only gaps longer than 2 x clamp reach the clamp
    gaps = [1, 2, 127, 128, 129, 255, 256, 257, 383, 384, 385, 511, 640, 700, 769, 1023, 1100, 1300]
    if storage == "uint16":
        gaps = [3, 40000, 65537, 98306, 140000]
    xs = [0]
    for g in gaps:
        xs.append(xs[-1] + g)
    n = xs[-1] + 1
    vol = np.zeros((n, 1, 1), np.uint16 if storage == "uint16" else np.uint8)
    vol[xs, 0, 0] = label
    if storage == "gray":
        scene = cdray.Scene(vol.astype(np.float32), threshold=0.5)
    else:
        scene = cdray.Scene(vol)
        assert scene.storage_dtype == np.dtype(storage)
    # rays from just after each object towards the next (and back), starting inside; and, in
    # gaps longer than 4 x clamp, from the middle where every jump is the clamp: k*clamp and
    # k*clamp + 1 voxels before the next object tell the clamp from clamp - 1 and clamp + 1
    o, dirs = [], []
    for i in range(len(xs) - 1):
        left, right = xs[i], xs[i + 1]
        starts = [(1, left + 1), (-1, right - 1)] if right - left >= 2 else []
        if right - left > 4 * clamp:
            for k in (2, 3):
                for extra in (0, 1):
                    starts += [(1, right - k * clamp - extra), (-1, left + k * clamp + extra)]
        for direction, start in starts:
            o.append([start - 0.25 * direction, 0.0, 0.0])
            dirs.append([float(direction), 0.0, 0.0])
    o, dirs = np.array(o), np.array(dirs)
    alternatives = {clamp - 1, clamp + 1, 10**9}
    sims = {
        c: [
            simulate_cd_steps(xs, int(round(oo[0] + 0.25 * dd[0])), int(dd[0]), n, c)
            for oo, dd in zip(o, dirs, strict=True)
        ]
        for c in {clamp} | alternatives
    }
    for c in alternatives:
        assert [s for s, _ in sims[c]] != [s for s, _ in sims[clamp]], f"the gaps do not tell clamp {c} from {clamp}"
    for alg in ("cd", "cd_tabulated", "cd_scaled"):
        h = scene.cast(o, dirs, algorithm=alg)
        want_x = np.array([x for _, x in sims[clamp]], float)
        assert h.hit.all(), alg
        np.testing.assert_array_equal(h.voxel[:, 0], want_x.astype(int), err_msg=alg)
        np.testing.assert_array_equal(h.t, np.abs(want_x - dirs[:, 0] * 0.5 - o[:, 0]), err_msg=alg)
        got = h.steps.tolist()
        exp = [s for s, _ in sims[clamp]]
        assert got == exp, f"{alg}: steps {got} != simulated with clamp {clamp}: {exp}"
    for alg in ("fvt", "octree"):
        h = scene.cast(o, dirs, algorithm=alg)
        np.testing.assert_array_equal(h.voxel[:, 0], [x for _, x in sims[clamp]], err_msg=alg)


@pytest.mark.parametrize("mode", S.MODES)
def test_stress_huge_empty_region(mode):
    """A 300^3 uint8 volume with three object voxels (corners and centre): chessboard distances
    up to 150 clamp at 128 and every algorithm is still exact against brute force."""
    n = 300
    vol = np.zeros((n, n, n), np.uint8)
    vol[0, 0, 0] = vol[n - 1, n - 1, n - 1] = 2
    vol[150, 150, 150] = 1
    if mode != "zero_order":  # a 2x2x2 block: a lone voxel has no trilinear_center surface
        vol[150:152, 150:152, 150:152] = 1
    rng = np.random.default_rng(300)
    m = S.pick(300, 3000)
    c = np.full(3, 150.0 if mode == "zero_order" else 150.5)
    o = c + rng.normal(size=(m, 3)) * 200
    tgt = c + rng.uniform(-0.4, 0.4, size=(m, 3))
    r = ref_rays.Rays.concat([ref_rays._mk(o, tgt - o, "far-empty"), ref_rays.random_rays(rng, vol.shape, m // 3, 2.0)])
    F, hits = S.evaluate(vol, mode, rays=r, context=f"300^3 three voxels {mode}", tally=S.TALLY)
    S.fail_report(F)
    assert hits["cd"].hit.sum() > m // 2
    assert hits["cd"].steps.max() < 40  # jumps of up to 128, not one voxel at a time


SINGLE = [
    ((1, 1, 1), (0, 0, 0)),
    ((64, 64, 64), (0, 0, 0)),
    ((64, 64, 64), (31, 32, 33)),
    ((64, 64, 64), (63, 0, 63)),
    ((1, 64, 1), (0, 40, 0)),
    ((40, 1, 33), (39, 0, 0)),
]


@pytest.mark.parametrize("mode", S.MODES)
@pytest.mark.parametrize("shape,pos", SINGLE, ids=[f"{s}@{p}" for s, p in SINGLE])
def test_stress_single_one_voxel(shape, pos, mode):
    """Scenes with a single object voxel: in zero_order that voxel is the only 1-cell; in the
    trilinear modes its 26 neighbours are 1-cells too but only vertex mode has a surface."""
    vol = np.zeros(shape, np.uint8)
    vol[pos] = 9
    rng = np.random.default_rng(zlib.crc32(f"{shape}{pos}{mode}".encode()))
    r = S.mixed_rays(rng, mode, shape, S.pick(300, 3000), np.array([pos]))
    # plus rays aimed exactly at the voxel (centre, faces, edges, corners)
    aim = np.array(pos) + rng.choice([-0.5, 0.0, 0.5], size=(60, 3))
    oo = aim + rng.normal(size=(60, 3)) * 30
    r = ref_rays.Rays.concat([r, ref_rays._mk(oo, aim - oo, "at-voxel")])
    F, hits = S.evaluate(vol, mode, rays=r, context=f"single voxel {shape}@{pos} {mode}", tally=S.TALLY)
    S.fail_report(F)
    if mode == "trilinear_center":
        assert not any(h.hit.any() for h in hits.values())
    else:
        assert hits["fvt"].hit.any()


# -------------------------------------------------------------- ill-conditioned rotated affines
@pytest.mark.parametrize("aniso", [1e3, 1e6])
def test_stress_ill_conditioned_affine(aniso):
    """Rotated spacings with anisotropy 1e3 / 1e6: the world -> index map loses
    ~cond * eps * |x| voxel, so the zero_order judgement uses contact margins scaled by that
    noise (brute force with eps_depth = eps_touch = 1e3 x noise); no interior voxel may be
    skipped and every reported voxel must be touched within it."""
    rng = np.random.default_rng(int(aniso))
    vol = cases.blob_labels(rng, (14, 12, 13), sigma=1.5)
    mask = vol != 0
    a = np.eye(4)
    a[:3, :3] = random_rotation(rng) @ np.diag([1.0, aniso**0.5, 1.0 / aniso**0.5])
    a[:3, 3] = a[:3, :3] @ rng.uniform(-10, 10, 3)
    scene = cdray.Scene(vol, affine=a)
    r = S.mixed_rays(rng, "zero_order", vol.shape, S.pick(1500, 15000), np.argwhere(mask))
    r = S.sanitize_rays(r, a)
    ow, dw = r.o @ a[:3, :3].T + a[:3, 3], r.d @ a[:3, :3].T
    oi, di = to_index(a, ow, dw)
    cond = np.linalg.cond(a[:3, :3])
    noise = float(cond * 2.2e-16 * (np.abs(oi).max() + max(vol.shape)))
    eps = max(1e-9, 1e3 * noise)
    ref = brute_zero_order(mask, ow, dw, a, r.t_min, r.t_max, eps_depth=eps, eps_touch=eps)
    from reference.zero_order import voxel_contact

    bad = {}
    for alg in S.ALGORITHMS:
        h = scene.cast(ow, dw, algorithm=alg, t_min=r.t_min, t_max=r.t_max)
        tol = ref.tol_t + eps / np.linalg.norm(di, axis=1)
        skipped = np.isfinite(ref.t_interior) & (~h.hit | (np.where(h.hit, h.t, np.inf) > ref.t_interior + tol))
        hv = np.flatnonzero(h.hit)
        c = voxel_contact(oi[hv], di[hv], h.voxel[hv], r.t_min[hv], r.t_max[hv], eps_touch=eps)
        untouched = hv[~c["touch"] | ~mask[tuple(np.clip(h.voxel[hv], 0, np.array(vol.shape) - 1).T)]]
        if skipped.any() or len(untouched):
            i = int(np.flatnonzero(skipped)[0]) if skipped.any() else int(untouched[0])
            bad[alg] = (
                f"{int(skipped.sum())} skipped, {len(untouched)} untouched (noise {noise:.2g}); first: ray {i} "
                f"origin={ow[i].tolist()} direction={dw[i].tolist()} t_min={r.t_min[i]!r} t_max={r.t_max[i]!r}: "
                f"hit={h.hit[i]} t={h.t[i]!r} voxel={h.voxel[i].tolist()}; reference first interior voxel "
                f"{ref.first_voxel[i].tolist()} at t={ref.t_interior[i]!r}"
            )
    assert not bad, f"affine cond {cond:.3g}:\n" + "\n".join(f"{k}: {v}" for k, v in bad.items())


def test_stress_gray_distance_overestimate_minimal():
    """Found by this suite (long mode, a gray plateau scene): the gray grid's distance to the
    nearest object sample can be too LARGE, so the CD variants jump over an object voxel. Mechanism
    (the transform's first pass, gray grid L = 0, cap = 255): for the first row holding an object,
    the neighbour rows of the previous row / slice are all at the cap, 255 + 1 wraps to 0 in uint8,
    the resulting 0 suppresses the row's own serial chain (object at x -> 1 at x + 1) and the voxel
    keeps its initial code 255; the second pass only sees that object through the next rows, so
    the voxel right of it ends at 2 instead of 1. Minimal reproducer: float32 (2, 4, 1), samples 1.0
    at (0, 1, 0) and (1, 3, 0) (the second only widens the clip box), threshold 0.5, zero_order;
    ray origin (1, 1, 0), direction (-1, 0, 0): fvt and octree hit voxel (0, 1, 0) at t = 0.5,
    cd / cd_tabulated / cd_scaled miss. The uint8 label scene of the same mask is right."""
    vol = np.zeros((2, 4, 1), np.float32)
    vol[0, 1, 0] = vol[1, 3, 0] = 1.0
    scene = cdray.Scene(vol, threshold=0.5)
    for alg in S.ALGORITHMS:
        h = scene.cast([[1.0, 1.0, 0.0]], [[-1.0, 0.0, 0.0]], algorithm=alg)
        assert (bool(h.hit[0]), float(h.t[0]), h.voxel[0].tolist()) == (True, 0.5, [0, 1, 0]), (
            f"{alg}: hit={h.hit[0]} t={h.t[0]} voxel={h.voxel[0].tolist()}"
        )


@pytest.mark.parametrize("storage", ["gray", "uint8", "uint16"])
def test_stress_distance_never_overestimated(storage):
    """The stored distance of a background voxel 6-adjacent to an object is 1: a ray from that
    voxel's centre to the object's centre passes the two interiors only, and every algorithm hits
    the object at t = 0.5 (|d| = 1). Random small masks of every density; a distance overestimated
    anywhere next to an object makes the CD variants jump over it."""
    rng = np.random.default_rng({"gray": 1, "uint8": 2, "uint16": 3}[storage])
    bad = []
    for _ in range(S.pick(500, 5000)):
        shape = tuple(int(x) for x in rng.integers(1, 11, size=3))
        mask = rng.random(shape) < rng.choice([0.02, 0.08, 0.3])
        # empty leading rows / slices half of the time: the transform's passes start there
        if rng.random() < 0.7:
            mask[:, : int(rng.integers(0, shape[1])), :] = False
            mask[:, :, : int(rng.integers(0, shape[2]))] = False
        if not mask.any():
            continue
        if storage == "gray":
            scene = cdray.Scene(np.where(mask, 7.0, -1.0).astype(np.float32), threshold=0.0)
        else:
            scene = cdray.Scene(mask.astype(np.uint16) * (3 if storage == "uint8" else 1000))
        o, d, want = [], [], []
        for v in np.argwhere(~mask):
            for ax in range(3):
                for sgn in (-1, 1):
                    w = v.copy()
                    w[ax] += sgn
                    if 0 <= w[ax] < shape[ax] and mask[tuple(w)]:
                        o.append(v.astype(float))
                        dd = np.zeros(3)
                        dd[ax] = sgn
                        d.append(dd)
                        want.append(w)
        if not o:
            continue
        o, d, want = np.array(o), np.array(d), np.array(want)
        for alg in S.ALGORITHMS:
            h = scene.cast(o, d, algorithm=alg)
            wrong = ~h.hit | (h.t != 0.5) | np.any(h.voxel != want, axis=1)
            if wrong.any():
                i = int(np.flatnonzero(wrong)[0])
                bad.append(
                    f"{alg}: mask {shape} objects {np.argwhere(mask).tolist()[:12]}: ray origin {o[i].tolist()} "
                    f"direction {d[i].tolist()} -> hit={h.hit[i]} t={h.t[i]} voxel={h.voxel[i].tolist()}, "
                    f"expected {want[i].tolist()} at t=0.5 ({int(wrong.sum())} such rays)"
                )
    assert not bad, f"{len(bad)} (algorithm, mask) pairs wrong; first:\n" + "\n".join(bad[:4])
