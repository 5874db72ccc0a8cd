"""Test scenes: random multi-label volumes of various shapes/densities, gray volumes, affines."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from reference.geometry import random_rotation


def affine_cases(seed=7):
    """name -> (Scene kwargs, 4x4 affine).  Scene kwargs use ``spacing``/``origin`` for the
    diagonal case so that path of the API is exercised too."""
    rng = np.random.default_rng(seed)
    out = {"identity": ({}, np.eye(4))}
    sp, org = np.array([0.7, 1.3, 2.1]), np.array([-5.0, 3.0, 10.0])
    a = np.eye(4)
    a[:3, :3] = np.diag(sp)
    a[:3, 3] = org
    out["spacing"] = ({"spacing": tuple(sp), "origin": tuple(org)}, a)
    a = np.eye(4)
    a[:3, :3] = random_rotation(rng) @ np.diag([0.9, 1.1, 1.6])
    a[:3, 3] = [12.0, -7.0, 3.5]
    out["rotation"] = ({"affine": a}, a)
    a = np.eye(4)
    a[:3, :3] = random_rotation(rng) @ np.diag([-1.2, 0.8, 1.0])  # negative determinant
    a[:3, 3] = [-2.0, 4.0, -9.0]
    assert np.linalg.det(a) < 0
    out["negdet"] = ({"affine": a}, a)
    a = np.eye(4)
    a[:3, :3] = np.array([[1.0, 0.3, -0.2], [0.0, 0.8, 0.25], [0.1, 0.0, 1.3]])  # shear
    a[:3, 3] = [0.5, 0.25, -1.0]
    out["shear"] = ({"affine": a}, a)
    a = np.eye(4)
    a[:3, :3] = np.diag([0.5, 2.0, 0.25])  # powers of two: index-space arithmetic stays exact
    a[:3, 3] = [1.0, -2.0, 0.5]
    out["dyadic"] = ({"affine": a}, a)
    return out


def random_labels(rng, shape, density, labels=(1, 2, 3), dtype=np.uint8):
    v = np.zeros(shape, dtype=dtype)
    m = rng.random(shape) < density
    v[m] = rng.choice(np.asarray(labels), size=int(m.sum()))
    return v


def blob_labels(rng, shape, labels=(1, 2, 5), sigma=2.0, level=0.6, dtype=np.uint8):
    """Coherent blobs: smoothed noise above a level, split into labels by a second noise."""
    a = ndimage.gaussian_filter(rng.normal(size=shape), sigma, mode="wrap")
    a /= a.std() + 1e-300
    b = ndimage.gaussian_filter(rng.normal(size=shape), sigma, mode="wrap")
    v = np.zeros(shape, dtype=dtype)
    m = a > level
    q = np.quantile(b, np.linspace(0, 1, len(labels) + 1)[1:-1])
    which = np.searchsorted(q, b)
    v[m] = np.asarray(labels, dtype=dtype)[which[m]]
    return v


def sparse_voxels(rng, shape, count, labels=(1, 2, 3), dtype=np.uint8):
    v = np.zeros(shape, dtype=dtype)
    idx = [rng.integers(0, s, size=count) for s in shape]
    v[tuple(idx)] = rng.choice(np.asarray(labels), size=count)
    return v


def gray_volume(rng, shape, sigma=2.0, dtype=np.float32):
    a = ndimage.gaussian_filter(rng.normal(size=shape), sigma, mode="wrap")
    a = a / (a.std() + 1e-300) * 100.0 + 20.0
    return a.astype(dtype)


def label_volume_cases(seed=11):
    """name -> (volume, labels kwarg or None)."""
    rng = np.random.default_rng(seed)
    c = {}
    c["1x1x1"] = (np.full((1, 1, 1), 3, dtype=np.uint8), None)
    c["7x1x5"] = (random_labels(rng, (7, 1, 5), 0.4), None)
    c["16^3-single-voxels"] = (sparse_voxels(rng, (16, 16, 16), 6), None)
    c["16^3-blobs"] = (blob_labels(rng, (16, 16, 16)), None)
    c["24x17x31-random-0.05"] = (random_labels(rng, (24, 17, 31), 0.05), None)
    c["24x17x31-blobs"] = (blob_labels(rng, (24, 17, 31), labels=(1, 2, 3, 4), level=0.8), None)
    c["12x9x10-dense-0.9"] = (random_labels(rng, (12, 9, 10), 0.9, labels=(1, 2)), None)
    c["5x6x7-full"] = (np.ones((5, 6, 7), dtype=np.int16), None)
    c["40^3-four-voxels"] = (sparse_voxels(rng, (40, 40, 40), 4, labels=(7,)), None)
    v = random_labels(rng, (13, 11, 9), 0.15, labels=(1, 2, 3, 4), dtype=np.int32)
    c["13x11x9-subset-2-4"] = (v, [2, 4])
    v = blob_labels(rng, (13, 11, 9), labels=(1, 2, 3, 4), sigma=1.5, level=0.5, dtype=np.int32)
    c["13x11x9-blobs-subset-2-4"] = (v, [2, 4])
    v = blob_labels(rng, (10, 12, 11), labels=(1, 300, 70000), dtype=np.int64)
    c["10x12x11-big-labels"] = (v, None)
    # distances beyond the uint8 clamp (2**7 = 128): jumps must stay correct when clamped
    v = np.zeros((300, 5, 6), dtype=np.uint8)
    v[290, 2, 3] = 4
    v[0, 0, 0] = 1
    v[150, 4, 5] = 2
    c["300x5x6-far-voxels"] = (v, None)
    v = np.zeros((260, 7, 5), dtype=np.uint8)
    v[250:253, 2:5, 1:4] = 1
    c["260x7x5-far-block"] = (v, None)
    # a 4.4 MB grid: long walks across a sparse volume larger than a core's L2
    c["170x160x162-sparse"] = (sparse_voxels(rng, (170, 160, 162), 60, labels=(1, 2)), None)
    return c
