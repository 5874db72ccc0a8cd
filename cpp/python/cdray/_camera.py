"""The camera: ``cdray.Camera`` (the core's camera model, with its integer and matrix arguments
checked here first) and ``look_at``, which places one."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._options import INT_MAX, SEED_MAX, integer, real_array


class Camera(_core.Camera):
    __doc__ = _core.Camera.__doc__

    def __init__(self, matrix_world, **params: Any) -> None:
        if np.iscomplexobj(matrix_world):
            raise TypeError("matrix_world must be a real 4x4 matrix, got complex numbers")
        for k in ("width", "height"):
            if k in params:
                params[k] = integer(params[k], k, 1, _core.MAX_RESOLUTION)
        super().__init__(matrix_world, **params)

    def rays(self, samples=1, jitter=True, seed=0):
        return super().rays(integer(samples, "samples", 1, INT_MAX), bool(jitter), integer(seed, "seed", 0, SEED_MAX))

    rays.__doc__ = _core.Camera.rays.__doc__


def _point(v, what: str) -> np.ndarray:
    p = real_array(v, what)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"look_at: {what} must be 3 finite numbers, got {np.asarray(v).tolist()}")
    return p


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """A camera ``matrix_world`` at ``eye`` looking at ``target``: Blender's convention, the camera
    looks down its local -Z with +Y up, so column 2 is the unit vector from ``target`` to ``eye``,
    column 1 the part of ``up`` orthogonal to it (``(0, 1, 0)`` when ``up`` is parallel to the view)
    and column 3 the eye. Raises ValueError when an argument is not 3 finite numbers or
    ``eye == target``. A rotation for any finite float64 points (no overflow in the difference or
    the norms)."""
    eye, target, up = _point(eye, "eye"), _point(target, "target"), _point(up, "up")
    with np.errstate(over="ignore"):
        f = target - eye
    if not np.all(np.isfinite(f)):  # the difference overflows: halve both (exact) first
        f = target / 2 - eye / 2
    norm = np.hypot.reduce(f)
    if not norm > 0:
        raise ValueError(f"look_at: eye and target are the same point {eye.tolist()}")
    f /= norm
    scale = np.abs(up).max()
    r = np.cross(f, up / scale if scale > 0 else up)
    if np.linalg.norm(r) < 1e-9:
        r = np.cross(f, (0.0, 1.0, 0.0))
        if np.linalg.norm(r) < 1e-9:
            r = np.cross(f, (1.0, 0.0, 0.0))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = r, u, -f, eye
    return m
