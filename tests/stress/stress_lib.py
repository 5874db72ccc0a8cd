"""Shared machinery of the stress suite (``tests/stress``) and ``bench/stability.py``.

Run modes
---------
* fast (default): ``pytest tests/stress`` -- deterministic (hypothesis ``derandomize=True``, no
  example database; every numpy generator is seeded), well under 90 s on a shared 2-core machine.
* long: ``CDRAY_STRESS=long pytest tests/stress`` -- more hypothesis examples, bigger volumes, more
  rays, and the scenes that need gigabytes or minutes (the > 2**31-voxel volume). See the module
  docstrings of the test files for what each one scales, and ``bench/stability.py --long``.

What is shared here
-------------------
* scene generators: shapes 1x1x1 .. 64^3 with slabs and lines, label / gray contents, random
  affines (``make_affine``), special rays (``special_rays``: signed zeros, 1e-300, subnormals,
  lattice-exact axis / face-diagonal / space-diagonal rays through voxel corners and edges, origins
  on faces, edges, corners and on the domain boundary);
* ``evaluate``: one scene x mode x every algorithm through the reference judges of
  ``tests/reference`` (``reference.runner``), plus precision metrics computed against an
  extended-precision (x87 80-bit ``np.longdouble``) reconstruction of the exact answer;
* ``Tally``: per algorithm x mode counts and worst errors (the stability table).

Precision metrics (all in index-space voxel units, so they compare across spacings):

* ``t_err``: ``|t_core - t_exact| * |d_index|`` -- zero_order: the exact entry parameter of the
  reported voxel (max of its slab entries and ``t_min``); trilinear: the root of the reported
  cell's polynomial (Newton in longdouble started at the core's t), only where the crossing is
  transversal (``|df/ds| >= 1e-3`` per voxel), near-tangent roots are ill-conditioned by nature and
  measured by ``test_stress_cubic`` instead;
* ``pos_err``: distance between the core's world hit point mapped to index space (longdouble) and
  the exact hit point;
* ``angle``: angle between the core's normal and the exact one (zero_order: the entry face's normal,
  the best of tied faces at edges/corners; trilinear: ``-grad f`` at the exact root; start inside:
  ``-direction``), skipped where ``|grad f| < 1e-3 * scale``.

Conditioning: the world -> index map is computed in float64 by the core and by the reference; its
rounding noise is about ``cond(A) * eps * |coordinates|``. The reference judges work to 1e-9 voxel,
so random *rotated or sheared* affines keep their anisotropy at <= 100 (noise < 1e-11 voxel); axis
aligned affines (diagonal, signed permutations) use independent spacings over the full 1e-3 .. 1e3
range, where the map is exact up to one rounding per coordinate. ``test_stress_far_large`` covers
ill-conditioned rotated affines (anisotropy 1e6) with a tolerance scaled by that noise.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np
from reference import cases as ref_cases
from reference import rays as ref_rays
from reference.geometry import as_affine, normals_to_world, random_rotation, to_world
from reference.runner import run_trilinear, run_zero_order
from reference.trilinear import TrilinearField

import cdray

LONG = os.environ.get("CDRAY_STRESS", "fast").strip().lower() == "long"
ALGORITHMS = tuple(cdray.ALGORITHMS)
MODES = tuple(cdray.MODES)
VERTEX_CELLS = ("trilinear_vertex", "smooth")  # the modes whose cells lie between samples
LD = np.longdouble


def pick(fast, long):
    """The fast-mode or the long-mode value of a knob."""
    return long if LONG else fast


def hyp_settings(fast_examples, long_examples, **kw):
    """Hypothesis settings of the stress suite: deterministic, no database, no deadline."""
    from hypothesis import HealthCheck, settings

    return settings(
        max_examples=pick(fast_examples, long_examples),
        derandomize=True,
        database=None,
        deadline=None,
        print_blob=False,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
        **kw,
    )


# ----------------------------------------------------------------------------------------------
# affines
# ----------------------------------------------------------------------------------------------
AFFINE_KINDS = ("identity", "spacing", "aniso", "permute", "rotation", "shear", "negdet", "rot_aniso")


def make_affine(rng, kind: str, shape=(8, 8, 8)):
    """(Scene kwargs, 4x4 affine) of one random affine of the given kind.

    spacing: one log-uniform scale 1e-3 .. 1e3 (passed as ``spacing=``/``origin=``);
    aniso: independent log-uniform spacings 1e-3 .. 1e3 per axis (ratio up to 1e6), random signs;
    permute: a signed axis permutation with aniso spacings (negative determinant half the time);
    rotation / shear / negdet / rot_aniso: rotated (and sheared or reflected) with a global scale
    1e-3 .. 1e3 and an anisotropy <= 100 (see the module docstring on conditioning).
    The translation is up to two volume sizes (in voxels of the affine).
    """
    scale = 10.0 ** rng.uniform(-3, 3)
    a = np.eye(4)
    if kind == "identity":
        return {}, a
    ext = float(max(shape))
    if kind == "spacing":
        s = scale * 10.0 ** rng.uniform(-0.3, 0.3, size=3)
        org = rng.uniform(-2, 2, size=3) * ext * s
        a[:3, :3] = np.diag(s)
        a[:3, 3] = org
        return {"spacing": tuple(s), "origin": tuple(org)}, a
    if kind in ("aniso", "permute"):
        s = 10.0 ** rng.uniform(-3, 3, size=3) * rng.choice([-1.0, 1.0], size=3)
        lin = np.diag(s)
        if kind == "permute":
            lin = lin[rng.permutation(3)]
        a[:3, :3] = lin
        a[:3, 3] = lin @ (rng.uniform(-2, 2, size=3) * ext)  # up to 2 volume sizes, in voxels
        return {"affine": a}, a
    aniso = {"rotation": 0.3, "shear": 0.5, "negdet": 0.5, "rot_aniso": 2.0}[kind]
    s = scale * 10.0 ** rng.uniform(-aniso / 2, aniso / 2, size=3)
    lin = random_rotation(rng) @ np.diag(s)
    if kind == "shear":
        sh = np.eye(3)
        sh[np.triu_indices(3, 1)] = rng.uniform(-0.8, 0.8, size=3)
        lin = lin @ sh
    if kind == "negdet":
        lin = lin @ np.diag([1.0, -1.0, 1.0])
    a[:3, :3] = lin
    a[:3, 3] = lin @ (rng.uniform(-2, 2, size=3) * ext)
    return {"affine": a}, a


# ----------------------------------------------------------------------------------------------
# volumes
# ----------------------------------------------------------------------------------------------
LABEL_CONTENTS = ("random", "blobs", "sparse", "full", "single", "big_labels", "subset")
GRAY_CONTENTS = ("gray_f32", "gray_f64", "gray_i16", "gray_u8", "gray_plateau")


def make_volume(rng, shape, content: str, density: float = 0.2):
    """(volume, labels kwarg, threshold) of one random scene content."""
    shape = tuple(int(s) for s in shape)
    if content == "random":
        return ref_cases.random_labels(rng, shape, density), None, None
    if content == "blobs":
        return ref_cases.blob_labels(rng, shape, sigma=max(0.7, min(shape) / 6)), None, None
    if content == "sparse":
        n = max(1, int(np.prod(shape) * density * 0.05))
        return ref_cases.sparse_voxels(rng, shape, n), None, None
    if content == "full":
        return np.ones(shape, dtype=np.int16), None, None
    if content == "single":
        v = np.zeros(shape, dtype=np.uint8)
        v[tuple(rng.integers(0, s) for s in shape)] = 1
        return v, None, None
    if content == "big_labels":
        labs = (1, 200, 40000, 2**31 - 1) if rng.random() < 0.5 else (5, 300, 70000)
        return ref_cases.random_labels(rng, shape, density, labels=labs, dtype=np.int64), None, None
    if content == "subset":
        v = ref_cases.random_labels(rng, shape, density, labels=(1, 2, 3, 4), dtype=np.int32)
        return v, [2, 4], None
    if content.startswith("gray"):
        sigma = max(0.6, min(shape) / 5)
        if content == "gray_plateau":
            v = np.where(rng.random(shape) < density, 10.0, 0.0)
            return v, None, 5.0
        dt = {"gray_f32": np.float32, "gray_f64": np.float64, "gray_i16": np.float64, "gray_u8": np.float64}[content]
        v = (
            ref_cases.gray_volume(rng, shape, sigma=sigma, dtype=dt)
            if min(shape) > 1
            else (rng.normal(size=shape) * 100 + 20).astype(dt)
        )
        if content == "gray_i16":
            v = np.round(v).astype(np.int16)
        elif content == "gray_u8":
            v = np.clip(v + 100, 0, 255).astype(np.uint8)
        q = float(np.quantile(v, 1.0 - min(max(density, 0.02), 0.9)))
        return v, None, q
    raise ValueError(content)


def object_voxels(volume, labels=None, threshold=None):
    from reference.zero_order import object_mask

    return np.argwhere(object_mask(volume, labels, threshold))


# ----------------------------------------------------------------------------------------------
# special rays
# ----------------------------------------------------------------------------------------------
TINY = (1e-300, -1e-300, 5e-324, -5e-324, 1e-310, -1e-310, 2.2250738585072014e-308, 1e-200)
ZEROS = (0.0, -0.0)
SPECIAL_COMPONENTS = ZEROS + TINY + (1e-12, -1e-9, 2.0**-30)


def domain_box(mode, shape):
    """Index-space box of a mode's traversal domain (zero_order: the voxel cubes; vertex: cells
    -1 .. n-1; center: voxels -1 .. n)."""
    n = np.asarray(shape, dtype=np.float64)
    if mode == "zero_order":
        return np.full(3, -0.5), n - 0.5
    if mode in VERTEX_CELLS:
        return np.full(3, -1.0), n
    return np.full(3, -1.5), n + 0.5


def special_rays(rng, shape, n, mode="zero_order"):
    """Degenerate rays (index space): every kind the issue lists, in roughly equal parts.

    * ``tiny``: one dominant component, the others drawn from signed zeros, 1e-300, subnormals;
    * ``lattice``: axis, face-diagonal and space-diagonal dyadic directions through lattice
      points (voxel centres, faces, edges, corners, sample points), so contacts are exact;
    * ``on_lattice_origin``: origins exactly on faces / edges / corners / sample points inside the
      volume, random or lattice directions;
    * ``boundary``: origins exactly on the traversal domain's boundary (faces, edges, corners);
    * ``parallel_face``: rays exactly in a face plane (touching a whole row of voxels).
    """
    nn = np.asarray(shape)
    lo, hi = domain_box(mode, shape)
    q = max(1, n // 5)
    parts = []
    # tiny components
    d = np.array(rng.choice(SPECIAL_COMPONENTS, size=(q, 3)), dtype=np.float64)
    big = rng.integers(0, 3, size=q)
    d[np.arange(q), big] = rng.choice([-1.0, 1.0], size=q) * 10.0 ** rng.uniform(-1, 1, size=q)
    # sometimes two dominant components (a face diagonal with tiny perturbation)
    two = rng.random(q) < 0.3
    d[two, (big[two] + 1) % 3] = rng.choice([-1.0, 1.0], size=two.sum()) * np.abs(d[two, big[two]])
    p = rng.uniform(lo + 0.2, hi - 0.2, size=(q, 3))
    snap = rng.random((q, 3)) < 0.5
    p = np.where(snap, np.round(p * 2) / 2, p)
    L = float(np.max(hi - lo) + 3)
    start_out = rng.random(q) < 0.7
    o = np.where(start_out[:, None], p - L * d / np.abs(d).max(axis=1, keepdims=True), p)
    parts.append(ref_rays._mk(o, d, "tiny"))
    # lattice directions through lattice points
    lat = np.array(
        [
            [1, 0, 0],
            [0, 1, 0],
            [0, 0, 1],
            [1, 1, 0],
            [1, 0, 1],
            [0, 1, 1],
            [1, 1, 1],
            [1, -1, 0],
            [1, 1, -1],
            [2, 1, 0],
            [2, 1, 1],
            [1, 2, 4],
        ],
        dtype=np.float64,
    )
    d = lat[rng.integers(0, len(lat), size=q)] * rng.choice([-1.0, 1.0], size=(q, 3))
    d = np.where(d == 0, rng.choice(ZEROS, size=(q, 3)), d)
    d *= 2.0 ** rng.integers(-3, 4, size=(q, 1))
    p = rng.integers(-1, nn + 1, size=(q, 3)) + rng.choice([0.0, 0.5], size=(q, 3))
    k = 2.0 ** math.ceil(math.log2(float(nn.max()) + 4))
    o = p - k * d / np.abs(d).max(axis=1, keepdims=True)
    parts.append(ref_rays._mk(o, d, "lattice"))
    # origins on lattice points inside
    p = rng.integers(0, nn, size=(q, 3)) + rng.choice([0.0, 0.5, -0.5], size=(q, 3))
    d = np.where(
        rng.random((q, 1)) < 0.5,
        ref_rays._unit(rng, q),
        lat[rng.integers(0, len(lat), size=q)] * rng.choice([-1.0, 1.0], size=(q, 3)),
    )
    d = np.where(d == 0, rng.choice(ZEROS, size=(q, 3)), d)
    parts.append(ref_rays._mk(p, d, "on_lattice_origin"))
    # origins on the domain boundary (faces, edges, corners), pointing anywhere
    p = rng.uniform(lo, hi, size=(q, 3))
    m = rng.integers(1, 4, size=q)  # how many coordinates are pinned to the boundary
    for i in range(q):
        axes = rng.permutation(3)[: m[i]]
        for a in axes:
            p[i, a] = lo[a] if rng.random() < 0.5 else hi[a]
    d = ref_rays._unit(rng, q)
    d = np.where(rng.random((q, 3)) < 0.2, rng.choice(ZEROS, size=(q, 3)), d)
    d[~np.any(d != 0, axis=1)] = [1.0, 0.0, 0.0]
    parts.append(ref_rays._mk(p, d, "boundary"))
    # exactly in a face plane
    ax = rng.integers(0, 3, size=q)
    p = rng.uniform(lo, hi, size=(q, 3))
    plane = rng.integers(-1, nn[ax] + 1) + (0.5 if mode == "zero_order" else 0.0)
    p[np.arange(q), ax] = plane
    d = ref_rays._unit(rng, q)
    d[np.arange(q), ax] = rng.choice(ZEROS, size=q)
    d[~np.any(d != 0, axis=1)] = [0.0, 1.0, 0.0]
    o = p - L * d / np.abs(d).max(axis=1, keepdims=True)
    o[np.arange(q), ax] = plane
    parts.append(ref_rays._mk(o, d, "parallel_face"))
    return ref_rays.Rays.concat(parts)


def mixed_rays(rng, mode, shape, n, obj=None):
    """The reference's standard mix plus the special rays (index space)."""
    margin = 1.0 if mode == "zero_order" else 1.5
    r = ref_rays.standard_mix(rng, shape, max(10, (2 * n) // 3), object_voxels=obj, margin=margin)
    s = special_rays(rng, shape, max(5, n // 3), mode)
    return ref_rays.Rays.concat([r, s])


# ----------------------------------------------------------------------------------------------
# the stability tally
# ----------------------------------------------------------------------------------------------
@dataclass
class Row:
    rays: int = 0
    hits: int = 0
    disagreements: int = 0
    t_err: float = 0.0
    pos_err: float = 0.0
    angle: float = 0.0
    max_steps: int = 0
    step_bound_violations: int = 0
    worst: dict = field(default_factory=dict)  # metric -> context of the worst ray


class Tally:
    """Per (algorithm, mode) counts and worst errors."""

    def __init__(self):
        self.rows: dict[tuple[str, str], Row] = {}

    def row(self, alg, mode) -> Row:
        return self.rows.setdefault((alg, mode), Row())

    def add(
        self,
        alg,
        mode,
        *,
        rays,
        hits,
        disagreements,
        t_err,
        pos_err,
        angle,
        max_steps,
        step_bound_violations=0,
        context="",
    ):
        r = self.row(alg, mode)
        r.rays += int(rays)
        r.hits += int(hits)
        r.disagreements += int(disagreements)
        r.step_bound_violations += int(step_bound_violations)
        for name, v in (("t_err", t_err), ("pos_err", pos_err), ("angle", angle)):
            v = float(v)
            if v > getattr(r, name):
                setattr(r, name, v)
                r.worst[name] = context
        if int(max_steps) > r.max_steps:
            r.max_steps = int(max_steps)
            r.worst["max_steps"] = context

    def merge(self, other: Tally):
        for (alg, mode), o in other.rows.items():
            self.add(
                alg,
                mode,
                rays=o.rays,
                hits=o.hits,
                disagreements=o.disagreements,
                t_err=0.0,
                pos_err=0.0,
                angle=0.0,
                max_steps=0,
                step_bound_violations=o.step_bound_violations,
            )
            r = self.row(alg, mode)
            for name in ("t_err", "pos_err", "angle", "max_steps"):
                if getattr(o, name) > getattr(r, name):
                    setattr(r, name, getattr(o, name))
                    r.worst[name] = o.worst.get(name, "")

    def as_json(self):
        return [
            {
                "algorithm": alg,
                "mode": mode,
                "rays": r.rays,
                "hits": r.hits,
                "disagreements": r.disagreements,
                "worst_t_error_voxels": r.t_err,
                "worst_hit_point_distance_voxels": r.pos_err,
                "worst_normal_angle_rad": r.angle,
                "largest_step_count": r.max_steps,
                "step_bound_violations": r.step_bound_violations,
                "worst_contexts": r.worst,
            }
            for (alg, mode), r in sorted(
                self.rows.items(), key=lambda kv: (MODES.index(kv[0][1]) if kv[0][1] in MODES else 9, kv[0][0])
            )
        ]

    def markdown(self):
        lines = [
            "| algorithm | mode | rays | hits | disagreements | worst t error (voxels) | "
            "worst hit-point distance (voxels) | worst normal angle (rad) | largest step count | "
            "step-bound violations |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for row in self.as_json():
            lines.append(
                f"| {row['algorithm']} | {row['mode']} | {row['rays']} | {row['hits']} | {row['disagreements']} | "
                f"{row['worst_t_error_voxels']:.3g} | {row['worst_hit_point_distance_voxels']:.3g} | "
                f"{row['worst_normal_angle_rad']:.3g} | {row['largest_step_count']} | "
                f"{row['step_bound_violations']} |"
            )
        return "\n".join(lines)

    def dump(self, path):
        with open(path, "w") as f:
            json.dump(self.as_json(), f, indent=1)


TALLY = Tally()  # what the test session accumulates (printed by tests/stress/conftest.py)
TALLY_EXTRA: dict = {}  # other measured bounds by section (cubic, long traversals, ...)


# ----------------------------------------------------------------------------------------------
# extended-precision reconstruction of the exact answers
# ----------------------------------------------------------------------------------------------
def to_index_ld(affine, ow, dw):
    """World rays -> index space in longdouble (float64 inverse + two refinement steps)."""
    a = as_affine(affine)
    lin = a[:3, :3]
    if not np.any(lin - np.diag(np.diag(lin))):
        s = np.diag(lin).astype(LD)
        return (np.asarray(ow, LD) - a[:3, 3].astype(LD)) / s, np.asarray(dw, LD) / s
    inv = np.linalg.inv(lin).astype(LD)
    L = lin.astype(LD)
    w = np.asarray(ow, LD) - a[:3, 3].astype(LD)
    d = np.asarray(dw, LD)
    x = w @ inv.T
    y = d @ inv.T
    for _ in range(2):
        x = x + (w - x @ L.T) @ inv.T
        y = y + (d - y @ L.T) @ inv.T
    return x, y


def points_to_index_ld(affine, p):
    x, _ = to_index_ld(affine, p, np.zeros_like(p))
    return x


def _angle(u, v):
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    nu = np.linalg.norm(u, axis=-1)
    nv = np.linalg.norm(v, axis=-1)
    c = np.sum(u * v, axis=-1) / (nu * nv)
    # arccos is ill-conditioned near 0: use the cross product there
    s = np.linalg.norm(np.cross(u, v), axis=-1) / (nu * nv)
    return np.arctan2(s, c)


def _box_interval_ld(o, d, lo, hi):
    """Closed-box parameter interval (longdouble); d == 0: whole line or empty."""
    t0 = np.full(len(o), -np.inf, dtype=LD)
    t1 = np.full(len(o), np.inf, dtype=LD)
    for a in range(3):
        da = d[:, a]
        zero = da == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[:, a] - o[:, a]) / np.where(zero, 1, da)
            tb = (hi[:, a] - o[:, a]) / np.where(zero, 1, da)
        e = np.where(zero, np.where((lo[:, a] <= o[:, a]) & (o[:, a] <= hi[:, a]), -np.inf, np.inf), np.minimum(ta, tb))
        x = np.where(zero, np.where((lo[:, a] <= o[:, a]) & (o[:, a] <= hi[:, a]), np.inf, -np.inf), np.maximum(ta, tb))
        t0 = np.maximum(t0, e)
        t1 = np.minimum(t1, x)
    return t0, t1


def zero_order_metrics(h, affine, ow, dw, tmin, delta=1e-12):
    """(t_err, pos_err, angle) per hit ray of one algorithm (NaN where not applicable).

    The exact answer is the entry of the reported voxel; since a grazing entry is ill-conditioned,
    it is the interval of entries into the cube grown / shrunk by ``delta`` voxel (times the
    coordinates' magnitude): t_err is the distance of the core's t from that interval (voxels of arc
    length), pos_err the distance of the core's hit point from the exact ray's points over it.
    """
    hit = np.flatnonzero(h.hit)
    n = len(h.hit)
    t_err = np.full(n, np.nan)
    pos_err = np.full(n, np.nan)
    ang = np.full(n, np.nan)
    if not len(hit):
        return t_err, pos_err, ang
    oi, di = to_index_ld(affine, ow[hit], dw[hit])
    v = np.asarray(h.voxel[hit], LD)
    tm = np.asarray(tmin[hit], LD)
    dl = np.sqrt(np.sum(di * di, axis=1))
    t_core = np.asarray(h.t[hit], LD)
    p_core = points_to_index_ld(affine, np.asarray(h.position[hit], np.float64))
    mag = 1 + np.max(np.abs(oi), axis=1) + np.max(np.abs(v), axis=1)
    dd = (LD(delta) * mag)[:, None]
    ge, gx = _box_interval_ld(oi, di, v - LD(0.5) - dd, v + LD(0.5) + dd)
    se, sx = _box_interval_ld(oi, di, v - LD(0.5) + dd, v + LD(0.5) - dd)
    early = np.maximum(ge, tm)
    met = np.maximum(se, tm) <= sx
    late = np.where(met, np.maximum(se, tm), gx)
    late = np.maximum(late, early)
    te = np.maximum(LD(0), np.maximum(early - t_core, t_core - late))
    t_err[hit] = np.where(np.isfinite(te), te * dl, np.inf)
    tc = np.clip(t_core, early, late)
    tc = np.where(np.isfinite(tc), tc, t_core)
    pos_err[hit] = np.sqrt(np.sum((p_core - (oi + tc[:, None] * di)) ** 2, axis=1))
    # normals: the best of the faces the hit point lies on, or -direction for a start inside
    nrm = np.asarray(h.normal[hit])
    best = np.full(len(hit), np.inf)
    at_start = np.abs(t_core - tm) <= LD(4 * 2.0**-52) * np.abs(tm)
    best = np.where(at_start, _angle(nrm, -dw[hit]), best)
    ptol = LD(1e-9) * mag
    any_face = np.zeros(len(hit), bool)
    for a in range(3):
        da = np.asarray(di[:, a], np.float64)
        face = np.where(da > 0, v[:, a] - LD(0.5), v[:, a] + LD(0.5))
        cand = (da != 0) & (np.abs(p_core[:, a] - face) <= ptol)
        any_face |= cand
        if cand.any():
            n_idx = np.zeros((len(hit), 3))
            n_idx[:, a] = -np.sign(da)
            nw = normals_to_world(affine, np.where(cand[:, None], n_idx, [1.0, 0.0, 0.0]))
            best = np.where(cand, np.minimum(best, _angle(nrm, nw)), best)
    ang[hit] = np.where(np.isfinite(best), best, np.pi)
    return t_err, pos_err, ang


def _cell_poly_ld(field: TrilinearField, voxel, rows, p):
    """Value and index-space gradient (longdouble) of the reported cell's polynomial at p."""
    node = np.clip(field.cell_node(voxel), 0, field.dims - 2)
    fr = p - LD(field.offset) - node.astype(LD)
    base = field._flat(node)
    c = [field.flat[rows, base + off].astype(LD) for off in field.corner_offsets]
    fx, fy, fz = fr[:, 0], fr[:, 1], fr[:, 2]
    gx, gy, gz = 1 - fx, 1 - fy, 1 - fz
    c00 = c[0] * gz + c[1] * fz
    c01 = c[2] * gz + c[3] * fz
    c10 = c[4] * gz + c[5] * fz
    c11 = c[6] * gz + c[7] * fz
    c0 = c00 * gy + c01 * fy
    c1 = c10 * gy + c11 * fy
    val = c0 * gx + c1 * fx
    dfx = c1 - c0
    dfy = (c01 - c00) * gx + (c11 - c10) * fx
    dfz = ((c[1] - c[0]) * gy + (c[3] - c[2]) * fy) * gx + ((c[5] - c[4]) * gy + (c[7] - c[6]) * fy) * fx
    return val, np.stack([dfx, dfy, dfz], axis=1)


def trilinear_metrics(h, field: TrilinearField, affine, ow, dw, tmin):
    """(t_err, pos_err, angle) per hit ray of one algorithm (NaN where not applicable)."""
    n = len(h.hit)
    t_err = np.full(n, np.nan)
    pos_err = np.full(n, np.nan)
    ang = np.full(n, np.nan)
    lab = np.asarray(h.label)
    ok = np.asarray(h.hit, bool) & field.valid_cell(h.voxel) & np.isin(lab, field.labels)
    idx = np.flatnonzero(ok)
    if not len(idx):
        return t_err, pos_err, ang
    oi, di = to_index_ld(affine, ow[idx], dw[idx])
    rows = np.array([field.labels.index(int(x)) for x in lab[idx]])
    vox = np.asarray(h.voxel[idx])
    thr = LD(field.thr)
    dl = np.sqrt(np.sum(di * di, axis=1))
    t0 = np.asarray(h.t[idx], LD)
    tm = np.asarray(tmin[idx], LD)
    f0, _ = _cell_poly_ld(field, vox, rows, oi + tm[:, None] * di)
    at_start = (np.abs(t0 - tm) * dl <= 1e-9) & (f0 >= thr - LD(1e-9) * LD(field.scale))
    t = t0.copy()
    for _ in range(8):
        val, g = _cell_poly_ld(field, vox, rows, oi + t[:, None] * di)
        slope = np.sum(g * di, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(slope != 0, (val - thr) / slope, 0)
        step = np.where(np.abs(step) * dl < 1e-3, step, 0)  # stay near the core's answer
        t = np.where(at_start, t, t - step)
    val, g = _cell_poly_ld(field, vox, rows, oi + t[:, None] * di)
    slope = np.abs(np.sum(g * di, axis=1)) / dl  # df per voxel of arc length
    transversal = at_start | (slope >= LD(1e-3) * LD(field.scale))
    te = np.abs(t0 - t) * dl
    t_err[idx] = np.where(transversal, te, np.nan)
    p_core = points_to_index_ld(affine, np.asarray(h.position[idx], np.float64))
    p_ex = oi + t[:, None] * di
    pos_err[idx] = np.where(transversal, np.sqrt(np.sum((p_core - p_ex) ** 2, axis=1)), np.nan)
    gn = np.sqrt(np.sum(g * g, axis=1))
    nrm = np.asarray(h.normal[idx])
    exp = normals_to_world(affine, -np.asarray(g, np.float64))
    # a hit within rounding of t_min on the surface itself may follow either convention
    a = np.where(at_start, np.minimum(_angle(nrm, -dw[idx]), _angle(nrm, exp)), _angle(nrm, exp))
    use = at_start | (gn >= LD(1e-3) * LD(field.scale))
    ang[idx] = np.where(use, a, np.nan)
    return t_err, pos_err, ang


#: The worst t error (index-space voxels along the ray, as ``zero_order_metrics`` /
#: ``trilinear_metrics`` measure it) any judged ray may have; ``evaluate`` fails every ray above it,
#: and the long zero_order paths of ``test_stress_precision`` are held to the zero_order bound too.
#: The README quotes the worst of a long-mode run (bench/results/stability.md, commit 0d7973f):
#: 7.3e-13 voxel (zero_order, reached on the 16384-cell paths) and 3.4e-9 voxel (trilinear, against
#: the reported cell's exact root, transversal crossings). The bounds are 1e-11 and 1e-7: a margin
#: of about 14x and 29x over those figures for another compiler or CPU, while an error growing
#: to 1e-10 voxel (zero_order) or 1e-6 voxel (trilinear) fails.
T_ERR_MAX = {"zero_order": 1e-11, "trilinear_center": 1e-7, "trilinear_vertex": 1e-7, "smooth": 1e-7}


def step_bound(mode, shape):
    """The proven per-ray bound: cells per axis of the traversal domain, summed, + 4."""
    extra = {"zero_order": 0, "trilinear_vertex": 1, "smooth": 1, "trilinear_center": 2}[mode]
    return int(sum(int(s) + extra for s in shape) + 4)


def _bad_rays_by_alg(F, algorithms):
    """Ray indices each algorithm was blamed for (its own rules and its agreement with fvt)."""
    out = {a: set() for a in algorithms}
    for rule, idx in F.rules.items():
        head = rule.split(":")[0].strip()
        owner = None
        if head in out:
            owner = head
        elif head == "steps":
            owner = rule.split(":")[1].split("<=")[0].strip()
        else:
            first = rule.split()[0]
            owner = first if first in out else None
        if owner in out:
            out[owner].update(int(i) for i in idx)
    return out


def world_rays(affine, rays, extra_world=None):
    """The world rays the reference runner casts (same construction)."""
    a = as_affine(affine)
    ow, dw = to_world(a, rays.o, rays.d)
    tmin, tmax = rays.t_min, rays.t_max
    if extra_world is not None:
        eo, ed = extra_world
        ow, dw = np.concatenate([ow, eo]), np.concatenate([dw, ed])
        tmin = np.concatenate([tmin, np.zeros(len(eo))])
        tmax = np.concatenate([tmax, np.full(len(eo), np.inf)])
    return ow, dw, tmin, tmax


def sanitize_rays(rays: ref_rays.Rays, affine):
    """Drop rays the contract rejects (zero world direction after the affine, non-finite)."""
    a = as_affine(affine)
    ow, dw = to_world(a, rays.o, rays.d)
    ok = np.all(np.isfinite(ow), axis=1) & np.all(np.isfinite(dw), axis=1) & np.any(dw != 0, axis=1)
    if ok.all():
        return rays
    return ref_rays.Rays(
        rays.o[ok], rays.d[ok], rays.t_min[ok], rays.t_max[ok], [k for k, g in zip(rays.kind, ok, strict=True) if g]
    )


def evaluate(
    volume,
    mode,
    *,
    labels=None,
    threshold=None,
    kw=None,
    affine=None,
    rays,
    extra_world=None,
    context="",
    tally: Tally | None = None,
    algorithms=ALGORITHMS,
):
    """One scene x mode x every algorithm against the reference judges; records the metrics.

    Returns the reference ``Failures`` (empty when everything agrees) and the hits by algorithm.
    """
    a = as_affine(affine)
    rays = sanitize_rays(rays, a)
    kw = dict(kw) if kw else ({"affine": a} if affine is not None else {})
    if threshold is not None and mode not in cdray.GRAY_MODES:
        return _evaluate_refused(volume, mode, threshold, kw, context)
    if mode != "zero_order" and threshold is None and not len(object_voxels(volume, labels, None)):
        return _evaluate_empty(volume, mode, labels, kw, a, rays, extra_world, context, tally, algorithms)
    if mode == "zero_order":
        out = run_zero_order(
            cdray,
            volume,
            labels=labels,
            threshold=threshold,
            kw=kw,
            affine=a,
            rays=rays,
            extra_world=extra_world,
            context=context,
            algorithms=algorithms,
        )
        field = None
    else:
        out = run_trilinear(
            cdray,
            volume,
            mode,
            labels=labels,
            threshold=threshold,
            kw=kw,
            affine=a,
            rays=rays,
            extra_world=extra_world,
            context=context,
            algorithms=algorithms,
        )
        field = (
            out[3]
            if len(out) > 3 and isinstance(out[3], TrilinearField)
            else TrilinearField(volume, mode, labels=labels, threshold=threshold)
        )
    F, hits = out[0], out[1]
    ow, dw, tmin, _ = world_rays(a, rays, extra_world)
    bad = _bad_rays_by_alg(F, algorithms)
    bound = step_bound(mode, np.shape(volume))
    for alg, h in hits.items():
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            if field is None:
                te, pe, an = zero_order_metrics(h, a, ow, dw, tmin)
            else:
                te, pe, an = trilinear_metrics(h, field, a, ow, dw, tmin)
        viol = int(np.sum(h.steps > bound))
        F.check(f"{alg}: steps <= proven bound {bound}", h.steps > bound)
        # NaN: not measured (a miss, or a near-tangent root); inf: no exact entry found at all
        F.check(
            f"{alg}: t error <= {T_ERR_MAX[mode]:g} voxel (stress_lib.T_ERR_MAX)",
            ~(np.nan_to_num(te, nan=0.0) <= T_ERR_MAX[mode]),
        )
        if tally is not None:
            tally.add(
                alg,
                mode,
                rays=len(h.hit),
                hits=int(np.sum(h.hit)),
                disagreements=len(bad[alg]),
                t_err=_nanmax(te),
                pos_err=_nanmax(pe),
                angle=_nanmax(an),
                max_steps=int(h.steps.max(initial=0)),
                step_bound_violations=viol,
                context=context,
            )
    return F, hits


def _evaluate_refused(volume, mode, threshold, kw, context):
    """A gray volume in a mode that needs labels ("smooth"): the scene must be refused with a
    ValueError that names the mode (docs/api.md), and nothing is cast."""
    from reference.checks import Failures

    F = Failures(context, lambda i: f"gray volume {np.shape(volume)} in mode {mode}")
    try:
        cdray.Scene(volume, mode=mode, threshold=threshold, **kw)
        F.check(f"mode {mode} with a gray volume: ValueError", np.array([0]))
    except ValueError as e:
        if mode not in str(e):
            F.check(f"mode {mode} with a gray volume: the ValueError names the mode", np.array([0]))
    return F, {}


def _evaluate_empty(volume, mode, labels, kw, a, rays, extra_world, context, tally, algorithms):
    """A label scene without any visible label (the trilinear reference needs one): every ray
    misses and follows the miss convention."""
    from reference.checks import Failures

    scene = cdray.Scene(volume, mode=mode, labels=labels, **kw)
    ow, dw, tmin, tmax = world_rays(a, rays, extra_world)
    F = Failures(context, lambda i: f"ray {i}: origin={ow[i].tolist()} direction={dw[i].tolist()}")
    hits = {}
    for alg in algorithms:
        h = scene.cast(ow, dw, algorithm=alg, t_min=tmin, t_max=tmax)
        hits[alg] = h
        bad = h.hit | np.isfinite(h.t) | (h.label != 0) | ~np.all(np.isnan(h.position), axis=1)
        F.check(f"{alg}: empty scene: every ray misses", bad)
        if tally is not None:
            tally.add(
                alg,
                mode,
                rays=len(h.hit),
                hits=int(h.hit.sum()),
                disagreements=int(bad.sum()),
                t_err=0,
                pos_err=0,
                angle=0,
                max_steps=int(h.steps.max(initial=0)),
                context=context,
            )
    return F, hits


def _nanmax(x):
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    return float(x.max()) if len(x) else 0.0


def fail_report(F):
    import pytest

    if F:
        pytest.fail(F.report(), pytrace=False)


# ----------------------------------------------------------------------------------------------
# random cases (shared by the hypothesis tests and the stability bench)
# ----------------------------------------------------------------------------------------------
SHAPE_FAMILIES = ("tiny", "cube", "slab", "line", "thin_long", "big")


def family_shape(rng, family, max_side=64):
    if family == "tiny":
        return tuple(int(x) for x in rng.integers(1, 4, size=3))
    if family == "cube":
        return tuple(int(x) for x in rng.integers(2, 17, size=3))
    if family == "slab":
        s = [int(x) for x in rng.integers(2, 33, size=3)]
        s[int(rng.integers(0, 3))] = 1
        return tuple(s)
    if family == "line":
        s = [1, 1, 1]
        s[int(rng.integers(0, 3))] = int(rng.integers(2, max_side + 1))
        return tuple(s)
    if family == "thin_long":
        s = [int(x) for x in rng.integers(1, 4, size=3)]
        s[int(rng.integers(0, 3))] = int(rng.integers(32, max_side + 1))
        return tuple(s)
    if family == "big":
        return tuple(int(x) for x in rng.integers(max_side // 2, max_side + 1, size=3))
    raise ValueError(family)


@dataclass
class Case:
    name: str
    volume: np.ndarray
    labels: object
    threshold: object
    kw: dict
    affine: np.ndarray
    rays: object
    mode: str


def random_case(
    seed, mode, *, family=None, content=None, affine_kind=None, n_rays=60, density=None, max_side=64
) -> Case:
    rng = np.random.default_rng(seed)
    family = family or SHAPE_FAMILIES[int(rng.integers(0, len(SHAPE_FAMILIES)))]
    shape = family_shape(rng, family, max_side)
    if content is None:
        pool = LABEL_CONTENTS + GRAY_CONTENTS
        content = pool[int(rng.integers(0, len(pool)))]
    density = float(density if density is not None else rng.choice([0.02, 0.1, 0.3, 0.7]))
    vol, labels, thr = make_volume(rng, shape, content, density)
    affine_kind = affine_kind or AFFINE_KINDS[int(rng.integers(0, len(AFFINE_KINDS)))]
    kw, a = make_affine(rng, affine_kind, shape)
    obj = object_voxels(vol, labels, thr)
    r = mixed_rays(rng, mode, shape, n_rays, obj if len(obj) else None)
    name = f"{mode} {family}{shape} {content} d={density} {affine_kind} seed={seed}"
    return Case(name, vol, labels, thr, kw, a, r, mode)


def run_case(case: Case, tally: Tally | None = None):
    return evaluate(
        case.volume,
        case.mode,
        labels=case.labels,
        threshold=case.threshold,
        kw=case.kw,
        affine=case.affine,
        rays=case.rays,
        context=case.name,
        tally=tally,
    )
