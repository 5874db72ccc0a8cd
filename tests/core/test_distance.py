"""``cdray.chessboard_distance`` against scipy's chessboard distance transform and brute force.

Contract (docs/api.md): distance of every False voxel to the nearest True voxel in the
chessboard metric, 0 on True voxels, clamped at ``max_distance``; with no True voxel every
value is ``max_distance``, or -1 without one.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from reference import chessboard_brute, chessboard_scipy

import cdray


def _check(mask, max_distance=None):
    got = cdray.chessboard_distance(mask, max_distance) if max_distance is not None else cdray.chessboard_distance(mask)
    want = chessboard_scipy(mask, max_distance)
    assert got.shape == np.shape(mask)
    assert got.dtype == np.int32
    if not np.array_equal(got, want):
        bad = np.argwhere(got != want)
        i = tuple(bad[0])
        pytest.fail(
            f"shape {np.shape(mask)} max_distance={max_distance}: {len(bad)} voxel(s) differ; "
            f"first at {i}: got {got[i]}, want {want[i]}"
        )
    return got


def test_reference_scipy_matches_brute_force():
    """The two references agree (so scipy's convention is applied the right way round)."""
    rng = np.random.default_rng(0)
    for shape in [(1, 1, 1), (3, 1, 4), (5, 6, 4), (7, 3, 2)]:
        for p in (0.0, 0.05, 0.3, 1.0):
            m = rng.random(shape) < p
            for k in (None, 1, 2):
                np.testing.assert_array_equal(chessboard_scipy(m, k), chessboard_brute(m, k))


@pytest.mark.parametrize("density", [0.001, 0.01, 0.05, 0.2, 0.5, 0.9])
@pytest.mark.parametrize("shape", [(17, 23, 19), (40, 8, 33), (1, 30, 29), (64, 1, 1)])
def test_random_densities(shape, density):
    rng = np.random.default_rng(int(density * 1000) + sum(shape))
    m = rng.random(shape) < density
    if not m.any():
        m[tuple(s // 2 for s in shape)] = True
    _check(m)


def _single(shape, at):
    m = np.zeros(shape, dtype=bool)
    m[at] = True
    return m


STRUCTURED = {
    "single-center": _single((15, 16, 17), (7, 8, 8)),
    "single-corner-origin": _single((15, 16, 17), (0, 0, 0)),
    "single-corner-far": _single((15, 16, 17), (14, 15, 16)),
    "single-edge": _single((9, 10, 11), (0, 5, 10)),
}
_p = np.zeros((12, 13, 14), dtype=bool)
_p[:, 6, :] = True
STRUCTURED["plane-y"] = _p
_p = np.zeros((12, 13, 14), dtype=bool)
_p[11, :, :] = True
STRUCTURED["plane-x-border"] = _p
_p = np.zeros((12, 13, 14), dtype=bool)
_p[3, 4, :] = True
STRUCTURED["line-z"] = _p
_p = np.zeros((12, 13, 14), dtype=bool)
_p[np.arange(12), np.arange(12), np.arange(12)] = True
STRUCTURED["diagonal-line"] = _p
_p = np.ones((10, 11, 12), dtype=bool)
_p[:4, :5, :6] = False
_p[7:, 8:, 9:] = False
STRUCTURED["empty-corners"] = _p
_p = np.zeros((1, 20, 25), dtype=bool)
_p[0, 3, 4] = _p[0, 15, 20] = True
STRUCTURED["1xNxM"] = _p
_p = np.zeros((30, 1, 1), dtype=bool)
_p[29, 0, 0] = True
STRUCTURED["Nx1x1"] = _p
STRUCTURED["all-true"] = np.ones((6, 7, 8), dtype=bool)
STRUCTURED["1x1x1-true"] = np.ones((1, 1, 1), dtype=bool)
_p = np.zeros((70, 3, 3), dtype=bool)
_p[0, 1, 1] = True
STRUCTURED["long-distance-69"] = _p


@pytest.mark.parametrize("name", list(STRUCTURED))
def test_structured(name):
    _check(STRUCTURED[name])


def test_long_distance_values():
    """Analytic: one True voxel at x=0 of a 300-long bar -> distance x (beyond uint8's range)."""
    m = np.zeros((300, 2, 1), dtype=bool)
    m[0, 0, 0] = True
    got = cdray.chessboard_distance(m)
    np.testing.assert_array_equal(got[:, 0, 0], np.arange(300))
    np.testing.assert_array_equal(got[:, 1, 0], np.maximum(np.arange(300), 1))


@pytest.mark.parametrize("order", ["C", "F"])
@pytest.mark.parametrize("dtype", [bool, np.uint8])
def test_order_and_dtype(order, dtype):
    rng = np.random.default_rng(3)
    base = rng.random((13, 7, 22)) < 0.03
    m = np.asarray(base.astype(dtype), order=order)
    if dtype is np.uint8:
        m = m * np.uint8(3)  # any nonzero value counts as True
    got = _check(m)
    np.testing.assert_array_equal(got, chessboard_scipy(base))


def test_non_contiguous_view():
    rng = np.random.default_rng(4)
    big = rng.random((30, 20, 26)) < 0.02
    view = big[::2, 1::3, ::-2]
    assert not view.flags.c_contiguous and not view.flags.f_contiguous
    np.testing.assert_array_equal(cdray.chessboard_distance(view), chessboard_scipy(np.ascontiguousarray(view)))


@pytest.mark.parametrize("k", [1, 2, 3, 7, 127, 255, 1000])
def test_clamping(k):
    rng = np.random.default_rng(k)
    m = rng.random((33, 29, 31)) < 0.0005
    m[0, 0, 0] = True
    ref = chessboard_scipy(m)
    assert ref.max() > 7  # the clamp matters for the small k
    got = cdray.chessboard_distance(m, max_distance=k)
    np.testing.assert_array_equal(got, np.minimum(ref, k))


@pytest.mark.parametrize("k", [None, 1, 5, 300])
@pytest.mark.parametrize("shape", [(1, 1, 1), (4, 5, 6)])
def test_no_true_voxel(shape, k):
    m = np.zeros(shape, dtype=bool)
    got = cdray.chessboard_distance(m) if k is None else cdray.chessboard_distance(m, max_distance=k)
    assert got.dtype == np.int32 and got.shape == shape
    np.testing.assert_array_equal(got, -1 if k is None else k)


@settings(derandomize=True, max_examples=60, deadline=None, database=None)
@given(
    mask=hnp.arrays(bool, hnp.array_shapes(min_dims=3, max_dims=3, min_side=1, max_side=7)),
    k=st.one_of(st.none(), st.integers(1, 4)),
)
def test_property_brute_force(mask, k):
    got = cdray.chessboard_distance(mask) if k is None else cdray.chessboard_distance(mask, max_distance=k)
    np.testing.assert_array_equal(got, chessboard_brute(mask, k))


@pytest.mark.parametrize("order", ["C", "F"])
@pytest.mark.parametrize("dtype", ["int32", "uint16", "uint8"])
def test_output_dtype_and_memory_order(order, dtype):
    """Narrower outputs hold scipy's values; the result keeps the mask's memory order (C or F)
    and a bool mask is not copied to be read (the metric is symmetric in the axes)."""
    rng = np.random.default_rng(12)
    base = rng.random((40, 23, 61)) < 0.002
    base[3, 4, 5] = True
    m = np.asarray(base, order=order)
    got = cdray.chessboard_distance(m, dtype=dtype)
    assert got.dtype == np.dtype(dtype)
    assert got.flags.c_contiguous if order == "C" else got.flags.f_contiguous
    np.testing.assert_array_equal(got, chessboard_scipy(base))


def test_distances_over_255_need_uint16_or_a_clamp():
    m = np.zeros((300, 2, 2), dtype=bool)
    m[0] = True
    np.testing.assert_array_equal(cdray.chessboard_distance(m, dtype="uint16")[:, 0, 0], np.arange(300))
    with pytest.raises(ValueError, match="do not fit"):
        cdray.chessboard_distance(m, dtype="uint8")
    got = cdray.chessboard_distance(m, max_distance=200, dtype="uint8")
    np.testing.assert_array_equal(got[:, 1, 1], np.minimum(np.arange(300), 200))


def test_unsigned_output_without_true_voxel():
    m = np.zeros((4, 5, 6), dtype=bool)
    with pytest.raises(ValueError, match="no True voxel"):
        cdray.chessboard_distance(m, dtype="uint8")
    np.testing.assert_array_equal(cdray.chessboard_distance(m, max_distance=9, dtype="uint16"), 9)


@pytest.mark.parametrize("dtype", ["float32", "int64", "bool"])
def test_unsupported_output_dtype(dtype):
    with pytest.raises(ValueError, match="dtype must be int32, uint16 or uint8"):
        cdray.chessboard_distance(np.ones((2, 2, 2), bool), dtype=dtype)


@pytest.mark.parametrize("n", [15, 16, 17, 31, 32, 33, 300])
def test_rows_around_the_simd_block_sizes(n):
    """The row scan works in blocks of 16 (uint8) / 8 (uint16) lanes with a scalar tail: rows of
    every length around those sizes, both scan directions (sources at either end)."""
    rng = np.random.default_rng(n)
    for density in (0.01, 0.2):
        m = rng.random((n, 3, 4)) < density
        m[rng.integers(n), 1, 1] = True
        _check(np.asfortranarray(m))
        _check(np.ascontiguousarray(m.transpose(2, 1, 0)))


def test_max_distance_beyond_the_output_type():
    m = np.zeros((3, 1, 1), bool)
    with pytest.raises(ValueError, match=r"no True voxel, so every distance is max_distance = 1099511627776.*int32"):
        cdray.chessboard_distance(m, max_distance=2**40)
    with pytest.raises(ValueError, match="uint8 cannot hold"):
        cdray.chessboard_distance(m, max_distance=300, dtype="uint8")
    m[0] = True  # with a True voxel the distances stop at the largest dimension - 1: any clamp that big is fine
    for k in (2**40, 2**63 - 1):
        np.testing.assert_array_equal(cdray.chessboard_distance(m, max_distance=k)[:, 0, 0], [0, 1, 2])
    np.testing.assert_array_equal(cdray.chessboard_distance(m, max_distance=300, dtype="uint8")[:, 0, 0], [0, 1, 2])


@pytest.mark.parametrize("k, exc", [(2**70, ValueError), (-1, ValueError), (1.5, ValueError), (True, TypeError)])
def test_bad_max_distance(k, exc):
    with pytest.raises(exc, match=r"max_distance must be an integer in 0 \.\. 9223372036854775807"):
        cdray.chessboard_distance(np.ones((2, 2, 2), bool), max_distance=k)
