"""Where a volume object sits: its matrix and its bounding box.

Convention (one for the add-on and for everything that casts from it):

- The object's local space is the array's index space: sample ``(i, j, k)`` is at local
  ``(i, j, k)``. The object's mesh is the box of the voxel cubes, ``[-0.5, n - 0.5]`` per axis
  (the centre representation; the vertex representation's cells lie inside it).
- At import ``matrix_world = diag(s, s, s, 1) @ affine``, with ``affine`` the file's index -> world
  matrix (RAS, file units, usually mm) and ``s`` the import scale (default 0.001: mm -> m).
- So, whatever the artist does to the object afterwards (move, rotate, scale, parent), a sample's
  position in Blender's world is ``matrix_world @ (i, j, k, 1)``, and
  ``cdray.Scene(data, affine=matrix_world)`` gives hits in Blender world coordinates.
"""

from __future__ import annotations

import numpy as np

#: Import scale default: Blender metres per file unit (medical formats store millimetres).
DEFAULT_UNIT_SCALE = 0.001

#: The 12 edges of the box between the corners ``box_corners`` returns (corner c has bits x=1, y=2, z=4).
BOX_EDGES = ((0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7))


def object_matrix(affine, unit_scale: float = DEFAULT_UNIT_SCALE) -> np.ndarray:
    """The object's matrix_world at import: the file's affine scaled to Blender units."""
    if not (np.isfinite(unit_scale) and unit_scale > 0):
        raise ValueError(f"scale must be a positive number, not {unit_scale!r}")
    a = np.asarray(affine, dtype=np.float64)
    if a.shape != (4, 4):
        raise ValueError(f"affine must be 4x4, not {a.shape}")
    s = np.diag([unit_scale, unit_scale, unit_scale, 1.0])
    return s @ a


#: Relative change of a voxel axis's length or of the origin beyond float32 rounding (about 1e-7):
#: setting ``matrix_world`` changed more than that, so Blender cannot hold the matrix.
MATRIX_TOLERANCE = 1e-4
#: Angle (degrees) between two voxel axes and 90 beyond which an affine counts as sheared.
SHEAR_DEGREES = 1e-3


def shear_degrees(matrix) -> float:
    """How far (degrees) the voxel axes of ``matrix`` are from perpendicular, the largest of the
    three pairs: 0 for rotation x scale, which is what an object's transform (location, rotation,
    scale) holds; a sheared matrix loses its shear when set as ``matrix_world``."""
    m = np.asarray(matrix, dtype=np.float64)[:3, :3]
    lengths = np.linalg.norm(m, axis=0)
    if not (np.all(np.isfinite(lengths)) and np.all(lengths > 0)):
        return 0.0
    u = m / lengths
    cos = float(np.abs(u.T @ u - np.eye(3)).max())
    return float(np.degrees(np.arcsin(min(cos, 1.0))))


def shear_warning(matrix) -> str | None:
    """What the import says about a sheared index -> world matrix, or None."""
    deg = shear_degrees(matrix)
    if deg <= SHEAR_DEGREES:
        return None
    return (
        f"the file's voxel axes are {deg:.3g} degrees from perpendicular (a sheared affine, e.g. a tilted "
        "CT gantry); a Blender object's transform has no shear, so the volume is placed without it and "
        "is not exactly where the file puts it"
    )


def matrix_problem(wanted, got) -> str | None:
    """Why ``got`` (an object's ``matrix_world`` read back after setting ``wanted``) does not hold
    ``wanted``, or None. Blender keeps the transform in single precision as location, rotation and
    scale: the lengths of the voxel axes and the origin must come back to float32 rounding (the
    shear, which it drops, is ``shear_warning``'s matter)."""
    w = np.asarray(wanted, dtype=np.float64)
    g = np.asarray(got, dtype=np.float64)
    wl, gl = np.linalg.norm(w[:3, :3], axis=0), np.linalg.norm(g[:3, :3], axis=0)
    reach = max(float(np.abs(w[:3, 3]).max()), float(wl.max()))
    kept = (
        np.all(np.isfinite(g))
        and np.all(np.abs(gl - wl) <= MATRIX_TOLERANCE * wl)
        and np.all(np.abs(g[:3, 3] - w[:3, 3]) <= MATRIX_TOLERANCE * reach)
    )
    if kept:
        return None
    return (
        f"Blender's object transform (single precision) cannot hold this placement: voxel axes "
        f"{', '.join(f'{v:.3g}' for v in wl)} Blender units long (the file's voxel size x the import "
        f"scale) came out as {', '.join(f'{v:.3g}' for v in gl)}; import with a Scale that brings them "
        "nearer 1"
    )


def box_corners(shape) -> np.ndarray:
    """(8, 3) local corners of the voxel cubes' box, corner ``c`` = (x bit 1, y bit 2, z bit 4)."""
    n = np.asarray(shape, dtype=np.float64)
    if n.shape != (3,) or np.any(n < 1):
        raise ValueError(f"shape must be 3 positive sizes, not {tuple(shape)}")
    lo, hi = np.full(3, -0.5), n - 0.5
    return np.array([[(hi if c & (1 << a) else lo)[a] for a in range(3)] for c in range(8)])


def world_size(shape, matrix_world) -> tuple[float, float, float]:
    """Length in world units of the voxel box along each index axis."""
    m = np.asarray(matrix_world, dtype=np.float64)
    sx, sy, sz = np.linalg.norm(m[:3, :3], axis=0)
    nx, ny, nz = shape
    return (float(nx * sx), float(ny * sy), float(nz * sz))
