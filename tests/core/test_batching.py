"""A batch's answers are each ray's own: Scene.cast keeps several CD walks in flight at once
(kernel.hpp, cast_many: in zero_order, and in every mode on a grid of more than 8 MiB), so a ray's
neighbours in the batch must not change its answer. The reference is the same ray cast alone (a
batch of one has one walk in flight)."""

from __future__ import annotations

import numpy as np
import pytest

import cdray
from cdray import CAST_OUTPUTS


def _volume(seed: int, scale: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    shape = np.array((23, 17, 19)) * scale
    v = np.zeros(shape, dtype=np.uint8)
    for _ in range(9):  # labelled boxes of several sizes: long empty runs and short ones
        lo = rng.integers(0, shape - 3 * scale)
        hi = lo + rng.integers(1, 6 * scale, size=3)
        v[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = rng.integers(1, 4)
    return v


def _rays(shape, n: int, seed: int):
    """Mixed rays: a fan of directions from outside, rays starting inside, ones that miss the
    volume, axis-parallel ones, and per-ray t ranges."""
    rng = np.random.default_rng(seed)
    c = np.array(shape, float) / 2
    size = max(shape)
    o = c + rng.normal(size=(n, 3)) * 1.3 * size
    o[: n // 4] = rng.uniform(0, 1, size=(n // 4, 3)) * shape  # inside
    target = c + rng.normal(size=(n, 3)) * 0.35 * size
    d = target - o
    d[n // 4 : n // 4 + 20] = rng.normal(size=(20, 3))  # many of these miss
    axis = rng.integers(0, 3, size=n // 8)
    d[-(n // 8) :] = 0.0
    d[-(n // 8) :][np.arange(n // 8), axis] = rng.choice([-1.0, 1.0], size=n // 8)
    t_min = np.where(rng.uniform(size=n) < 0.2, rng.uniform(0, 0.5, size=n), 0.0)
    t_max = np.where(rng.uniform(size=n) < 0.2, t_min + rng.uniform(0.1, 2.0, size=n), np.inf)
    return o, d, t_min, t_max


def _same(a, b, what):
    if a is None:
        assert b is None, what
        return
    np.testing.assert_array_equal(a, b, err_msg=what)  # NaN == NaN here


@pytest.mark.parametrize("mode", ["zero_order", "trilinear_vertex", "trilinear_center", "smooth"])
@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("scale", [1, 11])  # 11: 9.6e6 voxels, a grid larger than 8 MiB
def test_batch_answers_equal_single_ray_answers(mode, threads, scale):
    vol = _volume(7, scale)
    affine = np.diag([0.7, 1.3, 1.0, 1.0])
    affine[:3, 3] = (-3.0, 2.0, 0.5)
    sc = cdray.Scene(vol, affine=affine, mode=mode)
    n = 601  # more than two chunks of 256, not a multiple of the walks in flight
    o, d, t0, t1 = _rays(vol.shape, n, 11)
    o = o @ affine[:3, :3].T + affine[:3, 3]
    d = d @ affine[:3, :3].T
    for algo in ("cd", "fvt"):
        batch = sc.cast(o, d, algo, t_min=t0, t_max=t1, threads=threads, outputs=CAST_OUTPUTS)
        assert 0.1 < batch.hit.mean() < 0.9
        for i in range(n):
            one = sc.cast(o[i : i + 1], d[i : i + 1], algo, t_min=t0[i], t_max=t1[i], threads=1, outputs=CAST_OUTPUTS)
            for f in CAST_OUTPUTS:
                _same(getattr(batch, f)[i : i + 1], getattr(one, f), f"{mode} {algo} ray {i}: {f}")
