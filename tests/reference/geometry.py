"""Index/world transforms and per-axis slab intervals (float64, numpy only).

Written from docs/api.md ("Coordinates"): ``world = A @ [i, j, k, 1]``; rays are
``point(t) = origin + t * direction`` in world space and ``t`` is the same in index space.
"""

from __future__ import annotations

import numpy as np


def as_affine(affine=None, spacing=None, origin=None) -> np.ndarray:
    """The 4x4 index->world matrix the contract builds from these arguments."""
    if affine is not None:
        return np.asarray(affine, dtype=np.float64).reshape(4, 4).copy()
    a = np.eye(4)
    if spacing is not None:
        a[:3, :3] = np.diag(np.asarray(spacing, dtype=np.float64))
    if origin is not None:
        a[:3, 3] = np.asarray(origin, dtype=np.float64)
    return a


def rotation(axis, degrees) -> np.ndarray:
    """The rotation by `degrees` about `axis` (Rodrigues' formula)."""
    a = np.asarray(axis, dtype=np.float64)
    x, y, z = a / np.linalg.norm(a)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    t = np.radians(degrees)
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)


def random_rotation(rng) -> np.ndarray:
    """A random rotation (QR of a Gaussian matrix, signs fixed so that det = +1)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def make_affine(spacing, rot=None, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """world = rot @ diag(spacing) @ ijk + origin."""
    a = np.eye(4)
    r = np.eye(3) if rot is None else np.asarray(rot, dtype=np.float64)
    a[:3, :3] = r @ np.diag(np.asarray(spacing, dtype=np.float64))
    a[:3, 3] = origin
    return a


def oblique_affine(spacing, origin, axis=(1, 2, 3), degrees=30.0) -> np.ndarray:
    """A non-trivial index -> world affine: a rotation about `axis` times anisotropic spacing,
    plus an origin."""
    return make_affine(spacing, rotation(axis, degrees), origin)


def to_index(affine, origins, dirs):
    """World rays -> index-space rays (same t)."""
    a = as_affine(affine)
    inv = np.linalg.inv(a)
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
    oi = o @ inv[:3, :3].T + inv[:3, 3]
    di = d @ inv[:3, :3].T
    if not np.any(a[:3, :3] - np.diag(np.diag(a[:3, :3]))):
        # Diagonal linear part: divide exactly so that 0 and -0.0 direction components stay
        # exactly zero, as they are in the world ray (np.linalg.inv can leave 1e-17 residue).
        s = np.diag(a[:3, :3])
        oi = (o - a[:3, 3]) / s
        di = d / s
    return oi, di


def to_world(affine, origins_idx, dirs_idx):
    """Index-space rays -> world rays (same t)."""
    a = as_affine(affine)
    o = np.asarray(origins_idx, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(dirs_idx, dtype=np.float64).reshape(-1, 3)
    return o @ a[:3, :3].T + a[:3, 3], d @ a[:3, :3].T


def points_to_index(affine, points):
    a = as_affine(affine)
    inv = np.linalg.inv(a)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return p @ inv[:3, :3].T + inv[:3, 3]


def normals_to_world(affine, n_idx):
    """Map index-space normal covectors to unit world vectors (inverse transpose)."""
    a = as_affine(affine)
    m_it = np.linalg.inv(a[:3, :3]).T
    n = np.asarray(n_idx, dtype=np.float64).reshape(-1, 3) @ m_it.T
    with np.errstate(invalid="ignore", divide="ignore"):
        return n / np.linalg.norm(n, axis=1, keepdims=True)


def slab(o, d, lo, hi):
    """Parameter interval of the closed slab ``lo <= o + t d <= hi`` along one axis.

    o, d: (N,) ray components; lo, hi: (M,) or broadcastable slab bounds.  Returns (t0, t1)
    arrays of shape (N, M).  ``d == 0`` (either sign of zero): the whole line if the origin
    lies in the closed slab, else the empty interval (t0 = +inf, t1 = -inf).
    """
    o = np.asarray(o, dtype=np.float64)[:, None]
    d = np.asarray(d, dtype=np.float64)[:, None]
    lo = np.asarray(lo, dtype=np.float64)[None, :]
    hi = np.asarray(hi, dtype=np.float64)[None, :]
    zero = d == 0.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ta = (lo - o) / d
        tb = (hi - o) / d
    t0 = np.minimum(ta, tb)
    t1 = np.maximum(ta, tb)
    if zero.any():
        inside = (lo <= o) & (o <= hi)
        zb = np.broadcast_to(zero, t0.shape)
        ib = np.broadcast_to(inside, t0.shape)
        t0 = np.where(zb, np.where(ib, -np.inf, np.inf), t0)
        t1 = np.where(zb, np.where(ib, np.inf, -np.inf), t1)
    return t0, t1


def box_interval(o, d, lo, hi):
    """Closed-box parameter interval for N rays against N boxes (one box per ray).

    o, d, lo, hi: (N, 3).  Returns (t_enter, t_exit, t0_axes, t1_axes).
    """
    t0s = np.empty(o.shape)
    t1s = np.empty(o.shape)
    for a in range(3):
        oa, da, la, ha = o[:, a], d[:, a], lo[:, a], hi[:, a]
        zero = da == 0.0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ta = (la - oa) / da
            tb = (ha - oa) / da
        t0 = np.minimum(ta, tb)
        t1 = np.maximum(ta, tb)
        inside = (la <= oa) & (oa <= ha)
        t0 = np.where(zero, np.where(inside, -np.inf, np.inf), t0)
        t1 = np.where(zero, np.where(inside, np.inf, -np.inf), t1)
        t0s[:, a] = t0
        t1s[:, a] = t1
    return t0s.max(axis=1), t1s.min(axis=1), t0s, t1s
