"""Chessboard distance references (docs/api.md ``cdray.chessboard_distance``)."""

from __future__ import annotations

import itertools

import numpy as np
from scipy import ndimage


def chessboard_scipy(mask, max_distance=None) -> np.ndarray:
    """Distance of every False voxel to the nearest True voxel, 0 on True voxels.

    scipy's ``distance_transform_cdt`` measures the distance of *nonzero* voxels to the nearest
    *zero* voxel, so it is given ``~mask``.  With no True voxel scipy returns -1 everywhere,
    which is what the contract asks for without ``max_distance``.
    """
    m = np.asarray(mask).astype(bool)
    if not m.any():
        fill = -1 if max_distance is None else int(max_distance)
        return np.full(m.shape, fill, dtype=np.int32)
    d = ndimage.distance_transform_cdt(~m, metric="chessboard").astype(np.int32)
    if max_distance is not None:
        d = np.minimum(d, int(max_distance))
    return d


def chessboard_brute(mask, max_distance=None) -> np.ndarray:
    """O(N * T) brute force: min over True voxels of max(|di|, |dj|, |dk|)."""
    m = np.asarray(mask).astype(bool)
    true = np.argwhere(m)
    if len(true) == 0:
        fill = -1 if max_distance is None else int(max_distance)
        return np.full(m.shape, fill, dtype=np.int32)
    pts = np.array(list(itertools.product(*[range(s) for s in m.shape])), dtype=np.int64)
    pts = pts.reshape(-1, 3) if m.ndim == 3 else pts
    d = np.abs(pts[:, None, :] - true[None, :, :]).max(axis=2).min(axis=1)
    d = d.reshape(m.shape).astype(np.int32)
    if max_distance is not None:
        d = np.minimum(d, int(max_distance))
    return d
