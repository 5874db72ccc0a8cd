"""What the Python face accepts: surface modes, traversal algorithms, outputs and limits, and the
checks (``integer``, ``real``, ``real_array``) that stop a bad argument before the core sees it.

Each is defined once, in the C++ core (common.hpp, scene.hpp, render.hpp), and exported by the
bindings; the add-on, the tests and the benchmarks import them from ``cdray``. (``cdray.io`` keeps
its own ``MAX_LABEL`` so that it works without the compiled core; a test checks the two agree.)
"""

from __future__ import annotations

import math

import numpy as np

from ._core import (
    ALGORITHMS,
    CAST_OUTPUTS,
    DEFAULT_RENDER_OUTPUTS,
    MAX_LABEL,
    MAX_SAMPLES,
    MAX_VOXELS,
    MODES,
    RENDER_OUTPUTS,
)

#: Buffers ``Scene.render`` can fill, and those it fills unless told otherwise.
OUTPUTS = RENDER_OUTPUTS
DEFAULT_OUTPUTS = DEFAULT_RENDER_OUTPUTS
#: The modes that take gray-level volumes (threshold=): all but "smooth", which reconstructs its
#: surface from labels (the core's Scene.from_gray refuses it).
GRAY_MODES = tuple(m for m in MODES if m != "smooth")

#: The largest value of the core's C ``int`` parameters (threads, samples).
INT_MAX = 2**31 - 1
#: The largest render / ray seed (the core's uint64).
SEED_MAX = 2**64 - 1


def integer(value, what: str, lo: int, hi: int) -> int:
    """``value`` as an int when it is an integer in ``lo .. hi``: an int, a numpy integer or an
    integral float, never a bool. Else a TypeError (not a number) or a ValueError naming ``what``
    and the range, before the core sees it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer, float, np.floating)):
        raise TypeError(f"{what} must be an integer in {lo} .. {hi}, got {value!r}")
    if isinstance(value, (float, np.floating)) and not float(value).is_integer():
        raise ValueError(f"{what} must be an integer in {lo} .. {hi}, got {value!r}")
    if not lo <= int(value) <= hi:
        raise ValueError(f"{what} must be an integer in {lo} .. {hi}, got {value!r}")
    return int(value)


def real(value, what: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    """``value`` as a float when it is a finite real number in ``lo .. hi`` (a Python or numpy
    int or float, or a 0-d array of one; not a bool, string or complex). Else a TypeError or a
    ValueError naming ``what``."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{what} must be a real number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond float64
        v = math.inf
    if not (math.isfinite(v) and lo <= v <= hi):
        span = "" if (lo, hi) == (-math.inf, math.inf) else f" in {lo:g} .. {hi:g}"
        raise ValueError(f"{what} must be a finite number{span}, got {value!r}")
    return v


def real_array(value, what: str) -> np.ndarray:
    """``value`` as a float64 array, or a TypeError when it is not real numbers (complex numbers,
    strings, objects, bools); the shape is the caller's to check."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu":
        raise TypeError(f"{what} must be real numbers, got dtype {arr.dtype}")
    return arr.astype(np.float64)


__all__ = [
    "ALGORITHMS",
    "CAST_OUTPUTS",
    "DEFAULT_OUTPUTS",
    "GRAY_MODES",
    "INT_MAX",
    "MAX_LABEL",
    "MAX_SAMPLES",
    "MAX_VOXELS",
    "MODES",
    "OUTPUTS",
    "SEED_MAX",
    "integer",
    "real",
    "real_array",
]
