"""Degenerate rays: exact zeros of both signs, 1e-300 and subnormal components, lattice-exact axis /
face-diagonal / space-diagonal rays through voxel corners and edges, origins exactly on faces,
edges, corners, on the domain boundary, inside the volume and inside an object.

* ``test_stress_special_rays``: ``stress_lib.special_rays`` (all of the kinds above) on a few
  scenes per mode, judged by the references;
* regressions with exact expectations: CD3 with a subnormal direction component, the start-inside
  hit at exactly ``t_min``, ``t`` inside ``[t_min, t_max]``;
* invariances that must hold bit for bit: flipping the sign of a zero component, scaling the
  direction by a power of two (t scales exactly), and a 1e-300 component vs an exact zero from a
  voxel centre (same voxel, same t to 1e-12).

Fast: ~600 special rays per scene; long: 6000.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
import stress_lib as S
from reference import cases

import cdray

N_SPECIAL = S.pick(600, 6000)


def _scenes():
    rng = np.random.default_rng(1234)
    return {
        "labels-9x7x8": (cases.random_labels(rng, (9, 7, 8), 0.12), None, None, "identity"),
        "blobs-12^3-rotation": (cases.blob_labels(rng, (12, 12, 12), sigma=1.5), None, None, "rotation"),
        "slab-10x1x9-aniso": (cases.random_labels(rng, (10, 1, 9), 0.3), None, None, "aniso"),
        "gray-8x9x7-negdet": (cases.gray_volume(rng, (8, 9, 7), sigma=1.2, dtype=np.float64), None, 60.0, "negdet"),
        "single-voxel-5^3": (np.pad(np.ones((1, 1, 1), np.uint8), 2), None, None, "identity"),
    }


SCENES = _scenes()


def special_rays_case(scene, mode, tally):
    """The special rays of one scene and mode against the references: (failures, hits) of
    stress_lib.evaluate. The test below and bench/stability.py both run it."""
    vol, labels, thr, aff = SCENES[scene]
    rng = np.random.default_rng(zlib.crc32(f"{scene}/{mode}".encode()))
    kw, a = S.make_affine(rng, aff, vol.shape)
    r = S.special_rays(rng, vol.shape, N_SPECIAL, mode)
    return S.evaluate(
        vol,
        mode,
        labels=labels,
        threshold=thr,
        kw=kw,
        affine=a,
        rays=r,
        context=f"special rays {scene} {mode}",
        tally=tally,
    )


@pytest.mark.parametrize("mode", S.MODES)
@pytest.mark.parametrize("scene", list(SCENES))
def test_stress_special_rays(scene, mode):
    F, _ = special_rays_case(scene, mode, S.TALLY)
    S.fail_report(F)


# ------------------------------------------------------------------------- exact regressions
def _three_voxels():
    v = np.zeros((12, 5, 5), np.uint8)
    v[6, 2, 2] = 1  # on the ray path
    v[0, 0, 0] = 2  # these two only widen the clip box, so the ray has to step to reach (6, 2, 2)
    v[11, 4, 4] = 2
    return v


@pytest.mark.parametrize("component", [1e-310, -1e-310, 5e-324, -5e-324, 4e-309])
@pytest.mark.parametrize("algorithm", S.ALGORITHMS)
def test_stress_subnormal_direction_component(algorithm, component):
    """A direction component so small that its reciprocal overflows (|r| < 2**-1024 relative to
    the largest component) must behave like an exact zero: the ray along x at y = 2, z = 2 enters
    voxel (6, 2, 2) at x = 5.5, t = 8.5.

    Found by this suite: cd_scaled (CD3) keeps p~_k = p_k / r_k = p_k * inf (inf, or NaN when
    p_k = 0) as its control variable, its exit-time comparisons go NaN and the ray is ended after
    its first cell: a miss."""
    scene = cdray.Scene(_three_voxels())
    o = np.array([[-3.0, 2.0, 2.0], [-3.0, 2.25, 2.0], [-3.0, 1.5001, 2.0]])
    d = np.array([[1.0, component, 0.0], [1.0, component, 0.0], [1.0, 0.0, component]])
    h = scene.cast(o, d, algorithm=algorithm)
    got = [(bool(h.hit[i]), float(h.t[i]), h.voxel[i].tolist()) for i in range(len(o))]
    want = [(True, 8.5, [6, 2, 2])] * len(o)
    assert got == want, f"{algorithm}, component {component!r}: got {got}, expected {want}"


@pytest.mark.parametrize("mode", S.MODES)
def test_stress_subnormal_direction_trilinear(mode):
    """The same ray in the trilinear modes: every algorithm agrees with fvt."""
    v = np.zeros((12, 6, 6), np.uint8)
    v[5:8, 1:4, 1:4] = 1
    v[0, 0, 0] = v[11, 5, 5] = 2
    scene = cdray.Scene(v, mode=mode)
    o = np.array([[-3.0, 2.0, 2.0], [-3.0, 2.25, 2.0]])
    d = np.array([[1.0, 1e-310, 0.0], [1.0, 0.0, -5e-324]])
    base = scene.cast(o, d, algorithm="fvt")
    assert base.hit.all()
    for alg in S.ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg)
        assert h.hit.tolist() == base.hit.tolist() and np.array_equal(h.t, base.t), (
            f"{mode}/{alg}: hit={h.hit} t={h.t}, fvt: hit={base.hit} t={base.t}"
        )


def test_stress_start_inside_hits_at_exactly_t_min():
    """docs/api.md: a ray whose point at t_min lies inside an object hits at t = t_min. Found by
    this suite: the core scales the direction by 1/max|d| and t back by max|d|, so about one start
    in ten comes back 1 ulp off t_min, half of them below it (outside [t_min, t_max])."""
    scene = cdray.Scene(np.ones((4, 4, 4), np.uint8))
    o = np.array([[2.0653401917128202, 1.1667642719373115, 0.40528951506723365]])
    d = np.array([[-0.950317593345467, -2.707513084030528, 0.4794327203776471]])
    t_min = 0.05312689498442383
    for alg in S.ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg, t_min=t_min)
        assert h.hit[0] and h.t[0] == t_min, f"{alg}: t={h.t[0]!r}, expected exactly t_min={t_min!r}"


@pytest.mark.parametrize("mode", S.MODES)
def test_stress_hit_t_inside_window(mode):
    """Every hit lies in [t_min, t_max] exactly (not just within rounding), for windows that cut
    through objects and starts inside objects."""
    rng = np.random.default_rng(77)
    vol = cases.blob_labels(rng, (14, 13, 12), sigma=1.6)
    scene = cdray.Scene(vol, mode=mode)
    n = S.pick(3000, 30000)
    o = rng.uniform(-0.5, np.array(vol.shape) - 0.5, size=(n, 3))
    d = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-2, 2, size=(n, 1))
    # windows independent of the direction's scale (t_min = k / max|d| would round-trip the core's
    # internal t * max|d| / max|d| exactly far more often than an arbitrary t_min does)
    t_min = rng.uniform(0, 3, size=n) / np.abs(d).max(axis=1) * rng.uniform(0.5, 1.5, size=n)
    t_max = t_min + rng.uniform(0, 4, size=n) / np.abs(d).max(axis=1) * rng.uniform(0.5, 1.5, size=n)
    t_max[::5] = t_min[::5]  # zero-length windows: a hit must be at exactly t_min
    bad = {}
    for alg in S.ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg, t_min=t_min, t_max=t_max)
        out = h.hit & ~((h.t >= t_min) & (h.t <= t_max))
        if out.any():
            i = int(np.flatnonzero(out)[0])
            bad[alg] = (
                f"{int(out.sum())} of {int(h.hit.sum())} hits outside the window; first: origin="
                f"{o[i].tolist()} direction={d[i].tolist()} t_min={t_min[i]!r} t_max={t_max[i]!r} "
                f"-> t={h.t[i]!r}"
            )
    assert not bad, "\n".join(f"{k}: {v}" for k, v in bad.items())


# ------------------------------------------------------------------------------ invariances
def _same(h1, h2, what):
    for name in ("hit", "label", "voxel", "steps"):
        a, b = getattr(h1, name), getattr(h2, name)
        assert np.array_equal(a, b), (
            f"{what}: {name} differs at rays "
            f"{np.flatnonzero(np.any(np.atleast_2d((a != b).T).T, axis=-1) if a.ndim > 1 else a != b)[:5]}"
        )
    for name in ("t", "position", "normal"):
        a, b = getattr(h1, name), getattr(h2, name)
        assert np.array_equal(a, b, equal_nan=True), f"{what}: {name} differs"


def _zero_rays(rng, shape, n, mode):
    r = S.special_rays(rng, shape, n, mode)
    keep = np.any(r.d == 0, axis=1)
    return r.o[keep], r.d[keep]


@pytest.mark.parametrize("mode", S.MODES)
def test_stress_signed_zero_symmetry(mode):
    """-0.0 and +0.0 direction components give bit-identical answers (identity affine, so the
    zero reaches the traversal unchanged)."""
    rng = np.random.default_rng(5)
    vol = cases.random_labels(rng, (9, 8, 7), 0.15)
    scene = cdray.Scene(vol, mode=mode)
    o, d = _zero_rays(rng, vol.shape, S.pick(1500, 15000), mode)
    flipped = np.where(d == 0, np.copysign(0.0, -np.copysign(1.0, d)), d)
    assert np.any(np.signbit(flipped) != np.signbit(d))
    for alg in S.ALGORITHMS:
        h1, h2 = scene.cast(o, d, algorithm=alg), scene.cast(o, flipped, algorithm=alg)
        for name in ("hit", "t", "label", "voxel", "steps"):
            assert np.array_equal(getattr(h1, name), getattr(h2, name), equal_nan=name == "t"), f"{alg}: {name}"
        assert np.array_equal(h1.position, h2.position, equal_nan=True), alg
        assert np.all((h1.normal == h2.normal) | (np.isnan(h1.normal) & np.isnan(h2.normal))), alg


@pytest.mark.parametrize("k", [-960, -300, -52, 53, 300, 1000])
@pytest.mark.parametrize("mode", S.MODES)
def test_stress_power_of_two_direction_scaling(mode, k):
    """(o, d * 2**k) is the same ray with t / 2**k: every output bit-identical, t scaled exactly
    (the core normalises the direction by its largest component)."""
    rng = np.random.default_rng(5000 + k)
    vol = cases.blob_labels(rng, (10, 11, 9), sigma=1.4)
    scene = cdray.Scene(vol, mode=mode)
    r = S.mixed_rays(rng, mode, vol.shape, S.pick(400, 4000))
    r = S.sanitize_rays(r, np.eye(4))
    o, d = r.o, r.d
    scale = np.ldexp(1.0, k)
    ok = np.all(np.isfinite(d * scale), axis=1) & np.all(
        (d == 0) | (np.abs(d * scale) >= 2.2250738585072014e-308), axis=1
    )
    o, d = o[ok], d[ok]
    # A direction too short for the ray's distance to the volume may be refused (ValueError: its
    # t would overflow), but only when t could come near overflow: when sqrt(3) x the max-norm
    # distance to the farthest corner of the domain (index -1.5 .. n + 0.5, identity affine),
    # over the largest direction component -- a bound of any hit's t -- exceeds 2**990 (1e298).
    # Every other ray must be accepted.
    lo, hi = np.full(3, -1.5), np.asarray(vol.shape, float) + 0.5
    far = np.maximum(np.abs(o - lo), np.abs(o - hi)).max(axis=1)
    t_bound = np.sqrt(3.0) * far / (np.abs(d).max(axis=1) * scale)
    must = t_bound <= 2.0**990
    scene.cast(o[must], d[must] * scale)  # raises if any of them is refused
    keep = list(np.flatnonzero(must))
    for i in np.flatnonzero(~must):
        try:
            scene.cast(o[i : i + 1], d[i : i + 1] * scale)
            keep.append(i)
        except ValueError as exc:
            assert "too short" in str(exc), exc
    o, d = o[np.sort(keep)], d[np.sort(keep)]
    assert len(o) >= 20, f"only {len(o)} rays left at scale 2**{k}"
    for alg in S.ALGORITHMS:
        h1 = scene.cast(o, d, algorithm=alg)
        h2 = scene.cast(o, d * scale, algorithm=alg)
        fin = np.isfinite(h1.t / scale)
        h1t = np.where(fin, h1.t / scale, h1.t)
        assert np.array_equal(h1.hit, h2.hit), f"{alg}: hit differs"
        assert np.array_equal(np.where(fin, h1t, 0), np.where(fin, h2.t, 0)), f"{alg}: t not scaled exactly"
        for name in ("label", "voxel", "steps"):
            assert np.array_equal(getattr(h1, name), getattr(h2, name)), f"{alg}: {name}"
        assert np.array_equal(h1.position, h2.position, equal_nan=True), f"{alg}: position"
        assert np.array_equal(h1.normal, h2.normal, equal_nan=True), f"{alg}: normal"


@pytest.mark.parametrize("eps", [1e-300, 1e-200, 1e-100, 1e-30])
@pytest.mark.parametrize("mode", S.MODES)
def test_stress_tiny_component_equals_zero(mode, eps):
    """From voxel centres (no face, edge or corner contact possible within the volume), a
    component of 1e-300 next to O(1) components must give the voxel and t of an exact zero."""
    rng = np.random.default_rng(3)
    vol = cases.random_labels(rng, (11, 9, 10), 0.1)
    scene = cdray.Scene(vol, mode=mode)
    n = S.pick(1500, 15000)
    shape = np.array(vol.shape)
    off = 0.5 if mode in S.VERTEX_CELLS else 0.0  # centres of the mode's cells
    o = rng.integers(0, shape, size=(n, 3)) + off + 0.0
    d0 = np.zeros((n, 3))
    ax = rng.integers(0, 3, size=n)
    d0[np.arange(n), ax] = rng.choice([-1.0, 1.0], size=n)
    ax2 = (ax + rng.integers(1, 3, size=n)) % 3
    two = rng.random(n) < 0.5  # half of them face diagonals: exactly through edges... of centres
    d0[np.flatnonzero(two), ax2[two]] = rng.choice([-0.5, 0.5], size=int(two.sum()))
    zero_axes = d0 == 0
    tiny = d0 + np.where(zero_axes, rng.choice([-eps, eps], size=(n, 3)), 0.0)
    o = o - 20 * d0  # start outside
    for alg in S.ALGORITHMS:
        h0 = scene.cast(o, d0, algorithm=alg)
        h1 = scene.cast(o, tiny, algorithm=alg)
        both = h0.hit & h1.hit
        dt = np.zeros(n)
        dt[both] = np.abs(h0.t[both] - h1.t[both])
        diff = (h0.hit != h1.hit) | (
            h0.hit & (np.any(h0.voxel != h1.voxel, axis=1) | ~(dt <= 1e-12 * (1 + np.abs(np.where(h0.hit, h0.t, 0)))))
        )
        if diff.any():
            i = int(np.flatnonzero(diff)[0])
            pytest.fail(
                f"{mode}/{alg} eps={eps}: {int(diff.sum())} rays differ; first: origin={o[i].tolist()} "
                f"d0={d0[i].tolist()} d={tiny[i].tolist()}: zero -> hit={h0.hit[i]} t={h0.t[i]!r} "
                f"voxel={h0.voxel[i].tolist()}; tiny -> hit={h1.hit[i]} t={h1.t[i]!r} voxel={h1.voxel[i].tolist()}",
                pytrace=False,
            )


def test_stress_cd_entry_parameter_ray_in_a_face_plane():
    """A ray lying in the sample plane z = 5 of a trilinear_vertex scene under a rotated affine:
    in index space its z component is rounding noise and its z origin a few ulps off the plane.

    Found by this suite (long mode, special rays of kind parallel_face): cd, cd_tabulated and
    cd_scaled took the cell's entry parameter from the plane of the face their control variable
    said the ray had crossed; for an axis the ray runs (almost) parallel to, a 1e-16 error in that
    variable moves the crossing by a lot in t, the cell (3, 1, 5) holding the crossing was tested
    on an empty interval and skipped, and the next cell reported a "hit" at its entry, inside the
    object (f > 0.5 there, the crossing itself was 0.19 earlier). fvt and octree: t = 59.656...
    in cell (3, 1, 5); cd: t = 59.847... in cell (3, 0, 5). Three object voxels suffice."""
    vol = np.zeros((12, 12, 12), np.uint8)
    vol[2, 11, 5] = vol[3, 1, 5] = vol[11, 4, 10] = 5
    a = np.array(
        [
            [0.017606300282797045, 0.016956944284415996, -0.054830687918658284, -1.4081123496100456],
            [-0.02725171753814156, 0.042458984010419046, 0.007647420386248808, 0.4001601783339008],
            [0.04081039183782767, 0.021037072853158402, 0.02876156889485498, -0.5287617889328168],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    o = np.array([[-0.8612373457466297, 1.0621947346058032, 1.0143825497860837]])
    d = np.array([[-0.012435070221765347, -0.011262143704613304, -0.02071156512339125]])
    scene = cdray.Scene(vol, mode="trilinear_vertex", affine=a)
    base = scene.cast(o, d, algorithm="fvt")
    # the ray lies in the plane z = 5 (to rounding): the crossing is in cell (3, 1, 5) or (3, 1, 4)
    assert base.hit[0] and base.voxel[0].tolist() in ([3, 1, 5], [3, 1, 4]), (base.t, base.voxel)
    for alg in S.ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg)
        assert (bool(h.hit[0]), h.voxel[0].tolist()) == (True, base.voxel[0].tolist()) and abs(
            h.t[0] - base.t[0]
        ) <= 1e-9 * base.t[0], (
            f"{alg}: hit={h.hit[0]} t={h.t[0]!r} voxel={h.voxel[0].tolist()}; fvt: t={base.t[0]!r} "
            f"voxel {base.voxel[0].tolist()}"
        )


def test_stress_touch_at_a_cell_exit_normal():
    """A lone label sample in trilinear_vertex mode: f = 0.5 exactly at the midpoint (0, 0.5, 0)
    of the edge towards the outside sample (0, 1, 0), and below 0.5 around it on the ray aimed
    there. Touching the closed object at one point may be reported or not (docs/api.md), but a
    reported hit's normal must not face along the ray (the reference's rule). Found by this suite
    (a touch that falls at a cell's exit, after the fix for touches at a cell's entry): every
    algorithm reports t = 0.9999999999999999 in cell (-1, 0, -1) with normal
    (-0.408, 0.816, -0.408), dot(normal, direction) > 0."""
    scene = cdray.Scene(np.full((1, 1, 1), 9, np.uint8), mode="trilinear_vertex")
    o = np.array([[56.21746091954067, -16.511145785863604, -5.797158026121714]])
    d = np.array([[-56.21746091954067, 17.011145785863604, 5.797158026121714]])
    for alg in S.ALGORITHMS:
        h = scene.cast(o, d, algorithm=alg)
        if h.hit[0]:
            assert float(h.normal[0] @ d[0]) <= 1e-9 * np.linalg.norm(d[0]), (
                f"{alg}: touch reported at t={h.t[0]!r} cell {h.voxel[0].tolist()} with normal {h.normal[0].tolist()} "
                f"facing along the ray (dot {float(h.normal[0] @ d[0]):.3g})"
            )


def test_stress_ray_leaving_a_cell_on_the_threshold():
    """A grazing ray in a trilinear_center gray plateau (values 0 and 10, threshold 5), almost in the
    sample plane z = 28: inside voxel (1, 36, 28) the field rises 1.4e-4 above the threshold and
    comes back down to it exactly where the ray leaves the cell, so the cubic's value at the exit
    is rounding noise (3.5e-18). Found by bench/stability.py (random scene 10017): the Bernstein
    count saw one sign change, took [0, S] for the bracket of one root, and the regula-falsi start,
    within rounding of S, returned the falling root at the exit, which the normal check passed
    over: every algorithm hit 52 voxels later (t = 150.1 instead of 98.12)."""
    case = S.random_case(10_017, "trilinear_center", n_rays=64)
    # the scene and ray are the generator's: if it changes, this example must be found again
    assert case.name == "trilinear_center big(51, 62, 41) gray_plateau d=0.3 shear seed=10017", case.name
    F, _ = S.run_case(case, S.TALLY)
    S.fail_report(F)
    o, d, _, _ = S.world_rays(case.affine, S.sanitize_rays(case.rays, case.affine))
    scene = cdray.Scene(case.volume, threshold=case.threshold, mode=case.mode, **case.kw)
    for alg in S.ALGORITHMS:
        h = scene.cast(o[61:62], d[61:62], algorithm=alg, outputs=("hit", "t", "voxel"))
        assert h.hit[0] and abs(h.t[0] - 98.1226) < 1e-3 and h.voxel[0].tolist() == [1, 36, 28], (
            f"{alg}: hit={h.hit[0]} t={h.t[0]!r} voxel={h.voxel[0].tolist()} (the crossing: t = 98.1226 in (1, 36, 28))"
        )
