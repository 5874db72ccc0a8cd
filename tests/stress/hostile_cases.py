"""Hostile inputs through the bindings: the case table, run in a child process.

Every case is a function of no arguments, registered with what it must do:

* ``raises=(names...)``: raise one of these exception classes (a clear error: ``ValueError``,
  ``TypeError``; ``MemoryError`` / ``OverflowError`` only for absurd sizes) -- never crash, never
  hang, never return;
* ``works=True``: return ``(ok, detail)`` -- the input is legitimate (byte-swapped, strided,
  read-only, ...) and the answer must equal the one for the plain C-contiguous native copy.

``test_stress_hostile.py`` runs the whole table in child processes (``child_main``), one case at a
time with a wall-clock limit, so that a segfault, an abort or a hang is reported as that case's
failure instead of killing or stalling pytest. Warnings are not turned into errors in the child:
a case that only warns (e.g. numpy's ComplexWarning) and then carries on counts as accepting the
input, as it would for a user.
"""

from __future__ import annotations

import json
import sys
import traceback

import numpy as np

CASES: dict[str, dict] = {}
CLEAR = ("ValueError", "TypeError")
SIZE = ("ValueError", "TypeError", "MemoryError", "OverflowError")


def case(name, raises=CLEAR, works=False, timeout=20.0):
    def deco(fn):
        CASES[name] = {"fn": fn, "raises": None if works else tuple(raises), "works": works, "timeout": timeout}
        return fn

    return deco


def _cdray():
    import cdray

    return cdray


def _vol():
    v = np.zeros((5, 6, 7), np.uint8)
    v[1:3, 2:4, 2:5] = 2
    v[3, 4, 5] = 7
    return v


def _rays(n=64, seed=3, shape=(5, 6, 7)):
    rng = np.random.default_rng(seed)
    c = np.asarray(shape, float) / 2
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    o = c + 12 * u
    target = rng.uniform(-0.5, np.asarray(shape) - 0.5, size=(n, 3))
    return o, target - o


O1 = np.array([[-3.0, 2.5, 3.0]])
D1 = np.array([[1.0, 0.01, 0.02]])


def _same(h1, h2):
    """Bitwise equal hits (NaN == NaN)."""
    for name in ("hit", "t", "position", "normal", "label", "voxel", "steps"):
        a, b = np.asarray(getattr(h1, name)), np.asarray(getattr(h2, name))
        if a.shape != b.shape or not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
            return False, f"{name} differs: {a[:3]!r} vs {b[:3]!r}"
    return True, ""


def _compare_scene(
    variant,
    reference=None,
    *,
    threshold=None,
    modes=None,
    algorithms=None,
):
    """Scenes of ``variant`` and of ``reference`` (default: its C-contiguous native-order copy)
    give bitwise the same hits, every mode (that takes the volume's kind) and algorithm."""
    cd = _cdray()
    modes = modes or (cd.MODES if threshold is None else cd.GRAY_MODES)
    if reference is None:
        reference = np.ascontiguousarray(variant, dtype=variant.dtype.newbyteorder("="))
    o, d = _rays(shape=variant.shape)
    algorithms = algorithms or cd.ALGORITHMS
    for mode in modes:
        s0 = cd.Scene(reference, mode=mode, threshold=threshold)
        s1 = cd.Scene(variant, mode=mode, threshold=threshold)
        for alg in algorithms:
            ok, why = _same(s0.cast(o, d, algorithm=alg), s1.cast(o, d, algorithm=alg))
            if not ok:
                return False, f"{mode}/{alg}: {why}"
    return True, ""


# ---------------------------------------------------------------------------- volume dtypes
for _name, _dt in [
    ("complex128", np.complex128),
    ("object", object),
    ("str", "U3"),
    ("bytes", "S3"),
    ("float16", np.float16),
    ("float32", np.float32),
    ("float64", np.float64),
    ("datetime64", "datetime64[s]"),
    ("timedelta64", "timedelta64[s]"),
    ("structured", [("a", "u1"), ("b", "f4")]),
]:

    def _mk(dt=_dt):
        v = _vol()
        if isinstance(dt, list):
            a = np.zeros(v.shape, dtype=dt)
            a["a"] = v
            return a
        return v.astype(dt)

    case(f"labels dtype {_name}")(lambda mk=_mk: _cdray().Scene(mk()))

for _name, _dt in [
    ("complex64", np.complex64),
    ("object", object),
    ("str", "U3"),
    ("bytes", "S3"),
    ("longdouble", np.longdouble),
    ("datetime64", "datetime64[s]"),
    ("timedelta64", "timedelta64[s]"),
]:
    case(f"gray dtype {_name}")(lambda dt=_dt: _cdray().Scene(_vol().astype(dt), threshold=1))


@case("gray dtype float16 works as float32", works=True)
def _():
    v = _vol().astype(np.float16) / 3
    return _compare_scene(v, v.astype(np.float32), threshold=0.5)


@case("labels dtype bool works", works=True)
def _():
    v = _vol() > 0
    return _compare_scene(v, v.astype(np.uint8))


# ------------------------------------------------------------------ byte order, strides, views
for _dt in (">i2", ">u4", ">i8", "<u2"):
    case(f"byte-swapped labels {_dt} works", works=True)(
        lambda dt=_dt: _compare_scene(_vol().astype(dt), _vol().astype(np.int64))
    )
for _dt in (">f4", ">f8", ">i2", ">u2"):
    case(f"byte-swapped gray {_dt} works", works=True)(
        lambda dt=_dt: _compare_scene((_vol() * 10).astype(dt), (_vol() * 10).astype(np.float64), threshold=5.0)
    )


def _views():
    def big(b):
        out = np.zeros((b.shape[0] * 2, b.shape[1] * 3, b.shape[2] * 2), b.dtype)
        out[::2, ::3, ::2] = b
        return out[::2, ::3, ::2]

    def neg(b):
        return np.ascontiguousarray(b[::-1, ::-1, ::-1])[::-1, ::-1, ::-1]

    def transposed(b):
        return np.ascontiguousarray(b.transpose(2, 0, 1)).transpose(1, 2, 0)

    def overlapping(b):
        # x+y+z anti-diagonal planes of a 1-D buffer: overlapping strides (1, 1, 1) elements
        n = sum(b.shape)
        buf = np.zeros(n, b.dtype)
        buf[::4] = b.max()
        v = np.lib.stride_tricks.as_strided(buf, shape=b.shape, strides=(buf.itemsize,) * 3)
        return v

    def broadcast(b):
        return np.broadcast_to(b[:, :1, :], b.shape)

    return {
        "stepped slice": big,
        "negative strides": neg,
        "transposed": transposed,
        "Fortran order": np.asfortranarray,
        "overlapping as_strided (1,1,1)": overlapping,
        "zero-stride broadcast": broadcast,
        "read-only": lambda b: (lambda c: (c.setflags(write=False), c)[1])(b.copy()),
    }


for _vname in _views():
    case(f"labels view {_vname} works", works=True)(
        lambda vn=_vname: _compare_scene(_views()[vn](_vol().astype(np.int16)))
    )
    case(f"gray view {_vname} works", works=True)(
        lambda vn=_vname: _compare_scene(_views()[vn]((_vol() * 3.5).astype(np.float32)), threshold=3.0)
    )


# ------------------------------------------------------------------------- shapes and sizes
case("volume 0-d")(lambda: _cdray().Scene(np.uint8(3)))
case("volume 2-d")(lambda: _cdray().Scene(np.ones((3, 3), np.uint8)))
case("volume 4-d")(lambda: _cdray().Scene(np.ones((1, 3, 3, 3), np.uint8)))
case("volume zero-size axis")(lambda: _cdray().Scene(np.ones((3, 0, 3), np.uint8)))
case("gray zero-size axis")(lambda: _cdray().Scene(np.ones((3, 3, 0), np.float32), threshold=0.5))
case("volume zero-size as_strided")(
    lambda: _cdray().Scene(
        np.lib.stride_tricks.as_strided(np.ones(1, np.uint8), shape=(0, 2**40, 5), strides=(0, 0, 0))
    )
)
case("chessboard_distance zero-size axis works", works=True)(
    lambda: (lambda r: (r.shape == (3, 0, 3), str(r.shape)))(_cdray().chessboard_distance(np.ones((3, 0, 3))))
)


def _huge(dtype, shape=(2**16, 2**16, 2**16)):
    # a zero-stride view: no memory behind it, 2**48 elements claimed
    return np.lib.stride_tricks.as_strided(np.zeros(1, dtype), shape=shape, strides=(0, 0, 0))


case("huge zero-stride labels 2**48 voxels", raises=SIZE, timeout=15)(lambda: _cdray().Scene(_huge(np.uint8)))
case("huge zero-stride labels 2**48 voxels, labels=[1]", raises=SIZE, timeout=15)(
    lambda: _cdray().Scene(_huge(np.uint8), labels=[1])
)
case("huge zero-stride int32 labels 2**60 voxels", raises=SIZE, timeout=15)(
    lambda: _cdray().Scene(_huge(np.int32, (2**20, 2**20, 2**20)))
)
case("huge zero-stride gray 2**48 voxels", raises=SIZE, timeout=15)(
    lambda: _cdray().Scene(_huge(np.float32), threshold=0.5)
)
case("huge zero-stride gray 2**61 voxels", raises=SIZE, timeout=15)(
    lambda: _cdray().Scene(_huge(np.uint8, (2**21, 2**20, 2**20)), threshold=0.5)
)
case("huge zero-stride chessboard_distance", raises=SIZE, timeout=15)(
    lambda: _cdray().chessboard_distance(_huge(np.bool_))
)
case("huge zero-stride label_stats (core)", raises=SIZE, timeout=15)(
    lambda: _cdray()._core.label_stats(_huge(np.uint16))
)


# ---------------------------------------------------------------------------- label ranges
case("negative label int8")(lambda: _cdray().Scene(np.full((2, 2, 2), -1, np.int8)))
case("negative label int64")(lambda: _cdray().Scene(np.full((2, 2, 2), -(2**40), np.int64)))
case("label 2**31 int64")(lambda: _cdray().Scene(np.full((2, 2, 2), 2**31, np.int64)))
case("label 2**32 uint64")(lambda: _cdray().Scene(np.full((2, 2, 2), 2**32, np.uint64)))
case("label 2**63+5 uint64")(lambda: _cdray().Scene(np.full((2, 2, 2), 2**63 + 5, np.uint64)))
case("labels=[0]")(lambda: _cdray().Scene(_vol(), labels=[0]))
case("labels=[-3]")(lambda: _cdray().Scene(_vol(), labels=[-3]))
case("labels=[2**31]")(lambda: _cdray().Scene(_vol(), labels=[2**31]))
case("labels=[2**70]")(lambda: _cdray().Scene(_vol(), labels=[2**70]))
case("labels=[nan]")(lambda: _cdray().Scene(_vol(), labels=[float("nan")]))
case("labels=['a']")(lambda: _cdray().Scene(_vol(), labels=["a"]))
case("labels=2 (not iterable)")(lambda: _cdray().Scene(_vol(), labels=2))
case("labels=[2.5] (not an integer)")(lambda: _cdray().Scene(_vol(), labels=[2.5]))
case("set_labels([2**33])")(lambda: _cdray().Scene(_vol()).set_labels([2**33]))
case("core from_labels visible=[2**40]")(
    lambda: _cdray()._core.Scene.from_labels(_vol(), [2**40], "zero_order", np.eye(4))
)
case("core from_labels visible=[-1]")(lambda: _cdray()._core.Scene.from_labels(_vol(), [-1], "zero_order", np.eye(4)))
case("core from_labels byte-swapped")(
    lambda: _cdray()._core.Scene.from_labels(_vol().astype(">i4"), [2], "zero_order", np.eye(4))
)
case("core from_labels float array")(
    lambda: _cdray()._core.Scene.from_labels(_vol().astype(np.float32), [2], "zero_order", np.eye(4))
)
case("core from_labels strides not a multiple of the item size")(
    lambda: _cdray()._core.Scene.from_labels(
        np.lib.stride_tricks.as_strided(np.zeros(200, np.int16), shape=(3, 3, 3), strides=(3, 6, 18)),
        [1],
        "zero_order",
        np.eye(4),
    )
)


@case("label 2**31-1 works", works=True)
def _():
    cd = _cdray()
    v = _vol().astype(np.int64)
    v[v == 7] = 2**31 - 1
    s = cd.Scene(v)
    h = s.cast([[3.0, 4.0, -5.0]], [[0.0, 0.0, 1.0]])
    return (
        s.storage_dtype == np.uint32 and bool(h.hit[0]) and int(h.label[0]) == 2**31 - 1,
        f"{s.storage_dtype} {h.hit} {h.label}",
    )


# --------------------------------------------------------------------------- threshold, mode
case("threshold nan")(lambda: _cdray().Scene(_vol(), threshold=float("nan")))
case("threshold inf")(lambda: _cdray().Scene(_vol(), threshold=float("inf")))
case("threshold 'a'")(lambda: _cdray().Scene(_vol(), threshold="a"))
case("threshold complex")(lambda: _cdray().Scene(_vol(), threshold=1j))
case("threshold with labels=")(lambda: _cdray().Scene(_vol(), threshold=1, labels=[1]))
case("mode 'foo'")(lambda: _cdray().Scene(_vol(), mode="foo"))
case("mode None")(lambda: _cdray().Scene(_vol(), mode=None))


# -------------------------------------------------------------------------------- affines
case("affine NaN")(lambda: _cdray().Scene(_vol(), affine=np.diag([1.0, np.nan, 1, 1])))
case("affine inf")(lambda: _cdray().Scene(_vol(), affine=np.diag([1.0, np.inf, 1, 1])))
case("affine translation NaN")(
    lambda: _cdray().Scene(_vol(), affine=np.array([[1, 0, 0, np.nan], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
)
case("affine singular")(lambda: _cdray().Scene(_vol(), affine=np.diag([1.0, 0, 1, 1])))
case("affine rank 2")(
    lambda: _cdray().Scene(_vol(), affine=np.array([[1, 2, 3, 0], [2, 4, 6, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
)
case("affine last row")(
    lambda: _cdray().Scene(_vol(), affine=np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]))
)
case("affine 3x3")(lambda: _cdray().Scene(_vol(), affine=np.eye(3)))
case("affine str")(lambda: _cdray().Scene(_vol(), affine="eye"))
case("affine complex")(lambda: _cdray().Scene(_vol(), affine=np.eye(4) * (1 + 1j)))
case("affine and spacing")(lambda: _cdray().Scene(_vol(), affine=np.eye(4), spacing=(1, 1, 1)))
case("spacing 0")(lambda: _cdray().Scene(_vol(), spacing=(1, 0, 1)))
case("spacing NaN")(lambda: _cdray().Scene(_vol(), spacing=(1, np.nan, 1)))
case("spacing of length 2")(lambda: _cdray().Scene(_vol(), spacing=(1, 1)))
case("origin NaN")(lambda: _cdray().Scene(_vol(), origin=(1, np.nan, 1)))


def _scaled_scene_hits(scale):
    """Scene with spacing `scale` cast with the scaled index ray; must hit like spacing 1, or the
    affine must be rejected with ValueError (a silent miss is the defect)."""
    cd = _cdray()
    try:
        s = cd.Scene(_vol(), spacing=(scale,) * 3)
    except ValueError as e:
        return True, f"rejected: {e}"
    h = s.cast(O1 * scale, D1 * scale)  # the same index-space ray, so the same t
    ref = cd.Scene(_vol()).cast(O1, D1)
    ok = bool(h.hit[0]) == bool(ref.hit[0]) and np.allclose(h.t, ref.t, rtol=1e-12)
    return ok, f"spacing {scale:g}: hit={h.hit} t={h.t}; spacing 1: hit={ref.hit} t={ref.t}"


for _e in (-104, -60, 60, 102, 104):
    case(f"spacing 1e{_e} hits or is rejected", works=True)(lambda e=_e: _scaled_scene_hits(10.0**e))


# --------------------------------------------------------------------------------- rays
def _scene():
    return _cdray().Scene(_vol())


case("origin NaN")(lambda: _scene().cast([[np.nan, 0, 0]], D1))
case("origin inf")(lambda: _scene().cast([[np.inf, 0, 0]], D1))
case("direction NaN")(lambda: _scene().cast(O1, [[np.nan, 0, 0]]))
case("direction -inf")(lambda: _scene().cast(O1, [[-np.inf, 0, 0]]))
case("direction zero (+0, -0, +0)")(lambda: _scene().cast(O1, [[0.0, -0.0, 0.0]]))
case("one zero direction among many")(
    lambda: _scene().cast(np.zeros((5, 3)), np.vstack([np.ones((4, 3)), [[0, 0, 0]]]))
)
case("t_min negative")(lambda: _scene().cast(O1, D1, t_min=-1))
case("t_min NaN")(lambda: _scene().cast(O1, D1, t_min=np.nan))
case("t_min inf")(lambda: _scene().cast(O1, D1, t_min=np.inf))
case("t_max NaN")(lambda: _scene().cast(O1, D1, t_max=np.nan))
case("t_max -inf")(lambda: _scene().cast(O1, D1, t_max=-np.inf))
case("t_min > t_max")(lambda: _scene().cast(O1, D1, t_min=2, t_max=1))
case("t_min per-ray NaN")(lambda: _scene().cast(np.zeros((3, 3)), np.ones((3, 3)), t_min=[0, np.nan, 0]))
case("t_min wrong length")(lambda: _scene().cast(O1, D1, t_min=np.zeros(3)))
case("t_min 2-d")(lambda: _scene().cast(O1, D1, t_min=np.zeros((1, 1))))
case("t_min complex")(lambda: _scene().cast(O1, D1, t_min=1j))
case("t_min str '0'")(lambda: _scene().cast(O1, D1, t_min="0"))
case("t_max str 'inf'")(lambda: _scene().cast(O1, D1, t_max="inf"))
case("origins/directions length mismatch")(lambda: _scene().cast(np.zeros((2, 3)), np.ones((3, 3))))
case("rays of shape (N, 4)")(lambda: _scene().cast(np.zeros((2, 4)), np.ones((2, 4))))
case("rays of shape (1, 2, 3)")(lambda: _scene().cast(np.zeros((1, 2, 3)), np.ones((1, 2, 3))))
case("rays scalar")(lambda: _scene().cast(1.0, D1))
case("rays None")(lambda: _scene().cast(None, D1))
case("rays complex")(lambda: _scene().cast(O1.astype(complex), D1))
case("rays object")(lambda: _scene().cast(O1.astype(object), D1))
case("rays str")(lambda: _scene().cast(O1.astype(str), D1))
case("directions bool")(lambda: _scene().cast(O1, np.array([[True, False, False]])))
case("algorithm 'bogus'")(lambda: _scene().cast(O1, D1, algorithm="bogus"))
case("threads -1")(lambda: _scene().cast(O1, D1, threads=-1))
case("threads 0")(lambda: _scene().cast(O1, D1, threads=0))
case("threads 1.5")(lambda: _scene().cast(O1, D1, threads=1.5))
case("core cast threads -5")(lambda: _scene().core.cast(O1, D1, "cd", 0.0, np.inf, -5, True))


@case("rays byte-swapped / strided / float16 / float32 / int work", works=True)
def _():
    s = _scene()
    o, d = _rays()
    base = s.cast(o, d)
    variants = {
        "swapped": (o.astype(">f8"), d.astype(">f8")),
        "strided": (np.repeat(o, 2, axis=0)[::2], np.asfortranarray(d)),
        "float32": (o.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)),
    }
    for name, (oo, dd) in variants.items():
        ok, why = _same(
            s.cast(oo, dd), s.cast(np.ascontiguousarray(oo, np.float64), np.ascontiguousarray(dd, np.float64))
        )
        if not ok:
            return False, f"{name}: {why}"
    ok, why = _same(
        s.cast(o.astype(np.float32), d.astype(np.float32)),
        s.cast(o.astype(np.float32).astype(float), d.astype(np.float32).astype(float)),
    )
    if not ok:
        return False, "float32 input: " + why
    h = s.cast(np.array([[-3, 2, 3]]), np.array([[1, 0, 0]]))  # integer arrays
    ok = bool(h.hit[0]) and float(h.t[0]) == 3.5
    if not ok:
        return False, f"int rays: {h}"
    return _same(base, s.cast(o, d))


@case("empty ray batch works", works=True)
def _():
    h = _scene().cast(np.zeros((0, 3)), np.ones((0, 3)))
    return len(h.hit) == 0 and h.position.shape == (0, 3), repr(h)


@case("a hit has a finite t (tiny directions), or a ValueError", works=True)
def _():
    s = _scene()
    out = []
    for scale in (1e-300, 1e-307, 1e-308, 1e-310, 1e-320):
        try:
            h = s.cast(O1, D1 * scale)
        except ValueError:  # rejecting a direction whose t would overflow is a clear answer too
            continue
        if h.hit[0] and not np.isfinite(h.t[0]):
            out.append(f"direction {D1[0] * scale}: hit=True t={h.t[0]} position={h.position[0]}")
    return not out, "; ".join(out)


@case("a hit has a finite t (origin 1e308 away), or a ValueError", works=True)
def _():
    s = _scene()
    out = []
    for far in (1e300, 1e307, 1.7e308):
        try:
            h = s.cast([[-far, 2.5, 3.0]], [[1.0, 0.0, 0.0]])
        except ValueError:
            continue
        if h.hit[0] and not np.isfinite(h.t[0]):
            out.append(f"far {far}: hit=True t={h.t[0]}")
        if h.hit[0] and not np.all(np.isfinite(h.position[0])):
            out.append(f"far {far}: hit=True position={h.position[0]}")
    return not out, "; ".join(out)


# ---------------------------------------------------------------------- non-finite samples
@case("gray NaN samples are background (every mode)", works=True)
def _():
    cd = _cdray()
    rng = np.random.default_rng(4)
    v = (_vol() * 10.0) + rng.uniform(0, 1, _vol().shape)
    nanv = v.copy()
    nanv[rng.random(v.shape) < 0.2] = np.nan
    thr = 6.0
    from reference.trilinear import gray_background

    b = gray_background(np.nan_to_num(nanv, nan=np.inf), thr)  # vmin over the non-NaN samples
    filled = np.where(np.isnan(nanv), b, nanv)
    o, d = _rays(shape=v.shape)
    for mode in cd.GRAY_MODES:
        h1 = cd.Scene(nanv, threshold=thr, mode=mode).cast(o, d)
        h2 = cd.Scene(filled, threshold=thr, mode=mode).cast(o, d)
        ok, why = _same(h1, h2)
        if not ok:
            return False, f"{mode}: {why}"
    return True, ""


def _inf_block(value, mode):
    cd = _cdray()
    v = np.zeros((6, 6, 6))
    v[2:4, 2:4, 2:4] = value
    thr = 0.5
    s = cd.Scene(v, threshold=thr, mode=mode)
    # through the middle of the block: the cell between the 8 +inf samples (2.5, 2.5, z)
    h = s.cast([[2.5, 2.5, -4.0]], [[0.0, 0.0, 1.0]])
    z = h.position[0, 2] if h.hit[0] else np.nan
    ok = bool(h.hit[0]) and np.isfinite(h.t[0]) and 0.5 <= z <= 2.5
    return ok, f"{mode} value {value}: hit={h.hit[0]} t={h.t[0]} position={h.position[0]} (expected z in [0.5, 2.5])"


for _mode in ("zero_order", "trilinear_center", "trilinear_vertex"):
    for _val in (np.inf, 1.7e308):

        @case(f"gray samples {_val:g} in {_mode}: hit or ValueError", works=True)
        def _(mode=_mode, val=_val):
            try:
                return _inf_block(val, mode)
            except ValueError as e:
                return True, f"rejected: {e}"


# ------------------------------------------------------------------ chessboard_distance, camera
case("chessboard_distance 2-d")(lambda: _cdray().chessboard_distance(np.ones((3, 3))))
case("chessboard_distance max_distance -1")(lambda: _cdray().chessboard_distance(np.ones((3, 3, 3)), -1))
case("chessboard_distance max_distance NaN")(lambda: _cdray().chessboard_distance(np.ones((3, 3, 3)), float("nan")))
case("chessboard_distance max_distance 2.5")(lambda: _cdray().chessboard_distance(np.ones((3, 3, 3)), 2.5))
case("core chessboard_distance 4-d")(lambda: _cdray()._core.chessboard_distance(np.zeros((3, 3, 3, 3), bool), -1))


def _cam(**kw):
    m = np.eye(4)
    m[:3, 3] = [2, 2, 20]
    return _cdray().Camera(m, **kw)


case("camera matrix NaN")(lambda: _cdray().Camera(np.diag([1.0, 1, np.nan, 1])))
case("camera matrix singular")(lambda: _cdray().Camera(np.diag([1.0, 1, 0, 1])))
case("camera matrix 3x3")(lambda: _cdray().Camera(np.eye(3)))
case("camera width 0")(lambda: _cam(width=0))
case("camera height -1")(lambda: _cam(height=-1))
case("camera width 2**31")(lambda: _cam(width=2**31))
case("camera lens 0")(lambda: _cam(lens=0.0))
case("camera lens NaN")(lambda: _cam(lens=float("nan")))
case("camera ortho_scale -1")(lambda: _cam(type="ORTHO", ortho_scale=-1.0))
case("camera clip_start >= clip_end")(lambda: _cam(clip_start=5.0, clip_end=5.0))
case("camera clip_end inf")(lambda: _cam(clip_end=float("inf")))
case("camera type 'FISHEYE'")(lambda: _cam(type="FISHEYE"))
case("camera sensor_fit 'X'")(lambda: _cam(sensor_fit="X"))
case("render samples 0")(lambda: _scene().render(_cam(width=4, height=4), samples=0))
case("render samples 65")(lambda: _scene().render(_cam(width=4, height=4), samples=65))
case("render output 'bogus'")(lambda: _scene().render(_cam(width=4, height=4), outputs=("bogus",)))
case("render progress not callable")(lambda: _scene().render(_cam(width=4, height=4), progress=3))
case("render algorithm 'bogus'")(lambda: _scene().render(_cam(width=4, height=4), algorithm="bogus"))
case("render huge buffers", raises=SIZE)(lambda: _scene().render(_cam(width=2**20, height=2**20), outputs=("depth",)))


# ---------------------------------------------------------------------------- child process
def run_one(name):
    spec = CASES[name]
    try:
        r = spec["fn"]()
    except BaseException as e:  # noqa: BLE001 -- the point is to see everything
        return {
            "outcome": "raised",
            "type": type(e).__name__,
            "message": str(e)[:300],
            "traceback": traceback.format_exc()[-1500:],
        }
    if spec["works"]:
        ok, detail = r
        return {"outcome": "returned", "ok": bool(ok), "detail": str(detail)[:600]}
    return {"outcome": "returned", "ok": None, "detail": repr(r)[:300]}


def child_main(names):
    for name in names:
        print("START " + json.dumps(name), flush=True)
        res = run_one(name)
        print("RESULT " + json.dumps(res), flush=True)


if __name__ == "__main__":
    child_main(json.loads(sys.stdin.read()))
