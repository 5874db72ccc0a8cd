"""Shared helpers of the render tests: analytic sphere phantoms, look-at cameras, buffer equality.

Everything here is independent of the C++ core: the spheres are the truth, the volumes are
sampled from them in numpy, the camera matrices are built from a look-at written out here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from reference.geometry import make_affine, random_rotation, rotation  # noqa: F401 (re-exported)

import cdray

BUFFERS = ("shaded", "depth", "position", "normal", "label")
ALL_BUFFERS = BUFFERS + ("steps",)


# --- geometry ------------------------------------------------------------------------------------
def look_at(eye, target, up=(0.0, 0.0, 1.0), scale=1.0) -> np.ndarray:
    """Blender-style camera matrix_world: the camera looks down its local -Z with +Y up.

    Columns of the 3x3 part are the camera's +X (right), +Y (up) and +Z (backwards) axes in world
    space, optionally scaled (the camera model must normalise them away)."""
    eye = np.asarray(eye, dtype=float)
    back = eye - np.asarray(target, dtype=float)
    back /= np.linalg.norm(back)
    right = np.cross(np.asarray(up, dtype=float), back)
    if np.linalg.norm(right) < 1e-9:  # looking along `up`: pick another up
        right = np.cross(np.array([0.0, 1.0, 0.0]), back)
    right /= np.linalg.norm(right)
    upv = np.cross(back, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = right * scale, upv * scale, back * scale
    m[:3, 3] = eye
    return m


def camera_axes(matrix_world):
    """(right, up, back) unit world vectors and the eye of a look_at matrix."""
    m = np.asarray(matrix_world, dtype=float)
    ax = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)
    return ax[:, 0], ax[:, 1], ax[:, 2], m[:3, 3]


# --- phantoms ------------------------------------------------------------------------------------
@dataclass
class Phantom:
    """Spheres (world centres, radii, labels) sampled on a grid with a given affine."""

    shape: tuple
    affine: np.ndarray
    centers: np.ndarray  # (S, 3) world
    radii: np.ndarray  # (S,)
    labels: np.ndarray  # (S,) int
    spacing: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self):
        self.centers = np.asarray(self.centers, dtype=float).reshape(-1, 3)
        self.radii = np.asarray(self.radii, dtype=float).reshape(-1)
        self.labels = np.asarray(self.labels, dtype=np.int64).reshape(-1)
        self.spacing = np.linalg.norm(self.affine[:3, :3], axis=0)

    def world_grid(self) -> np.ndarray:
        idx = np.stack(np.meshgrid(*[np.arange(n, dtype=float) for n in self.shape], indexing="ij"), axis=-1)
        return idx @ self.affine[:3, :3].T + self.affine[:3, 3]

    def sdf(self) -> np.ndarray:
        """max over spheres of (r - |x - c|): >= 0 inside (float64, indexed [x, y, z])."""
        w = self.world_grid()
        d = np.linalg.norm(w[..., None, :] - self.centers, axis=-1)  # (..., S)
        return np.max(self.radii - d, axis=-1)

    def label_volume(self, dtype=np.uint8) -> np.ndarray:
        """Label of the sphere holding each sample centre (0 outside all)."""
        w = self.world_grid()
        d = np.linalg.norm(w[..., None, :] - self.centers, axis=-1)
        inside = d <= self.radii
        out = np.zeros(self.shape, dtype=dtype)
        for s in range(len(self.radii)):
            out[inside[..., s]] = self.labels[s]
        return out

    def half_diagonal(self) -> float:
        """Half the world-space diagonal of one voxel."""
        return 0.5 * float(np.linalg.norm(self.spacing))


def ray_sphere(origins, directions, center, radius):
    """Entry t of rays o + t d into the ball |x - c| <= radius (inf where the line misses it),
    the exit t, and the distance of each ray's line from the centre (world units)."""
    o = np.asarray(origins, dtype=float).reshape(-1, 3)
    d = np.asarray(directions, dtype=float).reshape(-1, 3)
    oc = o - center
    a = np.einsum("ij,ij->i", d, d)
    b = np.einsum("ij,ij->i", oc, d)
    c = np.einsum("ij,ij->i", oc, oc) - radius * radius
    disc = b * b - a * c
    with np.errstate(invalid="ignore"):
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    t0 = np.where(disc >= 0, (-b - sq) / a, np.inf)
    t1 = np.where(disc >= 0, (-b + sq) / a, -np.inf)
    tc = -b / a
    closest = np.linalg.norm(oc + tc[:, None] * d, axis=1)
    return t0, t1, closest


def shade_reference(normal, label, directions, colors, ambient):
    """Premultiplied RGBA recomputed in numpy from the normal and label buffers."""
    H, W = label.shape
    rgba = np.zeros((H, W, 4), dtype=np.float64)
    hit = label != 0
    d = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    lam = np.maximum(0.0, -np.einsum("hwk,hwk->hw", normal.astype(np.float64), d))
    k = ambient + (1.0 - ambient) * lam
    for l in np.unique(label[hit]):
        m = label == l
        col = np.asarray(colors.get(int(l), (0.8, 0.8, 0.8)), dtype=np.float64)
        rgba[m, :3] = col * k[m, None]
    rgba[hit, 3] = 1.0
    return rgba


# --- buffer comparison ---------------------------------------------------------------------------
def assert_same_buffers(a, b, names=BUFFERS, context=""):
    """Bitwise-equal buffers, NaN == NaN."""
    for n in names:
        x, y = getattr(a, n), getattr(b, n)
        assert x is not None and y is not None, f"{context}: {n} missing"
        assert x.shape == y.shape and x.dtype == y.dtype, f"{context}: {n} {x.shape}/{x.dtype} vs {y.shape}/{y.dtype}"
        if x.dtype.kind == "f":
            same = (x == y) | (np.isnan(x) & np.isnan(y))
        else:
            same = x == y
        if not np.all(same):
            bad = np.argwhere(~same)
            first = tuple(bad[0])
            raise AssertionError(
                f"{context}: buffer {n} differs at {len(bad)} entries, first {first}: {x[first]!r} vs {y[first]!r}"
            )


def ortho_camera(matrix_world, *, width, height, ortho_scale, clip_start=0.1, clip_end=500.0, **kw):
    return cdray.Camera(
        matrix_world,
        type="ORTHO",
        ortho_scale=ortho_scale,
        width=width,
        height=height,
        clip_start=clip_start,
        clip_end=clip_end,
        **kw,
    )


# --- the interpolated field, recomputed in numpy ---------------------------------------------------
def _corner_grid(field: np.ndarray, mode: str, background: float):
    """(corner values, offset): the grid of trilinear corner values and the index-space position
    of its entry [0, 0, 0]. vertex: the samples, padded by one background sample (cells -1 .. n-1);
    center: vertex values at half-integers, each the mean of the 8 samples around it (padded
    by two background samples so that voxels -1 .. n have all their vertices)."""
    f = np.asarray(field, dtype=np.float64)
    if mode == "trilinear_vertex":
        return np.pad(f, 1, constant_values=background), -1.0
    if mode == "trilinear_center":
        p = np.pad(f, 2, constant_values=background)
        v = (
            p[:-1, :-1, :-1]
            + p[1:, :-1, :-1]
            + p[:-1, 1:, :-1]
            + p[:-1, :-1, 1:]
            + p[1:, 1:, :-1]
            + p[1:, :-1, 1:]
            + p[:-1, 1:, 1:]
            + p[1:, 1:, 1:]
        ) / 8.0
        return v, -1.5
    raise ValueError(mode)


def _trilinear(grid, cell, u):
    """Value and index-space gradient of the trilinear interpolant in cells `cell` (N, 3) at local
    coordinates u (N, 3) in [0, 1]."""
    i, j, k = cell[:, 0], cell[:, 1], cell[:, 2]
    c = np.empty((len(cell), 2, 2, 2))
    for a in (0, 1):
        for b in (0, 1):
            for e in (0, 1):
                c[:, a, b, e] = grid[i + a, j + b, k + e]
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    # along z, then y, then x
    cz = c[..., 0] * (1 - z)[:, None, None] + c[..., 1] * z[:, None, None]
    dz = c[..., 1] - c[..., 0]
    cy = cz[:, :, 0] * (1 - y)[:, None] + cz[:, :, 1] * y[:, None]
    dy = cz[:, :, 1] - cz[:, :, 0]
    dzy = dz[:, :, 0] * (1 - y)[:, None] + dz[:, :, 1] * y[:, None]
    val = cy[:, 0] * (1 - x) + cy[:, 1] * x
    gx = cy[:, 1] - cy[:, 0]
    gy = dy[:, 0] * (1 - x) + dy[:, 1] * x
    gz = dzy[:, 0] * (1 - x) + dzy[:, 1] * x
    return val, np.stack([gx, gy, gz], axis=1)


def field_at(field, mode, background, affine, points, delta=1e-4):
    """The interpolated field at world points, and its outward unit normals (-grad f mapped to
    world by the inverse transpose of the affine), for each of the up to 8 cells a point within
    `delta` (index units) of a cell face may belong to: values (N, 8), normals (N, 8, 3)."""
    grid, off = _corner_grid(field, mode, background)
    lin = np.asarray(affine, dtype=float)[:3, :3]
    q = np.linalg.solve(lin, (np.asarray(points, dtype=float) - affine[:3, 3]).T).T - off
    vals, norms = [], []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                cell = np.floor(q + delta * np.array([sx, sy, sz])).astype(np.int64)
                cell = np.clip(cell, 0, np.array(grid.shape) - 2)
                v, g = _trilinear(grid, cell, q - cell)
                gw = np.linalg.solve(lin.T, g.T).T  # inverse transpose
                n = -gw / np.linalg.norm(gw, axis=1, keepdims=True)
                vals.append(v)
                norms.append(n)
    return np.stack(vals, axis=1), np.stack(norms, axis=1)


def gray_background(volume, threshold):
    vmin = float(np.min(volume))
    return vmin if vmin < threshold else threshold - max(abs(threshold), 1.0)
