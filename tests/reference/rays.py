"""Ray generators (index space) for the core tests.

Every generator returns ``(origins, directions, t_min, t_max)`` in *index* space; tests map
them to world space with the scene's affine (``geometry.to_world``), which preserves ``t``.
Direction lengths are deliberately not normalised.  Where a ray is meant to pass exactly
through an edge or corner, the origin and direction are dyadic so that index-space arithmetic
is exact (identity / power-of-two affines keep it exact in world space too).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Rays:
    o: np.ndarray
    d: np.ndarray
    t_min: np.ndarray
    t_max: np.ndarray
    kind: list = field(default_factory=list)  # one tag per ray, for failure messages

    def __len__(self):
        return len(self.o)

    @staticmethod
    def concat(parts):
        parts = [p for p in parts if len(p)]
        return Rays(
            np.concatenate([p.o for p in parts]),
            np.concatenate([p.d for p in parts]),
            np.concatenate([p.t_min for p in parts]),
            np.concatenate([p.t_max for p in parts]),
            sum((list(p.kind) for p in parts), []),
        )


def _mk(o, d, kind, t_min=None, t_max=None):
    n = len(o)
    return Rays(
        np.asarray(o, dtype=np.float64).reshape(n, 3),
        np.asarray(d, dtype=np.float64).reshape(n, 3),
        np.zeros(n) if t_min is None else np.asarray(t_min, dtype=np.float64),
        np.full(n, np.inf) if t_max is None else np.asarray(t_max, dtype=np.float64),
        [kind] * n,
    )


def _box(shape, margin):
    n = np.asarray(shape, dtype=np.float64)
    return np.full(3, -0.5 - margin), n - 0.5 + margin


def _unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _mag(rng, n):
    return 10.0 ** rng.uniform(-1, 1, size=(n, 1))


def random_rays(rng, shape, n, margin=1.0):
    """Origins on a sphere around the volume, aimed at uniform points of the (grown) box."""
    lo, hi = _box(shape, margin)
    c = 0.5 * (lo + hi)
    r = 0.5 * np.linalg.norm(hi - lo) + rng.uniform(0.5, 6.0, size=(n, 1))
    o = c + r * _unit(rng, n)
    target = rng.uniform(lo, hi, size=(n, 3))
    d = (target - o) / np.linalg.norm(target - o, axis=1, keepdims=True) * _mag(rng, n)
    return _mk(o, d, "random")


def axis_rays(rng, shape, n, margin=1.0):
    """Directions along one axis with the other components exactly +0.0 or -0.0; lateral
    positions at voxel centers, random, on voxel faces (touch only) or 1e-6 off them."""
    lo, hi = _box(shape, margin)
    nn = np.asarray(shape)
    o = rng.uniform(lo, hi, size=(n, 3))
    kind = rng.integers(0, 4, size=(n, 3))
    centers = rng.integers(-1, nn + 1, size=(n, 3)).astype(np.float64)
    faces = centers + 0.5
    o = np.where(kind == 0, centers, o)
    o = np.where(kind == 1, faces, o)
    o = np.where(kind == 2, faces + rng.choice([-1e-6, 1e-6], size=(n, 3)), o)
    axis = rng.integers(0, 3, size=n)
    sign = rng.choice([-1.0, 1.0], size=n)
    zeros = rng.choice([0.0, -0.0], size=(n, 3))
    d = zeros.copy()
    d[np.arange(n), axis] = sign * _mag(rng, n)[:, 0]
    # along the axis: start outside before the volume, or inside
    start_out = rng.random(n) < 0.7
    a = np.arange(n)
    before = np.where(sign > 0, lo[axis] - rng.uniform(0.1, 3, n), hi[axis] + rng.uniform(0.1, 3, n))
    o[a, axis] = np.where(start_out, before, rng.uniform(lo[axis], hi[axis]))
    return _mk(o, d, "axis")


def diagonal_rays(rng, shape, n):
    """3-D and 2-D diagonals, exactly through voxel centers or voxel corners/edges."""
    nn = np.asarray(shape)
    signs = rng.choice([-1.0, 1.0], size=(n, 3))
    flat = rng.random(n) < 0.35  # 2-D diagonal: one component exactly zero
    ax = rng.integers(0, 3, size=n)
    d = signs.copy()
    d[flat, ax[flat]] = rng.choice([0.0, -0.0], size=flat.sum())
    d *= 2.0 ** rng.integers(-2, 3, size=(n, 1))
    p = rng.integers(-1, nn + 1, size=(n, 3)).astype(np.float64)
    p += np.where(rng.random((n, 1)) < 0.5, 0.5, 0.0)  # centers or corners
    m = float(max(shape) + 3)
    o = p - m * d / np.abs(d).max(axis=1, keepdims=True)
    return _mk(o, d, "diagonal")


def edge_corner_rays(rng, shape, n):
    """Rays through a voxel edge (two half-integer coordinates) or corner (three), with
    dyadic directions so that the contact is exact in index space."""
    nn = np.asarray(shape)
    p = rng.integers(-1, nn + 1, size=(n, 3)) + 0.5
    free = rng.integers(0, 4, size=n)  # 0..2: that coordinate is free (edge); 3: corner
    rows = np.flatnonzero(free < 3)
    p[rows, free[rows]] = rng.uniform(-0.5, nn[free[rows]] - 0.5)
    d = rng.integers(-8, 9, size=(n, 3)) / 8.0
    bad = ~np.any(d != 0, axis=1)
    d[bad, 0] = 1.0
    k = float(2 ** int(np.ceil(np.log2(max(shape) + 4))))
    o = p - k * d
    return _mk(o, d, "edge_corner")


def grazing_rays(rng, shape, n):
    """Rays (almost) parallel to a face plane, at distance 0, 1e-9, 1e-6 or 0.3 from it, with
    slopes 0 (exactly), 1e-9, 1e-6 or 1e-3 across it."""
    lo, hi = _box(shape, 1.0)
    nn = np.asarray(shape)
    axis = rng.integers(0, 3, size=n)
    a = np.arange(n)
    plane = rng.integers(-1, nn[axis] + 1) - 0.5
    off = rng.choice([0.0, 1e-9, -1e-9, 1e-6, -1e-6, 0.3, -0.3], size=n)
    slope = rng.choice([0.0, -0.0, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3], size=n)
    d = _unit(rng, n)
    d[a, axis] = slope
    d *= _mag(rng, n)
    target = rng.uniform(lo, hi, size=(n, 3))
    target[a, axis] = plane + off
    r = np.linalg.norm(hi - lo)
    o = target - r * d / np.linalg.norm(d, axis=1, keepdims=True)
    o[a, axis] = plane + off - r * d[a, axis] / np.linalg.norm(d, axis=1)
    return _mk(o, d, "grazing")


def inside_rays(rng, shape, n):
    """Origins uniformly inside the volume, random directions."""
    lo, hi = _box(shape, 0.0)
    o = rng.uniform(lo, hi, size=(n, 3))
    return _mk(o, _unit(rng, n) * _mag(rng, n), "inside")


def in_object_rays(rng, object_voxels, n, jitter=0.45):
    """Origins strictly inside object voxels (center +- jitter), random directions."""
    vox = np.asarray(object_voxels)
    if len(vox) == 0:
        return _mk(np.zeros((0, 3)), np.zeros((0, 3)), "in_object")
    pick = vox[rng.integers(0, len(vox), size=n)]
    o = pick + rng.uniform(-jitter, jitter, size=(n, 3))
    return _mk(o, _unit(rng, n) * _mag(rng, n), "in_object")


def missing_rays(rng, shape, n, margin=2.0):
    """Rays that cannot meet the volume box: pointing away from it, or passing outside it
    parallel to an axis."""
    lo, hi = _box(shape, margin)
    c = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    r = np.linalg.norm(half) + rng.uniform(0.5, 5.0, size=(n, 1))
    u = _unit(rng, n)
    o = c + r * u
    d = (u + 0.3 * _unit(rng, n)) * _mag(rng, n)  # away: positive component along u
    d = np.where(np.sum(d * u, axis=1, keepdims=True) > 0, d, -d)
    # half of them: parallel to an axis, offset beyond the box on another axis
    par = rng.random(n) < 0.5
    ax = rng.integers(0, 3, size=n)
    side = (ax + 1) % 3
    rows = np.flatnonzero(par)
    o[rows] = rng.uniform(lo, hi, size=(len(rows), 3))
    o[rows, side[rows]] = np.where(rng.random(len(rows)) < 0.5, lo[side[rows]] - 1.0, hi[side[rows]] + 1.0)
    d[rows] = 0.0
    d[rows, ax[rows]] = rng.choice([-1.0, 1.0], size=len(rows))
    return _mk(o, d, "miss")


def windowed(rng, rays: Rays, shape, margin=1.0):
    """Give rays random ``[t_min, t_max]`` windows inside their pass through the volume box."""
    lo, hi = _box(shape, margin)
    o, d = rays.o, rays.d
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t0 = np.where(d != 0, (lo - o) / d, -np.inf)
        t1 = np.where(d != 0, (hi - o) / d, np.inf)
    te = np.maximum(np.minimum(t0, t1).max(axis=1), 0.0)
    tx = np.maximum(t0, t1).min(axis=1)
    tx = np.where(np.isfinite(tx) & (tx > te), tx, te + 1.0)
    a = rng.uniform(0, 1, size=len(o))
    b = rng.uniform(0, 1, size=len(o))
    t_min = te + np.minimum(a, b) * (tx - te)
    t_max = te + np.maximum(a, b) * (tx - te)
    t_max = np.where(rng.random(len(o)) < 0.2, np.inf, t_max)
    return Rays(o, d, t_min, t_max, ["window:" + k for k in rays.kind])


def far_and_scaled_rays(rng, shape, n, margin=1.0):
    """Random rays from 1e3..1e4 voxels away, and rays with direction lengths 1e-6 or 1e6."""
    r = random_rays(rng, shape, n, margin)
    far = rng.random(n) < 0.5
    c = 0.5 * np.asarray(shape, dtype=np.float64)
    u = r.d / np.linalg.norm(r.d, axis=1, keepdims=True)
    dist = 10.0 ** rng.uniform(3, 4, size=n)
    r.o = np.where(far[:, None], r.o - dist[:, None] * u, r.o)
    r.d = np.where(far[:, None], r.d, r.d * rng.choice([1e-6, 1e6], size=(n, 1)))
    r.kind = ["far" if f else "scaled" for f in far]
    del c
    return r


def standard_mix(rng, shape, n, object_voxels=None, margin=1.0):
    """The mix of ray kinds used per scene (about ``n`` rays)."""
    q = max(1, n // 10)
    parts = [
        random_rays(rng, shape, 3 * q, margin),
        axis_rays(rng, shape, q, margin),
        diagonal_rays(rng, shape, q),
        edge_corner_rays(rng, shape, q),
        grazing_rays(rng, shape, q),
        inside_rays(rng, shape, q // 2),
        missing_rays(rng, shape, q // 2, margin + 1.0),
        windowed(rng, random_rays(rng, shape, q, margin), shape, margin),
        far_and_scaled_rays(rng, shape, q // 2, margin),
    ]
    if object_voxels is not None and len(object_voxels):
        parts.append(in_object_rays(rng, object_voxels, q))
        w = in_object_rays(rng, object_voxels, q // 2)
        w.t_min = rng.uniform(0, 2, size=len(w)) / np.linalg.norm(w.d, axis=1)
        w.kind = ["in_object_tmin"] * len(w)
        parts.append(w)
    return Rays.concat(parts)
